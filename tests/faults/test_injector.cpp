// Every fault type: exactly the intended frames / samples change, with the intended effect.
#include <doctest/doctest.h>

#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/core.hpp>

#include "fault_test_util.hpp"

using namespace vifault;
using namespace vifault::faults;
using vifault::test::injector_for;
using vifault::test::kCamDt;
using vifault::test::kImuDt;
using vifault::test::kT0;
using vifault::test::make_sequence;
using vifault::test::textured_image;

namespace {

// Frame i's images: cam0 seed i, cam1 seed 100000 + i (distinct, textured).
std::vector<StereoFrame> input_frames(const Sequence& s, int w = 32, int h = 24) {
  std::vector<StereoFrame> v;
  for (std::size_t i = 0; i < s.cam0.t_ns.size(); ++i) {
    StereoFrame f;
    f.index = static_cast<std::int64_t>(i);
    f.t_ns = s.cam0.t_ns[i];
    f.left = textured_image(w, h, i);
    f.right = textured_image(w, h, 100000 + i);
    v.push_back(f);
  }
  return v;
}

std::vector<StereoFrame> run_frames(FaultInjector& inj, const std::vector<StereoFrame>& in) {
  std::vector<StereoFrame> out;
  for (const auto& f : in) {
    StereoFrame g = f;
    inj.apply_frame(g);
    out.push_back(g);
  }
  return out;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  return a.size() == b.size() && cv::countNonZero(a != b) == 0;
}

// Indices (per stream) of the events of a fault with a given action.
std::set<std::int64_t> event_indices(const FaultInjector& inj, EventStream s,
                                     const std::string& action) {
  std::set<std::int64_t> r;
  for (const auto& e : inj.events())
    if (e.stream == s && e.action.rfind(action, 0) == 0) r.insert(e.index);
  return r;
}

std::set<std::int64_t> range(std::int64_t a, std::int64_t b) {
  std::set<std::int64_t> r;
  for (auto i = a; i < b; ++i) r.insert(i);
  return r;
}

struct Stats {
  double mean = 0.0, std = 0.0;
  std::size_t n = 0;
};
Stats stats(const std::vector<double>& v) {
  Stats s;
  s.n = v.size();
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  for (double x : v) s.std += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(s.std / static_cast<double>(v.size() - 1));
  return s;
}

double nominal_gyro_sigma(const Sequence& s) {
  return s.imu_calib.noise.gyro_noise_density * std::sqrt(s.imu_calib.rate_hz);
}
double nominal_accel_sigma(const Sequence& s) {
  return s.imu_calib.noise.accel_noise_density * std::sqrt(s.imu_calib.rate_hz);
}

}  // namespace

TEST_CASE("camera_drop: exactly the frames of the window, on the chosen cameras") {
  const Sequence s = make_sequence(100);
  const auto in = input_frames(s);
  auto inj = injector_for(R"({"faults": [
    {"id": "blackout", "type": "camera_drop", "start": {"frame": 20}, "duration": {"frames": 10}},
    {"id": "right", "type": "camera_drop", "start": {"frame": 60}, "duration": {"frames": 5}, "streams": ["cam1"]}]})", s);
  const auto out = run_frames(inj, in);
  for (std::size_t i = 0; i < out.size(); ++i) {
    CAPTURE(i);
    const bool both = i >= 20 && i < 30;
    const bool right = i >= 60 && i < 65;
    CHECK(out[i].left.empty() == both);
    CHECK(out[i].right.empty() == (both || right));
    if (!out[i].left.empty()) CHECK(out[i].left.data == in[i].left.data);  // untouched, no copy
    CHECK(out[i].t_ns == in[i].t_ns);
  }
  CHECK(event_indices(inj, EventStream::kCam0, "dropped") == range(20, 30));
  std::set<std::int64_t> r1 = range(20, 30);
  for (auto i : range(60, 65)) r1.insert(i);
  CHECK(event_indices(inj, EventStream::kCam1, "dropped") == r1);
  CHECK(inj.events().size() == 25);
  const Json sum = inj.summary();
  CHECK(sum["faults"][0]["counts"]["cam0"]["dropped"] == 10);
  CHECK(sum["cam0_frames_out"] == 90);
  CHECK(sum["cam1_frames_out"] == 85);
}

