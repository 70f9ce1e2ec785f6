#include "vifault/app/kalibr.hpp"

#include <sstream>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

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
    << "  timeshift_cam_imu: "
    << (c.timeshift_cam_imu_s == 0.0 ? std::string("0.0") : num(c.timeshift_cam_imu_s)) << "\n";
  return s.str();
}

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

}  // namespace vifault::app
