#pragma once
// Trajectory generators: xr_walk (a person wearing a headset), a C2 smoothing spline fitted to
// recorded poses (TUM / EuRoC ground truth), and analytic circle / static ones for tests.
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "vifault/core/camera.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/sim/trajectory.hpp"

namespace vifault::sim {

/// R_level: the headset looking horizontally along world +x, level. In EuRoC's rig the
/// cameras look along body +z and image-down is body -x, so body z -> forward (W +x),
/// body x -> up (W +z), body y -> right-hand completion (W -y).
Mat3 R_level();

/// Parameters of the xr_walk generator. All ranges are [min, max].
struct XrWalkParams {
  Vec3 box_min_m = Vec3(-2.5, -2.8, 0.5);  ///< free space of the room (EuRoC Vicon Room 1)
  Vec3 box_max_m = Vec3(2.5, 3.7, 2.3);
  double margin_m = 0.4;                   ///< work spots keep this far from the box walls
  double duration_s = 60.0;                ///< the trajectory covers [0, duration_s]
  double rest_s = 3.0;                     ///< motionless at the start [s] (>= 2 s)
  double eye_height_min_m = 1.55;          ///< eye height is drawn in this range [m]
  double eye_height_max_m = 1.75;
  double speed_min_m_s = 0.4;              ///< cruise walking speed range [m/s]
  double speed_max_m_s = 1.1;
  double pause_min_s = 1.0;                ///< pause at a work spot [s]
  double pause_max_s = 4.0;
  double yaw_max_deg = 60.0;               ///< look-around yaw relative to the heading [deg]
  double pitch_max_deg = 25.0;             ///< look-around pitch [deg]
  double roll_max_deg = 5.0;               ///< head roll [deg]
  double bob_amplitude_m = 0.02;           ///< vertical head bob while walking [m]
  double step_frequency_hz = 1.8;          ///< step frequency (vertical bob) [Hz]
  double sway_amplitude_m = 0.015;         ///< lateral sway at half the step frequency [m]
  std::uint64_t seed = 7;                  ///< trajectory seed (its own stream)
};

/// A person wearing a headset: rest, then walks between random work spots with pauses, turning
/// to face the next spot, looking around (yaw, pitch, roll as chains of minimum-jerk segments),
/// with head bob and sway while walking. Piecewise polynomial plus sinusoids: C2, exact.
std::unique_ptr<Trajectory> make_xr_walk(const XrWalkParams& p);

/// How a recorded trajectory is fitted. "smooth" (default): least squares over every sample
/// with a penalty on the integrated squared second derivative (a cubic smoothing spline), its
/// weight chosen from the sample rate and the motion-capture noise level so that white noise of
/// that level adds at most kFitAccelNoise to the accelerometer and kFitGyroNoise to the gyro
/// (std). The default levels, 1 mm and 0.02 deg, bring the accelerometer of a replayed
/// 200 Hz Vicon recording at rest to within 15 % of the IMU noise model (docs/sim.md).
/// "interpolate": control poses are the samples resampled at their median spacing, so the curve
/// follows every sample, jitter included (for inputs that are exact).
struct SplineFitOptions {
  std::string method = "smooth";      ///< smooth | interpolate
  double position_noise_m = 1e-3;     ///< white position noise of the recording [m]; 0 = none
  double rotation_noise_deg = 0.005;  ///< white rotation noise of the recording [deg]; 0 = none
  double knot_spacing_s = 0.0;        ///< knot spacing [s] (smooth); 0 = chosen from the fit
};
inline constexpr double kFitAccelNoise = 0.01;  ///< [m/s^2] std that the noise may add
inline constexpr double kFitGyroNoise = 0.001;  ///< [rad/s] std that the noise may add

/// What a fit did, and its residual over every input sample.
struct SplineFitReport {
  std::string method;
  std::size_t samples = 0;
  double sample_rate_hz = 0;                            ///< (samples - 1) / span
  double position_noise_m = 0, rotation_noise_deg = 0;  ///< the levels used (smooth)
  double knot_spacing_position_s = 0, knot_spacing_rotation_s = 0;
  double cutoff_position_hz = 0, cutoff_rotation_hz = 0;  ///< -3 dB-ish corner; 0 = none
  double rms_position_m = 0, max_position_m = 0;
  double rms_rotation_deg = 0, max_rotation_deg = 0;
  int rotation_iterations = 0;  ///< Gauss-Newton iterations of the rotation fit
};

/// Uniform-knot cumulative cubic B-spline on SO(3) x R3 (C2), with analytic derivatives;
/// position and rotation have knot grids of their own. Control poses come from a fit of the
/// input poses (SplineFitOptions).
class SplineTrajectory final : public Trajectory {
 public:
  /// `poses` must be increasing in time, at least 4 of them.
  explicit SplineTrajectory(const std::vector<StampedPose>& poses, const SplineFitOptions& fit = {},
                            std::string source = "poses");
  Kinematics at(TimeNs t_ns) const override;
  TimeNs t_begin_ns() const override { return t0_ns_; }
  TimeNs t_end_ns() const override { return t1_ns_; }
  std::string name() const override { return "file:" + source_; }
  TimeNs knot_dt_ns() const { return dtp_ns_; }  ///< position knot spacing
  const SplineFitReport& fit_report() const { return report_; }