TEST_CASE("camera_random_drop: rate p, only in the window, independent of iteration order") {
  const Sequence s = make_sequence(4000);
  const std::string plan = R"({"seed": 11, "faults": [
    {"id": "rnd", "type": "camera_random_drop", "probability": 0.3, "start": {"frame": 1000}, "duration": {"frames": 2000}}]})";
  auto inj = injector_for(plan, s);
  const cv::Mat img(2, 2, CV_8UC1, cv::Scalar(7));
  std::vector<int> dropped(4000, 0);
  for (int i = 0; i < 4000; ++i) {
    StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, img, img};
    inj.apply_frame(f);
    CHECK(f.left.empty() == f.right.empty());  // the stereo frame is dropped as a whole
    dropped[static_cast<std::size_t>(i)] = f.left.empty();
  }
  int n = 0;
  for (int i = 0; i < 4000; ++i) {
    if (i < 1000 || i >= 3000) CHECK(dropped[static_cast<std::size_t>(i)] == 0);
    n += dropped[static_cast<std::size_t>(i)];
  }
  // Binomial(2000, 0.3): std 20.5 frames; 4 sigma.
  CHECK(std::abs(n - 600) < 82);
  // Same decisions when only every third frame is processed, in a fresh injector.
  auto inj2 = injector_for(plan, s);
  for (int i = 0; i < 4000; i += 3) {
    StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, img, img};
    inj2.apply_frame(f);
    CHECK(static_cast<int>(f.left.empty()) == dropped[static_cast<std::size_t>(i)]);
  }
  // independent: each camera separately, each at rate p, not always together.
  auto inj3 = injector_for(R"({"faults": [{"id": "rnd", "type": "camera_random_drop", "probability": 0.5,
    "independent": true, "start": {"frame": 0}, "duration": "end"}]})", s);
  int l = 0, r = 0, differ = 0;
  for (int i = 0; i < 4000; ++i) {
    StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, img, img};
    inj3.apply_frame(f);
    l += f.left.empty();
    r += f.right.empty();
    differ += f.left.empty() != f.right.empty();
  }
  CHECK(std::abs(l - 2000) < 127);  // std 31.6
  CHECK(std::abs(r - 2000) < 127);
  CHECK(std::abs(differ - 2000) < 127);
}

TEST_CASE("camera_noise: additive Gaussian with std sigma, per camera independent, clamped") {
  const Sequence s = make_sequence(10);
  auto inj = injector_for(R"({"faults": [{"id": "n", "type": "camera_noise", "sigma": 10,
    "start": {"frame": 2}, "duration": {"frames": 3}}]})", s);
  const cv::Mat grey(256, 256, CV_8UC1, cv::Scalar(128));
  for (int i = 0; i < 10; ++i) {
    StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, grey, grey};
    inj.apply_frame(f);
    CAPTURE(i);
    if (i < 2 || i >= 5) {
      CHECK(f.left.data == grey.data);
      continue;
    }
    CHECK(same(grey, cv::Mat(256, 256, CV_8UC1, cv::Scalar(128))));  // input untouched
    for (const cv::Mat* m : {&f.left, &f.right}) {
      std::vector<double> d;
      for (int r = 0; r < 256; ++r)
        for (int c = 0; c < 256; ++c) d.push_back(m->at<std::uint8_t>(r, c) - 128.0);
      const Stats st = stats(d);
      // 65536 pixels: std of the sample std ~0.28%; rounding adds 1/12 grey^2 of variance.
      CHECK(st.std == doctest::Approx(std::sqrt(100.0 + 1.0 / 12.0)).epsilon(0.015));
      CHECK(std::abs(st.mean) < 4 * 10.0 / 256.0);
    }
    CHECK(!same(f.left, f.right));
  }
  // Clamping at 0: E[max(0, round(N(0, 50)))] = 50 / sqrt(2 pi) = 19.95.
  auto inj2 = injector_for(R"({"faults": [{"id": "n", "type": "camera_noise", "sigma": 50,
    "start": {"frame": 0}, "duration": "end", "streams": ["cam0"]}]})", s);
  const cv::Mat black(256, 256, CV_8UC1, cv::Scalar(0));
  StereoFrame f{s.cam0.t_ns[0], 0, black, black};
  inj2.apply_frame(f);
  CHECK(cv::mean(f.left)[0] == doctest::Approx(50.0 / std::sqrt(2.0 * M_PI)).epsilon(0.02));
  CHECK(f.right.data == black.data);
}

