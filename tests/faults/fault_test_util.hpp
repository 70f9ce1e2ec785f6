#pragma once
// Small synthetic sequences for the fault tests: in memory, or on disk with textured PNGs.
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "vifault/core/io.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/faults/injector.hpp"
#include "vifault/faults/plan.hpp"

namespace vifault::test {

inline constexpr TimeNs kT0 = 1403715273262142976LL;  ///< a EuRoC-like Unix time stamp [ns]
inline constexpr TimeNs kImuDt = 5000000;             ///< 200 Hz
inline constexpr TimeNs kCamDt = 50000000;            ///< 20 Hz

/// A sequence without images: `frames` stereo times at 20 Hz coinciding with IMU samples at
/// 200 Hz (10 per frame), IMU with nominal white noise, and ground truth at the IMU rate.
inline Sequence make_sequence(int frames, int width = 64, int height = 48) {
  Sequence s;
  s.has_images = false;
  s.cam0.calib = euroc_cam0();
  s.cam1.calib = euroc_cam1();
  for (auto* c : {&s.cam0, &s.cam1})
    c->calib.model = CameraModel(width, height, Vec4(50.0, 50.0, 0.5 * width, 0.5 * height),
                                 DistortionModel::kRadTan, Vec4::Zero());
  const int samples = frames * 10;
  Rng rng = Rng::stream(1, "test.imu");
  const double sg = s.imu_calib.noise.gyro_noise_density * std::sqrt(s.imu_calib.rate_hz);
  const double sa = s.imu_calib.noise.accel_noise_density * std::sqrt(s.imu_calib.rate_hz);
  for (int i = 0; i < samples; ++i) {
    ImuSample m;
    m.t_ns = kT0 + i * kImuDt;
    const double t = i * 0.005;
    m.omega_B = Vec3(0.1 * std::sin(t), -0.2, 0.3 * std::cos(0.5 * t)) +
                sg * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    m.a_B = Vec3(0.5 * std::cos(t), 0.1, 9.81) +
            sa * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    s.imu.push_back(m);
    GroundTruthState g;
    g.t_ns = m.t_ns;
    g.T_W_B.p = Vec3(std::sin(t), std::cos(t), 1.0 + 0.1 * t);
    g.v_W_B = Vec3(std::cos(t), -std::sin(t), 0.1);
    s.groundtruth.push_back(g);
  }
  for (int i = 0; i < frames; ++i) {
    const TimeNs t = kT0 + i * kCamDt;
    for (auto* c : {&s.cam0, &s.cam1}) {
      c->t_ns.push_back(t);
      c->filenames.push_back(std::to_string(t) + ".png");
    }
  }
  return s;
}

/// A textured random image (uniform grey levels lo..hi, smoothed into blobs).
inline cv::Mat textured_image(int width, int height, std::uint64_t seed, int lo = 10,
                              int hi = 245) {
  Rng rng(seed);
  cv::Mat img(height, width, CV_8UC1);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c)
      img.at<std::uint8_t>(r, c) =
          static_cast<std::uint8_t>(lo + static_cast<int>(rng.uniform_int(
                                              static_cast<std::uint64_t>(hi - lo + 1))));
  return img;
}

/// Writes `s` as a EuRoC folder with PNGs under `dir` and returns it as read back.
inline Sequence write_sequence_with_images(const std::filesystem::path& dir, Sequence s) {
  s.has_images = true;
  write_euroc_metadata(dir, s);
  for (int c = 0; c < 2; ++c) {
    const CameraStream& cs = c == 0 ? s.cam0 : s.cam1;
    for (std::size_t i = 0; i < cs.t_ns.size(); ++i) {
      const cv::Mat img = textured_image(cs.calib.model.width(), cs.calib.model.height(),
                                         1000 * static_cast<std::uint64_t>(c) + i);
      cv::imwrite((dir / "mav0" / (c == 0 ? "cam0" : "cam1") / "data" / cs.filenames[i]).string(),
                  img);
    }
  }
  write_text_file(dir / "vifault.json", "{\"has_images\": true, \"seed\": 1}\n");
  return read_euroc(dir);
}

inline std::vector<TimeNs> imu_times(const Sequence& s) {
  std::vector<TimeNs> t;
  for (const auto& m : s.imu) t.push_back(m.t_ns);
  return t;
}

inline faults::FaultPlan plan_from(const std::string& json) {
  return faults::parse_fault_plan(parse_json_text(json, "test plan"), "test plan");
}

inline faults::FaultInjector injector_for(const std::string& json, const Sequence& s) {
  return faults::FaultInjector::for_sequence(plan_from(json), s, "test plan");
}

}  // namespace vifault::test
