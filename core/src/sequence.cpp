#include "vifault/core/sequence.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "csv_rows.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/png_io.hpp"
#include "vifault/core/yaml.hpp"

namespace fs = std::filesystem;

namespace vifault {

using detail::check_increasing;
using detail::for_each_csv_row;

namespace {

// Short: the numbers of the CSV and YAML files (format_double).
std::string fmt(double v) { return format_double(v); }

const char* kImuHeader =
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]";
const char* kCamHeader = "#timestamp [ns],filename";
const char* kGtHeader =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]";

Pose read_T_BS(const YAML::Node& root, const std::string& where) {
  const YAML::Node t = root["T_BS"];
  if (!t) throw InputError(where + ": key 'T_BS' missing");
  const YAML::Node d = t["data"] ? t["data"] : t;
  if (!d.IsSequence() || d.size() != 16)
    throw InputError(where + ": key 'T_BS.data' must hold 16 numbers (row-major 4x4)");
  Mat4 T;
  for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = d[i].as<double>();
  const Mat3 R = T.topLeftCorner<3, 3>();
  if (!T.allFinite() || std::abs(R.determinant() - 1.0) > 1e-3)
    throw InputError(where + ": key 'T_BS' is not a rigid transform");
  return Pose::from_matrix(T);
}

template <typename T>
T yaml_get(const YAML::Node& root, const std::string& key, const std::string& where) {
  const YAML::Node n = root[key];
  if (!n) throw InputError(where + ": key '" + key + "' missing");
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(where + ": key '" + key + "' has the wrong type");
  }
}

YAML::Node load_yaml(const fs::path& file) {
  const YAML::Node y = load_yaml_file(file);
  if (!y.IsMap()) throw InputError(file.string() + ": expected a YAML mapping of sensor keys");
  return y;
}

// Runs a sensor.yaml reader; a yaml-cpp conversion error (a key of the wrong type that the
// reader did not check itself) becomes an InputError naming the file and line.
template <typename Fn>
auto guard_yaml(const fs::path& file, Fn&& fn) {
  try {
    return fn();
  } catch (const YAML::Exception& e) {
    throw InputError(file.string() + ":" + std::to_string(e.mark.line + 1) +
                     ": wrong type of value: " + e.msg);
  }
}

Vec4 finite4(const std::vector<double>& v, const std::string& where, const char* key) {
  const Vec4 x(v[0], v[1], v[2], v[3]);
  if (!x.allFinite()) throw InputError(where + ": key '" + key + "' must hold finite numbers");
  return x;
}

std::string matrix_row_major(const Pose& T) {
  const Mat4 M = T.matrix();
  std::string s = "[";
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      s += fmt(M(r, c));
      if (r * 4 + c < 15) s += (c == 3 ? ",\n         " : ", ");
    }
  }
  return s + "]";
}

CameraStream read_camera_stream(const fs::path& dir) {
  CameraStream cs;
  cs.calib = read_camera_sensor_yaml(dir / "sensor.yaml");
  bool first = true;
  TimeNs prev = 0;
  std::unordered_map<std::string, std::string> seen;  // file name -> where it was first
  for_each_csv_row(dir / "data.csv", ',', [&](const auto& f, const std::string& where) {
    if (f.size() != 2) throw InputError(where + ": expected 2 fields (timestamp, filename)");
    const TimeNs t = parse_int64(f[0], where);
    check_increasing(prev, t, first, where);
    first = false;
    prev = t;
    cs.t_ns.push_back(imu_time_ns(cs.calib, t));
    // A file name, not a path: images are read from (and written to) DIR/data/ only.
    if (!is_plain_file_name(f[1]))
      throw InputError(where + ": '" + escape_control(f[1]) +
                       "' is not a plain file name (no '/', '.', '..' or control bytes)");
    const auto [it, fresh] = seen.emplace(std::string(f[1]), where);
    if (!fresh)
      throw InputError(where + ": file name '" + it->first + "' is also that of " + it->second);
    cs.filenames.emplace_back(f[1]);
  });
  return cs;
}

}  // namespace

fs::path Sequence::image_path(int cam, std::size_t i) const {
  const CameraStream& cs = cam == 0 ? cam0 : cam1;
  const std::string& name = cs.filenames.at(i);
  if (!is_plain_file_name(name))  // a Sequence built in code; read_euroc refuses such names
    throw InputError("camera frame " + std::to_string(i) + ": '" + escape_control(name) +
                     "' is not a plain file name");
  return root / "mav0" / (cam == 0 ? "cam0" : "cam1") / "data" / name;
}