TEST_CASE("camera_occlusion: covers the fraction, fixed or per-frame blobs, opaque or blurred") {
  const Sequence s = make_sequence(10);
  const cv::Mat img = textured_image(200, 150, 5, 10, 245);
  auto run = [&](const std::string& plan, int i) {
    auto inj = injector_for(plan, s);
    StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, img, img};
    inj.apply_frame(f);
    return f;
  };
  const std::string opaque = R"({"faults": [{"id": "o", "type": "camera_occlusion", "fraction": 0.1,
    "value": 0, "start": {"frame": 1}, "duration": "end"}]})";
  const StereoFrame f1 = run(opaque, 1);
  const StereoFrame f2 = run(opaque, 2);
  const double covered = 1.0 - cv::countNonZero(f1.left) / (200.0 * 150.0);
  // One disc of area 3000 px rasterised: the error is a fraction of its perimeter (~194 px).
  CHECK(covered == doctest::Approx(0.1).epsilon(0.02));
  CHECK(same(f1.left, f2.left));    // a fixed blob (lens dirt)
  CHECK(!same(f1.left, f1.right));  // each camera its own blob
  const cv::Mat unchanged = (f1.left == img);
  CHECK(cv::countNonZero(unchanged) == 200 * 150 - cv::countNonZero(f1.left == 0));
  // per_frame: new positions each frame.
  const std::string moving = R"({"faults": [{"id": "o", "type": "camera_occlusion", "fraction": 0.1,
    "per_frame": true, "start": {"frame": 1}, "duration": "end"}]})";
  CHECK(!same(run(moving, 1).left, run(moving, 2).left));
  // 4 blobs, blur mode: the pixels outside the blobs are unchanged; inside they are smoothed.
  const StereoFrame fb = run(R"({"faults": [{"id": "o", "type": "camera_occlusion", "fraction": 0.2,
    "blobs": 4, "mode": "blur", "blur_sigma_px": 6, "start": {"frame": 0}, "duration": "end"}]})", 0);
  const double changed = cv::countNonZero(fb.left != img) / (200.0 * 150.0);
  CHECK(changed > 0.15);  // overlapping discs and unchanged pixels inside make it a bit less
  CHECK(changed <= 0.205);
  // Full coverage.
  const StereoFrame ff = run(R"({"faults": [{"id": "o", "type": "camera_occlusion", "fraction": 1,
    "value": 77, "start": {"frame": 0}, "duration": "end"}]})", 0);
  CHECK(cv::countNonZero(ff.left != 77) == 0);
}

TEST_CASE("camera_exposure: out = saturate(gain * in + offset) exactly, in the window only") {
  const Sequence s = make_sequence(10);
  auto inj = injector_for(R"({"faults": [{"id": "e", "type": "camera_exposure", "gain": 2.0,
    "offset": -10, "start": {"frame": 3}, "duration": {"frames": 2}, "streams": ["cam0"]}]})", s);
  const auto in = input_frames(s);
  const auto out = run_frames(inj, in);
  for (int i = 0; i < 10; ++i) {
    CAPTURE(i);
    CHECK(out[static_cast<std::size_t>(i)].right.data == in[static_cast<std::size_t>(i)].right.data);
    if (i < 3 || i >= 5) {
      CHECK(out[static_cast<std::size_t>(i)].left.data == in[static_cast<std::size_t>(i)].left.data);
      continue;
    }
    const cv::Mat& a = in[static_cast<std::size_t>(i)].left;
    const cv::Mat& b = out[static_cast<std::size_t>(i)].left;
    int bad = 0, saturated = 0;
    for (int r = 0; r < a.rows; ++r)
      for (int c = 0; c < a.cols; ++c) {
        const int want = std::clamp(2 * a.at<std::uint8_t>(r, c) - 10, 0, 255);
        bad += b.at<std::uint8_t>(r, c) != want;
        saturated += want == 255;
      }
    CHECK(bad == 0);
    CHECK(saturated > 0);
  }
}

TEST_CASE("camera_blur: motion and defocus kernels spread an impulse over their support") {
  const Sequence s = make_sequence(4);
  cv::Mat impulse = cv::Mat::zeros(41, 41, CV_8UC1);
  impulse.at<std::uint8_t>(20, 20) = 255;
  auto run = [&](const std::string& sev) {
    auto inj = injector_for(R"({"faults": [{"id": "b", "type": "camera_blur", )" + sev +
                                R"(, "start": {"frame": 0}, "duration": "end"}]})", s);
    StereoFrame f{s.cam0.t_ns[0], 0, impulse, impulse};
    inj.apply_frame(f);
    return f.left;
  };
  const cv::Mat m = run(R"("kernel": "motion", "length_px": 9, "angle_deg": 0)");
  CHECK(cv::countNonZero(m) == 9);
  for (int u = 16; u <= 24; ++u) CHECK(m.at<std::uint8_t>(20, u) == 28);  // round(255 / 9)
  const cv::Mat v = run(R"("kernel": "motion", "length_px": 5, "angle_deg": 90)");
  CHECK(cv::countNonZero(v) == 5);
  for (int r = 18; r <= 22; ++r) CHECK(v.at<std::uint8_t>(r, 20) == 51);
  const cv::Mat d = run(R"("kernel": "defocus", "radius_px": 3)");
  CHECK(cv::countNonZero(d) == 29);  // integer points with u^2 + v^2 <= 9
  CHECK(d.at<std::uint8_t>(20, 23) == 9);  // round(255 / 29)
  CHECK(d.at<std::uint8_t>(22, 22) == 9);  // (2, 2): 8 <= 9, inside
  CHECK(d.at<std::uint8_t>(23, 22) == 0);  // (2, 3): 13 > 9, outside
}

