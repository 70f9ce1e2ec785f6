// vifault_openvins: runs OpenVINS's ov_msckf (without ROS) on a EuRoC ASL folder, as a vifault
// estimator (estimators/openvins/openvins.json). It feeds the IMU and the stereo images in time
// order (an image after the first IMU sample past its time, as OpenVINS's own ROS front-ends
// do), writes the IMU pose after every processed frame once OpenVINS has initialized
// (trajectory.tum, TUM format, body = IMU frame) and each frame's processing time
// (timing.csv, timing.json).
//
// This file links OpenVINS (GPL-3.0) and is therefore distributed under the GPL-3.0 (see
// NOTICE in this folder). It is never linked into vifault.
//
//   vifault_openvins --sequence DIR --config estimator_config.yaml --calib DIR --out DIR
//                    [--set key=value]...
// --calib holds Kalibr files (camchain-imucam.yaml, imu.yaml: `vifault export kalibr`); they
// are copied beside a copy of the config under the names the config refers to, with the
// --set overrides applied to the copy.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/VioManager.h"
#include "core/VioManagerOptions.h"
#include "state/State.h"
#include "types/IMU.h"
#include "utils/opencv_yaml_parse.h"
#include "utils/print.h"
#include "utils/sensor_data.h"

namespace fs = std::filesystem;

namespace {

struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct ImuRow {
  long long t_ns;
  double w[3], a[3];
};
struct ImageRow {
  long long t_ns;
  std::string file;
};

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string x;
  while (std::getline(ss, x, ',')) {
    while (!x.empty() && (x.back() == '\r' || x.back() == ' ')) x.pop_back();
    while (!x.empty() && x.front() == ' ') x.erase(x.begin());
    f.push_back(x);
  }
  return f;
}

template <typename Fn>
void for_rows(const fs::path& file, Fn&& fn) {
  std::ifstream in(file);
  if (!in) throw Failure(file.string() + ": cannot open");
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    const auto f = split(line);
    try {
      fn(f);
    } catch (const std::exception&) {
      throw Failure(file.string() + ": line " + std::to_string(n) + " does not parse");
    }
  }
}

std::vector<ImuRow> read_imu(const fs::path& file) {
  std::vector<ImuRow> out;
  for_rows(file, [&](const std::vector<std::string>& f) {
    if (f.size() < 7) throw std::invalid_argument("columns");
    ImuRow r{std::stoll(f[0]), {}, {}};
    for (int i = 0; i < 3; ++i) r.w[i] = std::stod(f[1 + i]);
    for (int i = 0; i < 3; ++i) r.a[i] = std::stod(f[4 + i]);
    out.push_back(r);
  });
  return out;
}

std::vector<ImageRow> read_images(const fs::path& cam_dir) {
  std::vector<ImageRow> out;
  for_rows(cam_dir / "data.csv", [&](const std::vector<std::string>& f) {
    if (f.size() < 2) throw std::invalid_argument("columns");
    out.push_back({std::stoll(f[0]), (cam_dir / "data" / f[1]).string()});
  });
  return out;
}

cv::Mat load_grey(const std::string& file) {
  cv::Mat m = cv::imread(file, cv::IMREAD_GRAYSCALE);
  if (m.empty()) throw Failure(file + ": cannot read the image");
  return m;
}

// Copies the config with `key: value` lines replaced by the overrides (appended if absent).
void write_config(const fs::path& in, const fs::path& out,
                  const std::map<std::string, std::string>& set) {
  std::ifstream f(in);
  if (!f) throw Failure(in.string() + ": cannot open");
  std::map<std::string, bool> done;
  std::string line, text;
  while (std::getline(f, line)) {
    const auto colon = line.find(':');
    if (colon != std::string::npos && !line.empty() && line[0] != '#' && line[0] != ' ') {
      const std::string key = line.substr(0, colon);
      const auto it = set.find(key);
      if (it != set.end()) {
        line = key + ": " + it->second + " # set by vifault_openvins --set";
        done[key] = true;
      }
    }
    text += line + "\n";
  }
  for (const auto& [k, v] : set)
    if (!done.count(k)) text += k + ": " + v + " # set by vifault_openvins --set\n";
  std::ofstream o(out);
  o << text;
  if (!o) throw Failure(out.string() + ": cannot write");
}

// OpenCV's YAML reader wants its directive line; Kalibr's files do not have it. `extra` is
// appended (OpenVINS's IMU intrinsics, which Kalibr's imu.yaml does not hold).
void copy_kalibr(const fs::path& in, const fs::path& out, const std::string& extra = "") {
  std::ifstream f(in);
  if (!f) throw Failure(in.string() + ": cannot open (run vifault export kalibr)");
  std::stringstream ss;
  ss << f.rdbuf();
  std::ofstream o(out);
  o << "%YAML:1.0\n" << ss.str() << extra;
  if (!o) throw Failure(out.string() + ": cannot write");
}