 private:
  TimeNs t0_ns_ = 0;                ///< time of the first grid point (control 1; control 0 pads)
  TimeNs t1_ns_ = 0;                ///< end of the covered span
  TimeNs dtp_ns_ = 0, dtq_ns_ = 0;  ///< knot spacing of position, rotation
  std::vector<Quat> q_;     ///< control rotations R_W_B
  std::vector<Vec3> p_;     ///< control positions p_W_B
  std::vector<Vec3> dq_;    ///< Log(R_{i-1}^-1 R_i), dq_[0] unused
  std::string source_;
  SplineFitReport report_;

  /// The "interpolate" fit: the poses resampled onto the uniform grid of their median spacing.
  void interpolate(const std::vector<StampedPose>& poses, TimeNs median_dt_ns);
  /// The "smooth" fit: smoothing splines whose corner keeps the noise's IMU error bounded.
  void smooth(const std::vector<StampedPose>& poses, const SplineFitOptions& fit,
              TimeNs median_dt_ns);
  /// The fit's residuals against the poses into report_.
  void measure_fit(const std::vector<StampedPose>& poses);
  void fit_position(const std::vector<StampedPose>& poses, double lambda);
  int fit_rotation(const std::vector<StampedPose>& poses, double lambda);
  void rotation_at(TimeNs t_ns, Kinematics& K) const;
  void position_at(TimeNs t_ns, Kinematics& K) const;
};

/// Reads a TUM file or EuRoC ground-truth CSV and fits a SplineTrajectory; InputError on a
/// missing, malformed, non-finite or too short file.
std::unique_ptr<Trajectory> make_file_trajectory(const std::filesystem::path& file,
                                                 const SplineFitOptions& fit = {});

/// Horizontal circle of radius r around `center` at constant speed, headset looking along the
/// tangent, with a pitch oscillation so every derivative is exercised.
struct CircleParams {
  Vec3 center_m = Vec3(0.0, 0.5, 1.6);
  double radius_m = 1.5;
  double period_s = 10.0;
  double pitch_amplitude_deg = 10.0;
  double pitch_period_s = 3.0;
  double duration_s = 60.0;
};
std::unique_ptr<Trajectory> make_circle(const CircleParams& p);

/// Motionless headset at `T_W_B` for [0, duration_s].
std::unique_ptr<Trajectory> make_static(const Pose& T_W_B, double duration_s);

/// `inner` from start_s on: the same poses at the same times, its beginning moved start_s later
/// (InputError if that is past its end).
std::unique_ptr<Trajectory> make_time_shifted(std::unique_ptr<Trajectory> inner, double start_s);

/// `inner` with its body frame B turned by the constant R_B_Bn about its origin: the same path,
/// the new body Bn at R_W_B R_B_Bn (angular rates re-expressed in Bn).
std::unique_ptr<Trajectory> make_body_rotated(std::unique_ptr<Trajectory> inner, const Mat3& R_B_Bn);

/// The head frame of a rig: the level orientation R_W_B (yaw 0) at which the mean optical
/// axis of the two cameras looks along world +x and their mean image-down direction (made
/// orthogonal to it) points along world -z. EuRoC's rig with its cameras exactly along the
/// body axes gives R_level().
Mat3 R_level_of(const CameraCalib& cam0, const CameraCalib& cam1);

}  // namespace vifault::sim