TEST_CASE("camera_freeze: the last frame before the window is repeated through the window") {
  const Sequence s = make_sequence(30);
  const auto in = input_frames(s);
  auto inj = injector_for(R"({"faults": [{"id": "f", "type": "camera_freeze",
    "start": {"frame": 10}, "duration": {"frames": 10}, "streams": ["cam1"]}]})", s);
  const auto out = run_frames(inj, in);
  for (int i = 0; i < 30; ++i) {
    const auto u = static_cast<std::size_t>(i);
    CAPTURE(i);
    CHECK(out[u].left.data == in[u].left.data);
    CHECK(same(out[u].right, (i >= 10 && i < 20) ? in[9].right : in[u].right));
    CHECK(out[u].t_ns == in[u].t_ns);  // the time stamps go on
  }
  CHECK(event_indices(inj, EventStream::kCam1, "frozen") == range(10, 20));
  CHECK(event_indices(inj, EventStream::kCam0, "frozen").empty());
}

TEST_CASE("camera_desync: one camera delivers the image of lag frames earlier") {
  const Sequence s = make_sequence(30);
  const auto in = input_frames(s);
  auto inj = injector_for(R"({"faults": [{"id": "d", "type": "camera_desync", "lag_frames": 2,
    "start": {"frame": 0}, "duration": {"frames": 20}, "streams": ["cam1"]}]})", s);
  const auto out = run_frames(inj, in);
  for (int i = 0; i < 30; ++i) {
    const auto u = static_cast<std::size_t>(i);
    CAPTURE(i);
    CHECK(out[u].left.data == in[u].left.data);
    if (i < 2) {
      CHECK(out[u].right.empty());  // no earlier frame to deliver
    } else if (i < 20) {
      CHECK(same(out[u].right, in[u - 2].right));
    } else {
      CHECK(out[u].right.data == in[u].right.data);
    }
  }
  CHECK(event_indices(inj, EventStream::kCam1, "delayed_frames=2") == range(2, 20));
  CHECK(event_indices(inj, EventStream::kCam1, "dropped_no_delayed_frame") == range(0, 2));
}

TEST_CASE("camera_time_offset and camera_jitter: time stamps change, order kept") {
  const Sequence s = make_sequence(2000);
  const cv::Mat img(2, 2, CV_8UC1, cv::Scalar(1));
  auto run = [&](const std::string& plan) {
    auto inj = injector_for(plan, s);
    std::vector<StereoFrame> out;
    for (int i = 0; i < 2000; ++i) {
      StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, img, img};
      inj.apply_frame(f);
      out.push_back(f);
    }
    return std::make_pair(out, inj.summary());
  };
  // +60 ms (more than a frame period) on frames 100..109: frame 110 would come before 109.
  const auto [o1, s1] = run(R"({"faults": [{"id": "t", "type": "camera_time_offset", "offset_s": 0.06,
    "start": {"frame": 100}, "duration": {"frames": 10}}]})");
  for (int i = 0; i < 2000; ++i) {
    const auto u = static_cast<std::size_t>(i);
    CAPTURE(i);
    CHECK(o1[u].t_ns == s.cam0.t_ns[u] + ((i >= 100 && i < 110) ? 60000000 : 0));
    CHECK(o1[u].left.empty() == (i == 110));
  }
  CHECK(s1["faults"][0]["counts"]["cam0"]["shifted_ns"] == 10);
  CHECK(s1["faults"][0]["counts"]["cam0"]["dropped_out_of_order"] == 1);
  // Jitter: std sigma_s (clamping at 0.45 x 50 ms is 22 sigma away for 1 ms).
  const auto [o2, s2] = run(R"({"faults": [{"id": "j", "type": "camera_jitter", "sigma_s": 0.001,
    "start": {"frame": 0}, "duration": "end"}]})");
  std::vector<double> d;
  for (std::size_t i = 0; i < 2000; ++i) d.push_back(ns_to_s(o2[i].t_ns - s.cam0.t_ns[i]));
  const Stats st = stats(d);
  CHECK(st.std == doctest::Approx(0.001).epsilon(0.07));  // 2000 draws: 1.6% std error
  CHECK(std::abs(st.mean) < 4 * 0.001 / std::sqrt(2000.0));
  // Huge jitter is clamped so the order never changes.
  const auto [o3, s3] = run(R"({"faults": [{"id": "j", "type": "camera_jitter", "sigma_s": 1,
    "start": {"frame": 0}, "duration": "end"}]})");
  for (std::size_t i = 0; i < 2000; ++i) {
    CHECK(std::abs(o3[i].t_ns - s.cam0.t_ns[i]) <= 22500000);
    if (i > 0) CHECK(o3[i].t_ns > o3[i - 1].t_ns);
    CHECK(!o3[i].left.empty());
  }
}

