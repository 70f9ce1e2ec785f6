#include "vifault/core/rig.hpp"

#include <cmath>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "vifault/core/error.hpp"
#include "vifault/core/yaml.hpp"

namespace fs = std::filesystem;

namespace vifault {

namespace {

// A yaml-cpp read with the file and key in the error.
template <typename T>
T need(const YAML::Node& n, const std::string& key, const std::string& where) {
  if (!n.IsMap()) throw InputError(where + ": expected a mapping with key '" + key + "'");
  const YAML::Node v = n[key];
  if (!v) throw InputError(where + ": key '" + key + "' missing");
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(where + ": key '" + key + "' has the wrong type");
  }
}

double need_positive(const YAML::Node& n, const std::string& key, const std::string& where) {
  const double v = need<double>(n, key, where);
  if (!(std::isfinite(v) && v > 0.0))
    throw InputError(where + ": key '" + key + "' must be a positive number");
  return v;
}

Pose need_matrix(const YAML::Node& n, const std::string& key, const std::string& where) {
  const auto rows = need<std::vector<std::vector<double>>>(n, key, where);
  if (rows.size() != 4) throw InputError(where + ": key '" + key + "' must be a 4x4 matrix");
  Mat4 M;
  for (int r = 0; r < 4; ++r) {
    if (rows[static_cast<std::size_t>(r)].size() != 4)
      throw InputError(where + ": key '" + key + "' must be a 4x4 matrix");
    for (int c = 0; c < 4; ++c) M(r, c) = rows[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
  }
  const Mat3 R = M.topLeftCorner<3, 3>();
  if (!M.allFinite() || (R * R.transpose() - Mat3::Identity()).norm() > 1e-6 ||
      R.determinant() < 0.0 || (M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw InputError(where + ": key '" + key + "' is not a rigid transform");
  return Pose::from_matrix(M);
}

CameraCalib read_camera(const YAML::Node& root, const char* name, const std::string& file) {
  const std::string where = file + ": " + name;
  const YAML::Node n = root[name];
  if (!n) throw InputError(file + ": key '" + name + "' missing");
  if (!n.IsMap()) throw InputError(file + ": key '" + name + "': expected a mapping");
  CameraCalib c;
  c.comment = std::string("rig ") + name;
  c.T_B_C = need_matrix(n, "T_cam_imu", where).inverse();
  if (need<std::string>(n, "camera_model", where) != "pinhole")
    throw InputError(where + ": key 'camera_model': only pinhole is supported");
  const auto k = need<std::vector<double>>(n, "intrinsics", where);
  const auto d = need<std::vector<double>>(n, "distortion_coeffs", where);
  const auto res = need<std::vector<int>>(n, "resolution", where);
  if (k.size() != 4) throw InputError(where + ": key 'intrinsics' needs 4 numbers");
  for (double v : k)
    if (!(std::isfinite(v) && v > 0.0))
      throw InputError(where + ": key 'intrinsics' needs 4 positive numbers (fx fy cx cy)");
  if (d.size() != 4) throw InputError(where + ": key 'distortion_coeffs' needs 4 numbers");
  for (double v : d)
    if (!std::isfinite(v)) throw InputError(where + ": key 'distortion_coeffs' is not finite");
  if (res.size() != 2 || res[0] <= 0 || res[1] <= 0 || res[0] > 8192 || res[1] > 8192)
    throw InputError(where + ": key 'resolution' needs 2 integers in [1, 8192]");
  DistortionModel dm;
  try {
    dm = distortion_model_from_string(need<std::string>(n, "distortion_model", where));
  } catch (const InputError& e) {
    throw InputError(where + ": key 'distortion_model': " + e.what());
  }
  c.model = CameraModel(res[0], res[1], Vec4(k[0], k[1], k[2], k[3]), dm,
                        Vec4(d[0], d[1], d[2], d[3]));
  if (n["timeshift_cam_imu"]) {
    c.timeshift_cam_imu_s = need<double>(n, "timeshift_cam_imu", where);
    check_timeshift(c.timeshift_cam_imu_s, where);
  }
  return c;
}

}  // namespace

bool cameras_overlap(const CameraCalib& c0, const CameraCalib& c1) {
  const auto sees = [](const CameraCalib& a, const CameraCalib& b) {
    const Pose T_Cb_Ca = b.T_B_C.inverse() * a.T_B_C;
    for (int i = 0; i <= 8; ++i)
      for (int j = 0; j <= 8; ++j) {
        const Vec2 uv((a.model.width() - 1) * i / 8.0, (a.model.height() - 1) * j / 8.0);
        Vec3 f;
        if (!a.model.bearing(uv, f)) continue;
        for (double depth : {1.0, 3.0, 10.0}) {
          Vec2 uv_b;
          if (b.model.project(T_Cb_Ca * (depth * f), uv_b) && b.model.in_image(uv_b)) return true;
        }
      }
    return false;
  };
  return sees(c0, c1) || sees(c1, c0);
}

Rig read_kalibr_rig(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": rig folder not found");
  Rig rig;
  const fs::path cf = dir / "camchain-imucam.yaml";
  const std::string cfs = cf.string();
  const YAML::Node cams = load_yaml_file(cf);
  if (!cams.IsMap()) throw InputError(cfs + ": not a YAML mapping");
  rig.cam0 = read_camera(cams, "cam0", cfs);
  rig.cam1 = read_camera(cams, "cam1", cfs);
  if (cams["cam2"]) throw InputError(cfs + ": key 'cam2': only a stereo pair is supported");
  if (cams["cam1"]["T_cn_cnm1"]) {
    const Pose given = need_matrix(cams["cam1"], "T_cn_cnm1", cfs + ": cam1");
    const Pose implied = rig.cam1.T_B_C.inverse() * rig.cam0.T_B_C;
    const Pose e = implied.inverse() * given;
    if (e.p.norm() > 1e-6 || Eigen::AngleAxisd(e.q).angle() > 1e-6)
      throw InputError(cfs + ": cam1: key 'T_cn_cnm1' disagrees with the two T_cam_imu (" +
                       std::to_string(e.p.norm()) + " m, " +
                       std::to_string(Eigen::AngleAxisd(e.q).angle()) + " rad)");
  }
  if (rig.cam1.timeshift_cam_imu_s != rig.cam0.timeshift_cam_imu_s)
    throw InputError(cfs + ": cam1: key 'timeshift_cam_imu' differs from cam0's (a stereo frame "
                     "has one timestamp)");
  if (!cameras_overlap(rig.cam0, rig.cam1))
    throw InputError(cfs + ": cam0 and cam1 see nothing in common (at 1, 3 or 10 m)");
  const fs::path imf = dir / "imu.yaml";
  const YAML::Node imu_root = load_yaml_file(imf);
  const YAML::Node imu = imu_root.IsMap() ? imu_root["imu0"] : YAML::Node();
  if (!imu) throw InputError(imf.string() + ": key 'imu0' missing");
  if (!imu.IsMap()) throw InputError(imf.string() + ": key 'imu0': expected a mapping");
  const std::string where = imf.string() + ": imu0";
  rig.imu.noise.accel_noise_density = need_positive(imu, "accelerometer_noise_density", where);
  rig.imu.noise.accel_random_walk = need_positive(imu, "accelerometer_random_walk", where);
  rig.imu.noise.gyro_noise_density = need_positive(imu, "gyroscope_noise_density", where);
  rig.imu.noise.gyro_random_walk = need_positive(imu, "gyroscope_random_walk", where);
  rig.imu.rate_hz = need_positive(imu, "update_rate", where);
  if (rig.imu.rate_hz > 10000.0)
    throw InputError(where + ": key 'update_rate' must be at most 10000 Hz");
  return rig;
}

}  // namespace vifault