// The IMU is calibrated (scale, misalignment and g-sensitivity are not modelled by the
// simulator): identity intrinsics and no gravity sensitivity, as OpenVINS's imu0 block names
// them.
std::string ideal_imu_intrinsics() {
  const char* eye = "    - [1.0, 0.0, 0.0]\n    - [0.0, 1.0, 0.0]\n    - [0.0, 0.0, 1.0]\n";
  const char* zero = "    - [0.0, 0.0, 0.0]\n    - [0.0, 0.0, 0.0]\n    - [0.0, 0.0, 0.0]\n";
  std::string s;
  for (const char* k : {"Tw", "R_IMUtoGYRO", "Ta", "R_IMUtoACC"}) s += std::string("  ") + k + ":\n" + eye;
  s += std::string("  Tg:\n") + zero;
  return s;
}

// The value of `key: "value"` (or unquoted) in a YAML text; empty if absent.
std::string yaml_value(const fs::path& file, const std::string& key) {
  std::ifstream f(file);
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind(key + ":", 0) != 0) continue;
    std::string v = line.substr(key.size() + 1);
    const auto hash = v.find('#');
    if (hash != std::string::npos) v = v.substr(0, hash);
    v.erase(std::remove_if(v.begin(), v.end(), [](char c) { return c == '"' || c == ' '; }), v.end());
    return v;
  }
  return "";
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double idx = p * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(idx));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (idx - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

struct Args {
  fs::path seq, config, calib, out;
  std::map<std::string, std::string> set;  ///< --set key=value overrides
};

Args parse_args(int argc, char** argv) {
  Args g;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw Failure(a + " needs a value");
      return argv[++i];
    };
    if (a == "--sequence") g.seq = value();
    else if (a == "--config") g.config = value();
    else if (a == "--calib") g.calib = value();
    else if (a == "--out") g.out = value();
    else if (a == "--set") {
      const std::string kv = value();
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) throw Failure("--set expects key=value, got " + kv);
      g.set[kv.substr(0, eq)] = kv.substr(eq + 1);
    } else {
      throw Failure("unknown argument " + a +
                    " (expected --sequence, --config, --calib, --out, --set)");
    }
  }
  if (g.seq.empty() || g.config.empty() || g.calib.empty() || g.out.empty())
    throw Failure("usage: vifault_openvins --sequence DIR --config YAML --calib DIR --out DIR "
                  "[--set key=value]...");
  return g;
}

/// OpenVINS configured from the estimator config with the overrides and the Kalibr files (all
/// written to out/config/), its threads off so that a run repeats.
std::shared_ptr<ov_msckf::VioManager> make_openvins(const Args& g,
                                                   ov_msckf::VioManagerOptions& params) {
  const fs::path cfg_dir = g.out / "config";
  fs::create_directories(cfg_dir);
  const fs::path cfg = cfg_dir / "estimator_config.yaml";
  write_config(g.config, cfg, g.set);
  const std::string imu_name = yaml_value(cfg, "relative_config_imu");
  const std::string imucam_name = yaml_value(cfg, "relative_config_imucam");
  if (imu_name.empty() || imucam_name.empty())
    throw Failure(g.config.string() + ": needs relative_config_imu and relative_config_imucam");
  copy_kalibr(g.calib / "imu.yaml", cfg_dir / imu_name, ideal_imu_intrinsics());
  copy_kalibr(g.calib / "camchain-imucam.yaml", cfg_dir / imucam_name);
  auto parser = std::make_shared<ov_core::YamlParser>(cfg.string());
  std::string verbosity = "WARNING";
  parser->parse_config("verbosity", verbosity);
  ov_core::Printer::setPrintLevel(verbosity);
  params.print_and_load(parser);
  params.use_multi_threading_subs = false;  // the initializer in this thread: repeatable
  params.use_multi_threading_pubs = false;
  if (!parser->successful())
    throw Failure(cfg.string() + ": OpenVINS could not read every parameter");
  return std::make_shared<ov_msckf::VioManager>(params);
}

/// Feeds the IMU up to and including the first sample past t_ns, from imu[k] on.
void feed_imu(ov_msckf::VioManager& sys, const std::vector<ImuRow>& imu, std::size_t& k,
              long long t_ns) {
  for (; k < imu.size(); ++k) {
    ov_core::ImuData m;
    m.timestamp = 1e-9 * static_cast<double>(imu[k].t_ns);
    m.wm << imu[k].w[0], imu[k].w[1], imu[k].w[2];
    m.am << imu[k].a[0], imu[k].a[1], imu[k].a[2];
    sys.feed_measurement_imu(m);
    if (imu[k].t_ns > t_ns) {
      ++k;
      break;
    }
  }
}