TEST_CASE("imu_noise: total std = factor x nominal, only in the window, on the chosen sensors") {
  const Sequence s = make_sequence(3000);  // 30000 samples
  auto inj = injector_for(R"({"faults": [{"id": "n", "type": "imu_noise", "factor": 5,
    "start": {"sample": 5000}, "duration": {"samples": 20000}}]})", s);
  const auto out = inj.apply_imu(s.imu);
  REQUIRE(out.size() == s.imu.size());
  // The test sequence's IMU = smooth signal + nominal white noise: compare the extra noise with
  // nominal * sqrt(factor^2 - 1), and the total with factor x nominal.
  std::vector<double> eg, ea;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Vec3 dg = out[i].omega_B - s.imu[i].omega_B;
    const Vec3 da = out[i].a_B - s.imu[i].a_B;
    if (i < 5000 || i >= 25000) {
      CHECK(dg == Vec3::Zero());
      CHECK(da == Vec3::Zero());
      continue;
    }
    for (int a = 0; a < 3; ++a) {
      eg.push_back(dg[a]);
      ea.push_back(da[a]);
    }
  }
  const double g0 = nominal_gyro_sigma(s), a0 = nominal_accel_sigma(s);
  // 60000 values: std error 0.3%.
  CHECK(stats(eg).std == doctest::Approx(g0 * std::sqrt(24.0)).epsilon(0.015));
  CHECK(stats(ea).std == doctest::Approx(a0 * std::sqrt(24.0)).epsilon(0.015));
  CHECK(std::abs(stats(eg).mean) < 4 * g0 * std::sqrt(24.0) / std::sqrt(60000.0));
  // Total noise about the noise-free signal (the test sequence's signal is known).
  std::vector<double> tg;
  for (std::size_t i = 5000; i < 25000; ++i) {
    const double t = static_cast<double>(i) * 0.005;
    const Vec3 clean(0.1 * std::sin(t), -0.2, 0.3 * std::cos(0.5 * t));
    for (int a = 0; a < 3; ++a) tg.push_back(out[i].omega_B[a] - clean[a]);
  }
  CHECK(stats(tg).std == doctest::Approx(5.0 * g0).epsilon(0.015));
  CHECK(event_indices(inj, EventStream::kImu, "noise") == range(5000, 25000));
  // Gyro only.
  auto inj2 = injector_for(R"({"faults": [{"id": "n", "type": "imu_noise", "factor": 2, "sensors": ["gyro"],
    "start": {"sample": 0}, "duration": "end"}]})", s);
  const auto out2 = inj2.apply_imu(s.imu);
  for (std::size_t i = 0; i < out2.size(); i += 97) CHECK(out2[i].a_B == s.imu[i].a_B);
  CHECK(out2[5].omega_B != s.imu[5].omega_B);
}

TEST_CASE("imu_scale, imu_bias_step, imu_bias_drift: exact values") {
  const Sequence s = make_sequence(100);  // 1000 samples
  auto inj = injector_for(R"({"faults": [
    {"id": "scale", "type": "imu_scale", "factor": 3, "sensors": ["accel"], "start": {"sample": 100}, "duration": {"samples": 50}},
    {"id": "step", "type": "imu_bias_step", "gyro_offset": [0.1, 0, -0.2], "accel_offset": 0.5, "start": {"sample": 300}, "duration": {"samples": 10}},
    {"id": "drift", "type": "imu_bias_drift", "gyro_rate": 0.01, "accel_rate": [0, 0, 0.2], "start": {"time_s": 2.0}, "duration": "end"}]})", s);
  const auto out = inj.apply_imu(s.imu);
  REQUIRE(out.size() == 1000);
  for (std::size_t i = 0; i < 1000; ++i) {
    CAPTURE(i);
    Vec3 g = s.imu[i].omega_B, a = s.imu[i].a_B;
    if (i >= 100 && i < 150) a *= 3.0;
    if (i >= 300 && i < 310) {
      g += Vec3(0.1, 0.0, -0.2);
      a += Vec3::Constant(0.5);
    }
    if (i >= 400) {  // 2.0 s at 200 Hz; ramp rate * (t - t_start)
      const double dt = static_cast<double>(i - 400) * 0.005;
      g += Vec3::Constant(0.01 * dt);
      a += Vec3(0.0, 0.0, 0.2 * dt);
    }
    CHECK((out[i].omega_B - g).norm() < 1e-15);
    CHECK((out[i].a_B - a).norm() < 1e-13);
    CHECK(out[i].t_ns == s.imu[i].t_ns);
  }
  CHECK(event_indices(inj, EventStream::kImu, "scaled") == range(100, 150));
  CHECK(event_indices(inj, EventStream::kImu, "bias_step") == range(300, 310));
  CHECK(event_indices(inj, EventStream::kImu, "bias_drift") == range(400, 1000));
  // The ramp at the last sample: 0.01 rad/s^2 * 2.995 s.
  CHECK(out[999].omega_B.x() - s.imu[999].omega_B.x() == doctest::Approx(0.02995).epsilon(1e-12));
}