cv::Mat Sequence::load_image(int cam, std::size_t i) const {
  const fs::path p = image_path(cam, i);
  const cv::Mat img = read_image(p);  // PNG through libspng (core/png_io.hpp)
  if (img.type() != CV_8UC1)
    throw InputError(p.string() + ": expected an 8-bit single-channel image");
  const CameraModel& m = (cam == 0 ? cam0 : cam1).calib.model;
  if (img.cols != m.width() || img.rows != m.height())
    throw InputError(p.string() + ": image is " + std::to_string(img.cols) + "x" +
                     std::to_string(img.rows) + ", sensor.yaml says " + std::to_string(m.width()) +
                     "x" + std::to_string(m.height()));
  return img;
}

// `text` as a YAML scalar value on one line: as it is when YAML reads it back unchanged and it
// holds no control byte (every comment EuRoC and vifault write), else double-quoted with
// escapes, so that a comment read from an input can never add keys or lines to a file.
static std::string yaml_scalar(const std::string& text) {
  if (text.empty()) return text;
  bool plain = escape_control(text) == text;
  if (plain) {
    try {
      const YAML::Node n = YAML::Load("k: " + text);
      plain = n.IsMap() && n.size() == 1 && n["k"].IsScalar() && n["k"].as<std::string>() == text;
    } catch (const YAML::Exception&) {
      plain = false;
    }
  }
  if (plain) return text;
  YAML::Emitter e;
  e << YAML::DoubleQuoted << text;
  return e.c_str();
}

std::string camera_sensor_yaml(const CameraCalib& c) {
  const Vec4& k = c.model.intrinsics();
  const Vec4& d = c.model.distortion();
  std::ostringstream s;
  s << "# General sensor definitions.\n"
    << "sensor_type: camera\n"
    << "comment: " << yaml_scalar(c.comment) << "\n"
    << "# Sensor extrinsics wrt. the body-frame.\n"
    << "T_BS:\n  cols: 4\n  rows: 4\n  data: " << matrix_row_major(c.T_B_C) << "\n\n"
    << "# Camera specific definitions.\n"
    << "rate_hz: " << fmt(c.rate_hz) << "\n"
    << "resolution: [" << c.model.width() << ", " << c.model.height() << "]\n"
    << "camera_model: pinhole\n"
    << "intrinsics: [" << fmt(k[0]) << ", " << fmt(k[1]) << ", " << fmt(k[2]) << ", "
    << fmt(k[3]) << "] #fu, fv, cu, cv\n"
    << "distortion_model: " << to_string(c.model.model()) << "\n"
    << "distortion_coefficients: [" << fmt(d[0]) << ", " << fmt(d[1]) << ", " << fmt(d[2])
    << ", " << fmt(d[3]) << "]\n";
  // Not in EuRoC's files: written only for a rig with a camera-IMU time shift.
  if (c.timeshift_cam_imu_s != 0.0) {
    s << "timeshift_cam_imu: " << fmt(c.timeshift_cam_imu_s) << " # [s], t_imu = t_cam + shift\n";
  }
  s << "\n";
  return s.str();
}

std::string imu_sensor_yaml(const ImuCalib& c) {
  std::ostringstream s;
  s << "#Default imu sensor yaml file\n"
    << "sensor_type: imu\n"
    << "comment: VI-Sensor IMU (ADIS16448)\n\n"
    << "# Sensor extrinsics wrt. the body-frame.\n"
    << "T_BS:\n  cols: 4\n  rows: 4\n  data: " << matrix_row_major(c.T_B_S) << "\n"
    << "rate_hz: " << fmt(c.rate_hz) << "\n\n"
    << "# inertial sensor noise model parameters (static)\n"
    << "gyroscope_noise_density: " << fmt(c.noise.gyro_noise_density)
    << "     # [ rad / s / sqrt(Hz) ]   ( gyro \"white noise\" )\n"
    << "gyroscope_random_walk: " << fmt(c.noise.gyro_random_walk)
    << "       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias diffusion )\n"
    << "accelerometer_noise_density: " << fmt(c.noise.accel_noise_density)
    << "  # [ m / s^2 / sqrt(Hz) ]   ( accel \"white noise\" )\n"
    << "accelerometer_random_walk: " << fmt(c.noise.accel_random_walk)
    << "    # [ m / s^3 / sqrt(Hz) ].  ( accel bias diffusion )\n\n";
  return s.str();
}

