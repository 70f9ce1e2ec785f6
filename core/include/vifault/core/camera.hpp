#pragma once
// Camera models: pinhole with radial-tangential (k1 k2 p1 p2) distortion, and pinhole with
// equidistant (Kannala-Brandt k1..k4) distortion, as Kalibr and EuRoC define them.
// Pixels: (0, 0) is the centre of the top-left pixel (OpenCV convention).
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Core>

#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"

namespace vifault {

enum class DistortionModel { kRadTan, kEquidistant };

std::string to_string(DistortionModel m);
/// Parses "radial-tangential"/"radtan" or "equidistant"/"equi"; throws InputError otherwise.
DistortionModel distortion_model_from_string(const std::string& s);

using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat22 = Eigen::Matrix2d;

class CameraModel {
 public:
  CameraModel() = default;
  CameraModel(int width, int height, const Vec4& fxfycxcy, DistortionModel model,
              const Vec4& dist);

  int width() const { return width_; }
  int height() const { return height_; }
  const Vec4& intrinsics() const { return k_; }  ///< fx, fy, cx, cy [px]
  const Vec4& distortion() const { return d_; }
  DistortionModel model() const { return model_; }

  /// Distorts normalized coordinates m = (x/z, y/z); optional Jacobian d(md)/d(m).
  Vec2 distort(const Vec2& m, Mat22* J = nullptr) const;
  /// Inverse of distort() by Gauss-Newton; returns false if it did not converge.
  bool undistort(const Vec2& md, Vec2& m) const;

  /// Projects a point in the camera frame to pixels. Returns false for z <= 1e-6 (behind the
  /// camera); uv is still set when z > 0. Optional Jacobian d(uv)/d(p_C).
  bool project(const Vec3& p_C, Vec2& uv, Mat23* J = nullptr) const;
  /// Pixel to normalized undistorted coordinates; false if undistortion fails.
  bool unproject(const Vec2& uv, Vec2& m) const;
  /// Unit bearing vector in the camera frame.
  bool bearing(const Vec2& uv, Vec3& f) const;
  /// Unit ray of a pixel at any angle the lens sees, beyond 90 degrees from the axis for an
  /// equidistant lens (theta from theta_d by Newton's method, where theta_d(theta) increases);
  /// radial-tangential lenses as bearing(). False where no such ray exists.
  bool ray(const Vec2& uv, Vec3& f) const;
  /// Pixel of a ray at any angle below 180 degrees from the axis (equidistant; theta from
  /// atan2), or of a ray in front of the camera (radial-tangential, as project()).
  bool project_ray(const Vec3& f, Vec2& uv) const;
  bool in_image(const Vec2& uv, double margin = 0.0) const;

 private:
  int width_ = 752;
  int height_ = 480;
  Vec4 k_ = Vec4(458.654, 457.296, 367.215, 248.375);
  DistortionModel model_ = DistortionModel::kRadTan;
  Vec4 d_ = Vec4::Zero();
  double theta_max_ = M_PI;  ///< equidistant: theta_d increases on [0, theta_max_]
};

/// One camera of the rig as in EuRoC's camN/sensor.yaml.
struct CameraCalib {
  std::string comment = "VI-Sensor cam0 (MT9M034)";
  Pose T_B_C;  ///< camera in body (EuRoC T_BS)
  double rate_hz = 20.0;
  CameraModel model;
  /// Kalibr's timeshift_cam_imu [s]: t_imu = t_cam + shift. In memory every camera time is an
  /// IMU time; the written stamps (data.csv, file names) are on the camera's clock.
  double timeshift_cam_imu_s = 0.0;
};

/// The camera-clock stamp of IMU time t, and back (the shift rounded to whole nanoseconds).
TimeNs timeshift_ns(const CameraCalib& c);
inline TimeNs camera_stamp_ns(const CameraCalib& c, TimeNs t_imu) { return t_imu - timeshift_ns(c); }
inline TimeNs imu_time_ns(const CameraCalib& c, TimeNs stamp) { return stamp + timeshift_ns(c); }
/// The largest |timeshift_cam_imu| a rig or sensor.yaml may give [s].
constexpr double kMaxTimeshift_s = 0.1;
/// Throws InputError "WHERE: key 'timeshift_cam_imu' must be finite, at most 0.1 s in
/// magnitude" unless |shift_s| <= kMaxTimeshift_s.
void check_timeshift(double shift_s, const std::string& where);

/// EuRoC's VI-Sensor calibration (cam0 left, cam1 right), the default rig.
CameraCalib euroc_cam0();
CameraCalib euroc_cam1();

}  // namespace vifault