/// The TUM line of OpenVINS's IMU pose. JPL q_GtoI has the components of the Hamilton
/// quaternion of the IMU in the world. Sign first, then the magnitude's seconds and
/// nanoseconds ("-1.500000000", never "-1.-500000000"), as vifault's parse_seconds_to_ns
/// reads it.
std::string tum_line(ov_msckf::VioManager& sys) {
  const auto state = sys.get_state();
  const Eigen::Vector4d q = state->_imu->quat();
  const Eigen::Vector3d p = state->_imu->pos();
  const long long ts = static_cast<long long>(std::llround(state->_timestamp * 1e9));
  const unsigned long long mag = ts < 0 ? 0ULL - static_cast<unsigned long long>(ts)
                                        : static_cast<unsigned long long>(ts);
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                ts < 0 ? "-" : "", mag / 1000000000ULL, mag % 1000000000ULL, p(0), p(1), p(2),
                q(0), q(1), q(2), q(3));
  return buf;
}

void write_timing_summary(const fs::path& file, const std::vector<double>& times,
                          std::size_t poses, double first_pose_s) {
  std::ofstream tj(file);
  char first[32] = "null";
  if (std::isfinite(first_pose_s)) std::snprintf(first, sizeof first, "%.3f", first_pose_s);
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "{\n  \"frames\": %zu,\n  \"poses\": %zu,\n  \"first_pose_after_s\": %s,\n"
                "  \"process_ms\": {\"median\": %.4f, \"p90\": %.4f, \"p99\": %.4f, \"max\": %.4f}\n}\n",
                times.size(), poses, first, times.empty() ? 0.0 : percentile(times, 0.5),
                times.empty() ? 0.0 : percentile(times, 0.9), times.empty() ? 0.0 : percentile(times, 0.99),
                times.empty() ? 0.0 : *std::max_element(times.begin(), times.end()));
  tj << buf;
}

int run(int argc, char** argv) {
  const Args g = parse_args(argc, argv);
  ov_msckf::VioManagerOptions params;
  const auto sys = make_openvins(g, params);
  const std::vector<ImuRow> imu = read_imu(g.seq / "mav0" / "imu0" / "data.csv");
  const std::vector<ImageRow> cam0 = read_images(g.seq / "mav0" / "cam0");
  const std::vector<ImageRow> cam1 = read_images(g.seq / "mav0" / "cam1");
  // Frames in time order; a time with one camera only (the other dropped) is a mono frame.
  std::map<long long, std::pair<const ImageRow*, const ImageRow*>> frames;
  for (const auto& r : cam0) frames[r.t_ns].first = &r;
  for (const auto& r : cam1) frames[r.t_ns].second = &r;
  const bool stereo = params.state_options.num_cameras >= 2;

  std::ofstream traj(g.out / "trajectory.tum");
  traj << "# timestamp tx ty tz qx qy qz qw (OpenVINS IMU pose after each frame)\n";
  std::ofstream timing(g.out / "timing.csv");
  timing << "#t_ns,process_ms,initialized\n";
  std::vector<double> times;
  std::size_t k = 0, poses = 0;
  double first_pose_s = std::nan("");
  char buf[256];
  for (const auto& [t_ns, pair] : frames) {
    feed_imu(*sys, imu, k, t_ns);
    ov_core::CameraData c;
    c.timestamp = 1e-9 * static_cast<double>(t_ns);
    const ImageRow* rows[2] = {pair.first, pair.second};
    for (int cam = 0; cam < (stereo ? 2 : 1); ++cam) {
      if (!rows[cam]) continue;
      c.sensor_ids.push_back(cam);
      c.images.push_back(load_grey(rows[cam]->file));
      c.masks.push_back(cv::Mat::zeros(c.images.back().rows, c.images.back().cols, CV_8UC1));
    }
    if (c.sensor_ids.empty()) continue;
    const auto t0 = std::chrono::steady_clock::now();
    sys->feed_measurement_camera(c);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    times.push_back(ms);
    const bool init = sys->initialized();
    std::snprintf(buf, sizeof buf, "%lld,%.4f,%d\n", t_ns, ms, init ? 1 : 0);
    timing << buf;
    if (!init) continue;
    traj << tum_line(*sys);
    traj.flush();
    if (!poses++) first_pose_s = 1e-9 * static_cast<double>(t_ns - frames.begin()->first);
  }
  write_timing_summary(g.out / "timing.json", times, poses, first_pose_s);
  std::fprintf(stderr, "vifault_openvins: %zu frames, %zu poses, first pose after %.2f s\n",
               times.size(), poses, first_pose_s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vifault_openvins: error: %s\n", e.what());
    return 2;
  }
}