CameraCalib read_camera_sensor_yaml(const fs::path& file) {
  const YAML::Node y = load_yaml(file);
  return guard_yaml(file, [&] {
  const std::string w = file.string();
  CameraCalib c;
  c.comment = y["comment"] ? y["comment"].as<std::string>() : "";
  c.T_B_C = read_T_BS(y, w);
  c.rate_hz = yaml_get<double>(y, "rate_hz", w);
  if (!(c.rate_hz > 0.0) || !std::isfinite(c.rate_hz))
    throw InputError(w + ": key 'rate_hz' must be positive and finite");
  const auto res = yaml_get<std::vector<int>>(y, "resolution", w);
  if (res.size() != 2 || res[0] <= 0 || res[1] <= 0)
    throw InputError(w + ": key 'resolution' must be [width, height] with positive values");
  const auto model = yaml_get<std::string>(y, "camera_model", w);
  if (model != "pinhole") throw InputError(w + ": key 'camera_model': only 'pinhole' is supported");
  const auto intr = yaml_get<std::vector<double>>(y, "intrinsics", w);
  if (intr.size() != 4) throw InputError(w + ": key 'intrinsics' must hold fu, fv, cu, cv");
  DistortionModel dm;
  try {
    dm = distortion_model_from_string(yaml_get<std::string>(y, "distortion_model", w));
  } catch (const InputError& e) {
    throw InputError(w + ": key 'distortion_model': " + e.what());
  }
  const auto dist = yaml_get<std::vector<double>>(y, "distortion_coefficients", w);
  if (dist.size() != 4) throw InputError(w + ": key 'distortion_coefficients' must hold 4 numbers");
  const Vec4 k = finite4(intr, w, "intrinsics");
  if (!(k[0] > 0.0 && k[1] > 0.0))
    throw InputError(w + ": key 'intrinsics': focal lengths fu, fv must be positive");
  c.model = CameraModel(res[0], res[1], k, dm, finite4(dist, w, "distortion_coefficients"));
  if (y["timeshift_cam_imu"]) {
    c.timeshift_cam_imu_s = yaml_get<double>(y, "timeshift_cam_imu", w);
    check_timeshift(c.timeshift_cam_imu_s, w);
  }
  return c;
  });
}

ImuCalib read_imu_sensor_yaml(const fs::path& file) {
  const YAML::Node y = load_yaml(file);
  return guard_yaml(file, [&] {
  const std::string w = file.string();
  ImuCalib c;
  if (y["T_BS"]) c.T_B_S = read_T_BS(y, w);
  c.rate_hz = yaml_get<double>(y, "rate_hz", w);
  c.noise.gyro_noise_density = yaml_get<double>(y, "gyroscope_noise_density", w);
  c.noise.gyro_random_walk = yaml_get<double>(y, "gyroscope_random_walk", w);
  c.noise.accel_noise_density = yaml_get<double>(y, "accelerometer_noise_density", w);
  c.noise.accel_random_walk = yaml_get<double>(y, "accelerometer_random_walk", w);
  for (double v : {c.rate_hz, c.noise.gyro_noise_density, c.noise.gyro_random_walk,
                   c.noise.accel_noise_density, c.noise.accel_random_walk})
    if (!(v > 0.0) || !std::isfinite(v))
      throw InputError(w + ": rate and noise parameters must be positive and finite");
  return c;
  });
}

void write_imu_csv(const fs::path& file, const std::vector<ImuSample>& imu) {
  std::string s = std::string(kImuHeader) + "\n";
  s.reserve(imu.size() * 120);
  for (const auto& m : imu) {
    s += std::to_string(m.t_ns);
    for (int i = 0; i < 3; ++i) s += "," + fmt(m.omega_B[i]);
    for (int i = 0; i < 3; ++i) s += "," + fmt(m.a_B[i]);
    s += "\n";
  }
  write_text_file(file, s);
}

std::vector<ImuSample> read_imu_csv(const fs::path& file) {
  std::vector<ImuSample> out;
  for_each_csv_row(file, ',', [&](const auto& f, const std::string& where) {
    if (f.size() != 7) throw InputError(where + ": expected 7 fields (t, w_xyz, a_xyz), got " +
                                        std::to_string(f.size()));
    ImuSample m;
    m.t_ns = parse_int64(f[0], where);
    check_increasing(out.empty() ? 0 : out.back().t_ns, m.t_ns, out.empty(), where);
    for (int i = 0; i < 3; ++i) m.omega_B[i] = parse_double(f[1 + i], where);
    for (int i = 0; i < 3; ++i) m.a_B[i] = parse_double(f[4 + i], where);
    out.push_back(m);
  });
  return out;
}

void write_camera_csv(const fs::path& file, const CameraStream& cam) {
  std::string s = std::string(kCamHeader) + "\n";
  for (std::size_t i = 0; i < cam.t_ns.size(); ++i)
    s += std::to_string(camera_stamp_ns(cam.calib, cam.t_ns[i])) + "," + cam.filenames[i] + "\n";
  write_text_file(file, s);
}