TEST_CASE("imu_dropout: no samples in the window") {
  const Sequence s = make_sequence(200);
  auto inj = injector_for(R"({"faults": [{"id": "d", "type": "imu_dropout",
    "start": {"time_s": 2.5}, "duration": {"samples": 100}}]})", s);
  const auto out = inj.apply_imu(s.imu);
  REQUIRE(out.size() == 1900);
  std::set<TimeNs> kept;
  for (const auto& m : out) kept.insert(m.t_ns);
  for (std::size_t i = 0; i < s.imu.size(); ++i) CHECK(kept.count(s.imu[i].t_ns) == (i >= 500 && i < 600 ? 0u : 1u));
  CHECK(event_indices(inj, EventStream::kImu, "removed") == range(500, 600));
  CHECK(inj.summary()["imu_samples_out"] == 1900);
}

TEST_CASE("imu_saturation: values clipped per axis, events only where clipped") {
  const Sequence s = make_sequence(100);
  auto inj = injector_for(R"({"faults": [{"id": "sat", "type": "imu_saturation", "gyro_limit": 0.25,
    "accel_limit": 9.5, "start": {"sample": 0}, "duration": "end"}]})", s);
  const auto out = inj.apply_imu(s.imu);
  std::set<std::int64_t> clipped;
  for (std::size_t i = 0; i < out.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      CHECK(out[i].omega_B[a] == std::clamp(s.imu[i].omega_B[a], -0.25, 0.25));
      CHECK(out[i].a_B[a] == std::clamp(s.imu[i].a_B[a], -9.5, 9.5));
    }
    if (out[i].omega_B != s.imu[i].omega_B || out[i].a_B != s.imu[i].a_B)
      clipped.insert(static_cast<std::int64_t>(i));
  }
  CHECK(clipped.size() == 1000);  // a_z = 9.81 +- 0.028 > 9.5 everywhere
  CHECK(event_indices(inj, EventStream::kImu, "clipped") == clipped);
}

TEST_CASE("imu_spike: outliers of the given magnitude at rate p") {
  const Sequence s = make_sequence(2000);  // 20000 samples
  auto inj = injector_for(R"({"faults": [{"id": "sp", "type": "imu_spike", "probability": 0.05,
    "gyro_magnitude": 2.0, "accel_magnitude": 30, "start": {"sample": 10000}, "duration": "end"}]})", s);
  const auto out = inj.apply_imu(s.imu);
  const auto ev = event_indices(inj, EventStream::kImu, "spike");
  for (std::size_t i = 0; i < out.size(); ++i) {
    const bool hit = ev.count(static_cast<std::int64_t>(i)) > 0;
    if (i < 10000) CHECK(!hit);
    if (hit) {
      CHECK((out[i].omega_B - s.imu[i].omega_B).norm() == doctest::Approx(2.0).epsilon(1e-12));
      CHECK((out[i].a_B - s.imu[i].a_B).norm() == doctest::Approx(30.0).epsilon(1e-12));
    } else {
      CHECK(out[i].omega_B == s.imu[i].omega_B);
    }
  }
  // Binomial(10000, 0.05): std 21.8.
  CHECK(std::abs(static_cast<double>(ev.size()) - 500.0) < 88.0);
}

TEST_CASE("imu_freeze: the sample before the window is repeated") {
  const Sequence s = make_sequence(100);
  auto inj = injector_for(R"({"faults": [{"id": "fz", "type": "imu_freeze", "sensors": ["gyro"],
    "start": {"sample": 200}, "duration": {"samples": 30}}]})", s);
  const auto out = inj.apply_imu(s.imu);
  for (std::size_t i = 0; i < out.size(); ++i) {
    CAPTURE(i);
    CHECK(out[i].omega_B == ((i >= 200 && i < 230) ? s.imu[199].omega_B : s.imu[i].omega_B));
    CHECK(out[i].a_B == s.imu[i].a_B);
    CHECK(out[i].t_ns == s.imu[i].t_ns);
  }
  CHECK(event_indices(inj, EventStream::kImu, "frozen") == range(200, 230));
}

