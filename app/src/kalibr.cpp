#include "vifault/app/kalibr.hpp"

#include <charconv>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/yaml.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

// Short: the numbers of the YAML files (format_double).
std::string num(double v) { return format_double(v); }

std::string matrix_rows(const Pose& T, const char* indent) {
  const Mat4 M = T.matrix();
  std::string s;
  for (int r = 0; r < 4; ++r) {
    s += indent;
    s += "- [";
    for (int c = 0; c < 4; ++c) s += num(M(r, c)) + (c < 3 ? ", " : "]\n");
  }
  return s;
}

std::string camera_block(const char* name, const CameraCalib& c, const Pose& T_C_S,
                         const Pose* T_cn_cnm1, const char* topic) {
  const Vec4& k = c.model.intrinsics();
  const Vec4& d = c.model.distortion();
  const bool radtan = c.model.model() == DistortionModel::kRadTan;
  std::ostringstream s;
  s << name << ":\n"
    << "  T_cam_imu:\n" << matrix_rows(T_C_S, "    ");
  if (T_cn_cnm1) s << "  T_cn_cnm1:\n" << matrix_rows(*T_cn_cnm1, "    ");
  s << "  cam_overlaps: [" << (T_cn_cnm1 ? "0" : "1") << "]\n"
    << "  camera_model: pinhole\n"
    << "  distortion_coeffs: [" << num(d[0]) << ", " << num(d[1]) << ", " << num(d[2]) << ", "
    << num(d[3]) << "]\n"
    << "  distortion_model: " << (radtan ? "radtan" : "equidistant") << "\n"
    << "  intrinsics: [" << num(k[0]) << ", " << num(k[1]) << ", " << num(k[2]) << ", "
    << num(k[3]) << "]\n"
    << "  resolution: [" << c.model.width() << ", " << c.model.height() << "]\n"
    << "  rostopic: " << topic << "\n"
    << "  timeshift_cam_imu: 0.0\n";
  return s.str();
}

// A yaml-cpp read with the file and key in the error.
template <typename T>
T need(const YAML::Node& n, const std::string& key, const std::string& where) {
  const YAML::Node v = n[key];
  if (!v) throw InputError(where + ": key '" + key + "' missing");
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(where + ": key '" + key + "' has the wrong type");
  }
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
      R.determinant() < 0.0)
    throw InputError(where + ": key '" + key + "' is not a rigid transform");
  return Pose::from_matrix(M);
}

CameraCalib read_camera(const YAML::Node& root, const char* name, const std::string& file) {
  const std::string where = file + ": " + name;
  const YAML::Node n = root[name];
  if (!n) throw InputError(file + ": key '" + name + "' missing");
  CameraCalib c;
  c.T_B_C = need_matrix(n, "T_cam_imu", where).inverse();
  if (need<std::string>(n, "camera_model", where) != "pinhole")
    throw InputError(where + ": key 'camera_model': only pinhole is supported");
  const auto k = need<std::vector<double>>(n, "intrinsics", where);
  const auto d = need<std::vector<double>>(n, "distortion_coeffs", where);
  const auto res = need<std::vector<int>>(n, "resolution", where);
  if (k.size() != 4) throw InputError(where + ": key 'intrinsics' needs 4 numbers");
  if (d.size() != 4) throw InputError(where + ": key 'distortion_coeffs' needs 4 numbers");
  if (res.size() != 2 || res[0] <= 0 || res[1] <= 0)
    throw InputError(where + ": key 'resolution' needs 2 positive integers");
  const std::string dm = need<std::string>(n, "distortion_model", where);
  c.model = CameraModel(res[0], res[1], Vec4(k[0], k[1], k[2], k[3]),
                        distortion_model_from_string(dm), Vec4(d[0], d[1], d[2], d[3]));
  return c;
}

YAML::Node load(const fs::path& file) { return load_yaml_file(file); }

}  // namespace

void write_kalibr(const Sequence& seq, const fs::path& dir) {
  fs::create_directories(dir);
  const Pose& T_B_S = seq.imu_calib.T_B_S;
  const Pose T_C0_S = seq.cam0.calib.T_B_C.inverse() * T_B_S;
  const Pose T_C1_S = seq.cam1.calib.T_B_C.inverse() * T_B_S;
  const Pose T_C1_C0 = seq.cam1.calib.T_B_C.inverse() * seq.cam0.calib.T_B_C;
  std::string cams = "# Kalibr camera chain written by vifault export kalibr from " +
                     (seq.root.empty() ? std::string("an in-memory sequence")
                                      : escape_control(seq.root.string())) +
                     "\n";
  cams += camera_block("cam0", seq.cam0.calib, T_C0_S, nullptr, "/cam0/image_raw");
  cams += camera_block("cam1", seq.cam1.calib, T_C1_S, &T_C1_C0, "/cam1/image_raw");
  write_text_file(dir / "camchain-imucam.yaml", cams);
  const ImuNoise& n = seq.imu_calib.noise;
  std::ostringstream s;
  s << "# Kalibr IMU model written by vifault export kalibr (continuous-time densities)\n"
    << "imu0:\n"
    << "  T_i_b:\n" << matrix_rows(Pose(), "    ")
    << "  accelerometer_noise_density: " << num(n.accel_noise_density) << "\n"
    << "  accelerometer_random_walk: " << num(n.accel_random_walk) << "\n"
    << "  gyroscope_noise_density: " << num(n.gyro_noise_density) << "\n"
    << "  gyroscope_random_walk: " << num(n.gyro_random_walk) << "\n"
    << "  model: calibrated\n"
    << "  rostopic: /imu0\n"
    << "  time_offset: 0.0\n"
    << "  update_rate: " << num(seq.imu_calib.rate_hz) << "\n";
  write_text_file(dir / "imu.yaml", s.str());
}

KalibrRig read_kalibr(const fs::path& dir) {
  KalibrRig rig;
  const fs::path cf = dir / "camchain-imucam.yaml";
  const YAML::Node cams = load(cf);
  rig.cam0 = read_camera(cams, "cam0", cf.string());
  rig.cam1 = read_camera(cams, "cam1", cf.string());
  const fs::path imf = dir / "imu.yaml";
  const YAML::Node imu_root = load(imf);
  const YAML::Node imu = imu_root["imu0"];
  if (!imu) throw InputError(imf.string() + ": key 'imu0' missing");
  const std::string where = imf.string() + ": imu0";
  rig.imu.noise.accel_noise_density = need<double>(imu, "accelerometer_noise_density", where);
  rig.imu.noise.accel_random_walk = need<double>(imu, "accelerometer_random_walk", where);
  rig.imu.noise.gyro_noise_density = need<double>(imu, "gyroscope_noise_density", where);
  rig.imu.noise.gyro_random_walk = need<double>(imu, "gyroscope_random_walk", where);
  rig.imu.rate_hz = need<double>(imu, "update_rate", where);
  return rig;
}

}  // namespace vifault::app