void write_groundtruth_csv(const fs::path& file, const std::vector<GroundTruthState>& gt) {
  std::string s = std::string(kGtHeader) + "\n";
  s.reserve(gt.size() * 250);
  for (const auto& g : gt) {
    const Quat& q = g.T_W_B.q;
    s += std::to_string(g.t_ns);
    for (int i = 0; i < 3; ++i) s += "," + fmt(g.T_W_B.p[i]);
    s += "," + fmt(q.w()) + "," + fmt(q.x()) + "," + fmt(q.y()) + "," + fmt(q.z());
    for (int i = 0; i < 3; ++i) s += "," + fmt(g.v_W_B[i]);
    for (int i = 0; i < 3; ++i) s += "," + fmt(g.bg[i]);
    for (int i = 0; i < 3; ++i) s += "," + fmt(g.ba[i]);
    s += "\n";
  }
  write_text_file(file, s);
}

std::vector<GroundTruthState> read_groundtruth_csv(const fs::path& file) {
  std::vector<GroundTruthState> out;
  for_each_csv_row(file, ',', [&](const auto& f, const std::string& where) {
    if (f.size() != 17 && f.size() != 8)
      throw InputError(where + ": expected 17 fields (t, p, q wxyz, v, bg, ba), got " +
                       std::to_string(f.size()));
    GroundTruthState g;
    g.t_ns = parse_int64(f[0], where);
    check_increasing(out.empty() ? 0 : out.back().t_ns, g.t_ns, out.empty(), where);
    double v[16] = {};
    for (std::size_t i = 1; i < f.size(); ++i) v[i - 1] = parse_double(f[i], where);
    const Quat q(v[3], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-2)
      throw InputError(where + ": quaternion (w x y z) does not have unit norm");
    g.T_W_B = Pose(q, Vec3(v[0], v[1], v[2]));
    if (f.size() == 17) {
      g.v_W_B = Vec3(v[7], v[8], v[9]);
      g.bg = Vec3(v[10], v[11], v[12]);
      g.ba = Vec3(v[13], v[14], v[15]);
    }
    out.push_back(g);
  });
  return out;
}

void write_euroc_metadata(const fs::path& dir, const Sequence& seq) {
  const fs::path mav = dir / "mav0";
  fs::create_directories(mav / "imu0");
  fs::create_directories(mav / "state_groundtruth_estimate0");
  const CameraStream* cams[2] = {&seq.cam0, &seq.cam1};
  for (int c = 0; c < 2; ++c) {
    const fs::path cd = mav / (c == 0 ? "cam0" : "cam1");
    fs::create_directories(cd / "data");
    write_camera_csv(cd / "data.csv", *cams[c]);
    write_text_file(cd / "sensor.yaml", camera_sensor_yaml(cams[c]->calib));
  }
  write_imu_csv(mav / "imu0" / "data.csv", seq.imu);
  write_text_file(mav / "imu0" / "sensor.yaml", imu_sensor_yaml(seq.imu_calib));
  if (!seq.groundtruth.empty()) {
    write_groundtruth_csv(mav / "state_groundtruth_estimate0" / "data.csv", seq.groundtruth);
    write_text_file(mav / "state_groundtruth_estimate0" / "sensor.yaml",
                    "# Additional sensor information\nsensor_type: visual-inertial\n"
                    "comment: exact ground truth from the vifault simulator\n");
  }
  write_text_file(mav / "body.yaml", "# Body frame is the IMU frame\ncomment: vifault body\n");
}

Sequence read_euroc(const fs::path& dir_in) {
  fs::path dir = dir_in;
  if (dir.filename() == "mav0") dir = dir.parent_path();
  if (!fs::is_directory(dir / "mav0"))
    throw InputError(dir_in.string() + ": not a EuRoC ASL folder (no mav0/ inside)");
  Sequence seq;
  seq.root = dir;
  const fs::path mav = dir / "mav0";
  seq.cam0 = read_camera_stream(mav / "cam0");
  seq.cam1 = read_camera_stream(mav / "cam1");
  for (const char* cam : {"cam0", "cam1"})
    if ((cam[3] == '0' ? seq.cam0 : seq.cam1).t_ns.empty())
      throw InputError((mav / cam / "data.csv").string() + ": no camera frames");
  seq.imu_calib = read_imu_sensor_yaml(mav / "imu0" / "sensor.yaml");
  seq.imu = read_imu_csv(mav / "imu0" / "data.csv");
  if (seq.imu.empty()) throw InputError((mav / "imu0" / "data.csv").string() + ": no IMU samples");
  const fs::path gt = mav / "state_groundtruth_estimate0" / "data.csv";
  if (fs::exists(gt)) seq.groundtruth = read_groundtruth_csv(gt);
  const fs::path meta = dir / "vifault.json";
  if (fs::exists(meta)) {
    const Json j = load_json_file(meta);
    if (!j.is_object()) throw InputError(meta.string() + ": top level: expected a JSON object");
    if (j.contains("has_images")) {
      if (!j["has_images"].is_boolean())
        throw InputError(meta.string() + ": key 'has_images': expected true or false");
      seq.has_images = j["has_images"].get<bool>();
    }
  }
  return seq;
}

}  // namespace vifault