TEST_CASE("imu_time_offset and imu_jitter: shifted time stamps, strictly increasing output") {
  const Sequence s = make_sequence(400);  // 4000 samples
  auto inj = injector_for(R"({"faults": [{"id": "to", "type": "imu_time_offset", "offset_s": 0.012,
    "start": {"sample": 100}, "duration": {"samples": 50}}]})", s);
  const auto out = inj.apply_imu(s.imu);
  // +12 ms on samples 100..149: samples 150 and 151 (at +0, +5 ms after 149) now come before
  // the shifted 149 (+12 ms) and are removed; 152 (+15 ms) stays.
  REQUIRE(out.size() == 3998);
  std::map<TimeNs, const ImuSample*> by_t;
  for (const auto& m : out) by_t[m.t_ns] = &m;
  for (std::size_t i = 0; i < s.imu.size(); ++i) {
    CAPTURE(i);
    if (i == 150 || i == 151) continue;
    const TimeNs t = s.imu[i].t_ns + ((i >= 100 && i < 150) ? 12000000 : 0);
    REQUIRE(by_t.count(t) == 1);
    CHECK(by_t[t]->omega_B == s.imu[i].omega_B);
  }
  for (std::size_t i = 1; i < out.size(); ++i) CHECK(out[i].t_ns > out[i - 1].t_ns);
  CHECK(event_indices(inj, EventStream::kImu, "removed_out_of_order") == std::set<std::int64_t>{150, 151});
  CHECK(event_indices(inj, EventStream::kImu, "shifted_ns=12000000") == range(100, 150));

  auto inj2 = injector_for(R"({"faults": [{"id": "j", "type": "imu_jitter", "sigma_s": 0.0002,
    "start": {"sample": 0}, "duration": "end"}]})", s);
  const auto out2 = inj2.apply_imu(s.imu);
  REQUIRE(out2.size() == 4000);
  std::vector<double> d;
  for (std::size_t i = 0; i < 4000; ++i) {
    d.push_back(ns_to_s(out2[i].t_ns - s.imu[i].t_ns));
    if (i > 0) CHECK(out2[i].t_ns > out2[i - 1].t_ns);
    CHECK(std::abs(out2[i].t_ns - s.imu[i].t_ns) <= 2250000);  // clamp 0.45 x 5 ms
  }
  // Clamped at 11.25 sigma: no effect on the std. 4000 draws: 1.1% std error.
  CHECK(stats(d).std == doctest::Approx(0.0002).epsilon(0.05));
}

TEST_CASE("composition: faults apply in the order listed") {
  const Sequence s = make_sequence(50);
  auto a = injector_for(R"({"faults": [
    {"id": "scale", "type": "imu_scale", "factor": 2, "start": {"sample": 0}, "duration": "end"},
    {"id": "step", "type": "imu_bias_step", "gyro_offset": 1, "start": {"sample": 0}, "duration": "end"}]})", s);
  auto b = injector_for(R"({"faults": [
    {"id": "step", "type": "imu_bias_step", "gyro_offset": 1, "start": {"sample": 0}, "duration": "end"},
    {"id": "scale", "type": "imu_scale", "factor": 2, "start": {"sample": 0}, "duration": "end"}]})", s);
  const auto oa = a.apply_imu(s.imu);
  const auto ob = b.apply_imu(s.imu);
  for (std::size_t i = 0; i < oa.size(); ++i) {
    CHECK((oa[i].omega_B - (2.0 * s.imu[i].omega_B + Vec3::Ones())).norm() < 1e-15);
    CHECK((ob[i].omega_B - 2.0 * (s.imu[i].omega_B + Vec3::Ones())).norm() < 1e-15);
  }
  // A dropped frame stays dropped; a fault after the drop does not see it.
  const auto in = input_frames(s);
  auto c = injector_for(R"({"faults": [
    {"id": "noise", "type": "camera_noise", "sigma": 5, "start": {"frame": 0}, "duration": {"frames": 10}},
    {"id": "drop", "type": "camera_drop", "start": {"frame": 5}, "duration": {"frames": 10}}]})", s);
  auto d = injector_for(R"({"faults": [
    {"id": "drop", "type": "camera_drop", "start": {"frame": 5}, "duration": {"frames": 10}},
    {"id": "noise", "type": "camera_noise", "sigma": 5, "start": {"frame": 0}, "duration": {"frames": 10}}]})", s);
  const auto oc = run_frames(c, in);
  const auto od = run_frames(d, in);
  for (std::size_t i = 0; i < 20; ++i) {
    CHECK(oc[i].left.empty() == (i >= 5 && i < 15));
    CHECK(same(oc[i].left, od[i].left));  // noise draws do not depend on the other fault
  }
  CHECK(event_indices(c, EventStream::kCam0, "noise") == range(0, 10));
  CHECK(event_indices(d, EventStream::kCam0, "noise") == range(0, 5));
}

TEST_CASE("determinism: same plan same output; adding a fault leaves the others' draws alone") {
  const Sequence s = make_sequence(300);
  const std::string f1 = R"({"id": "rnd", "type": "camera_random_drop", "probability": 0.5, "start": {"frame": 0}, "duration": "end"})";
  const std::string f2 = R"({"id": "n", "type": "imu_noise", "factor": 3, "start": {"sample": 0}, "duration": "end"})";
  const std::string f3 = R"({"id": "sp", "type": "imu_spike", "probability": 0.1, "gyro_magnitude": 1, "start": {"sample": 0}, "duration": "end"})";
  auto run = [&](const std::string& plan) {
    auto inj = injector_for(plan, s);
    const auto imu = inj.apply_imu(s.imu);
    const cv::Mat img(2, 2, CV_8UC1, cv::Scalar(1));
    std::vector<int> kept;
    for (int i = 0; i < 300; ++i) {
      StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, img, img};
      inj.apply_frame(f);
      kept.push_back(!f.left.empty());
    }
    return std::make_tuple(imu, kept, inj.events_csv());
  };
  const auto [i1, k1, e1] = run(R"({"seed": 5, "faults": [)" + f1 + "," + f2 + "]}");
  const auto [i2, k2, e2] = run(R"({"seed": 5, "faults": [)" + f1 + "," + f2 + "]}");
  CHECK(e1 == e2);
  CHECK(k1 == k2);
  for (std::size_t i = 0; i < i1.size(); ++i) CHECK(i1[i].omega_B == i2[i].omega_B);
  // A third fault before them changes nothing in their draws.
  const auto [i3, k3, e3] = run(R"({"seed": 5, "faults": [)" + f3 + "," + f1 + "," + f2 + "]}");
  CHECK(k3 == k1);
  auto inj3 = injector_for(R"({"seed": 5, "faults": [)" + f3 + "]}", s);
  const auto spikes = inj3.apply_imu(s.imu);
  for (std::size_t i = 0; i < i1.size(); ++i)
    CHECK((i3[i].omega_B - (i1[i].omega_B + spikes[i].omega_B - s.imu[i].omega_B)).norm() < 1e-12);
  // Another plan seed or fault seed changes the draws.
  const auto [i4, k4, e4] = run(R"({"seed": 6, "faults": [)" + f1 + "," + f2 + "]}");
  CHECK(k4 != k1);
  CHECK(e1.rfind("t_ns,stream,index,fault_id,type,action\n", 0) == 0);
}

TEST_CASE("event log: header, sorted rows, one per affected frame per camera or sample") {
  const Sequence s = make_sequence(40);
  auto inj = injector_for(R"({"faults": [
    {"id": "blackout", "type": "camera_drop", "start": {"frame": 3}, "duration": {"frames": 2}},
    {"id": "gap", "type": "imu_dropout", "start": {"sample": 30}, "duration": {"samples": 3}}]})", s);
  (void)inj.apply_imu(s.imu);
  const cv::Mat img(2, 2, CV_8UC1, cv::Scalar(1));
  for (int i = 0; i < 40; ++i) {
    StereoFrame f{s.cam0.t_ns[static_cast<std::size_t>(i)], i, img, img};
    inj.apply_frame(f);
  }
  const std::string t3 = std::to_string(kT0 + 3 * kCamDt), t4 = std::to_string(kT0 + 4 * kCamDt);
  const std::string want = "t_ns,stream,index,fault_id,type,action\n" +
                           t3 + ",cam0,3,blackout,camera_drop,dropped\n" +
                           t3 + ",cam1,3,blackout,camera_drop,dropped\n" +
                           t3 + ",imu,30,gap,imu_dropout,removed\n" +  // sample 30 = frame 3
                           std::to_string(kT0 + 31 * kImuDt) + ",imu,31,gap,imu_dropout,removed\n" +
                           std::to_string(kT0 + 32 * kImuDt) + ",imu,32,gap,imu_dropout,removed\n" +
                           t4 + ",cam0,4,blackout,camera_drop,dropped\n" +
                           t4 + ",cam1,4,blackout,camera_drop,dropped\n";
  CHECK(inj.events_csv() == want);
}
