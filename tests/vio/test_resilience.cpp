// The fault monitors (vifault/vio/monitor.hpp) on synthetic streams with a fixed seed: each
// fires on its fault and stays silent on the same stream without it; the detections file; and
// end to end, an imu_scale x5 burst detected and, with mitigation, kept to centimetres.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "sequence_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/error.hpp"
#include "vifault/faults/plan.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/vio/config.hpp"
#include "vifault/vio/monitor.hpp"
#include "../../vio/src/msckf/fault_monitor.hpp"
#include "../../vio/src/msckf/init.hpp"

using namespace vifault;
using vio::FaultKind;
using Use = vio::FaultMonitor::SampleUse;

namespace {

constexpr int kGyro = 2, kAccel = 3;
constexpr TimeNs kT0 = 1'000'000'000'000LL;

/// FaultMonitor::end_frame with the evidence given field by field.
void end_frame(vio::FaultMonitor& m, const FrameObservations& f, bool initialized,
               const Vec3& dtheta_B, const Vec3& dv_B, double dt_s, double expected_px,
               bool clean_imu, double dP_theta = 0.0, double dP_v = 0.0,
               const vio::FrontendStats* images = nullptr, int n_used = 0, int n_gated = 0) {
  vio::FrameEvidence e{f};
  e.initialized = initialized;
  e.dtheta_B = dtheta_B;
  e.dv_B = dv_B;
  e.dt_s = dt_s;
  e.expected_px = expected_px;
  e.clean_imu = clean_imu;
  e.dP_theta = dP_theta;
  e.dP_v = dP_v;
  e.images = images;
  e.n_used = n_used;
  e.n_gated = n_gated;
  m.end_frame(e);
}

/// A moving IMU stream at 200 Hz with the default noise model (fixed seed).
struct Stream {
  std::vector<ImuSample> s;
  explicit Stream(double duration_s, unsigned seed = 3) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    const ImuNoise noise;
    const double sw = noise.gyro_noise_density * std::sqrt(200.0);
    const double sa = noise.accel_noise_density * std::sqrt(200.0);
    for (int i = 0; i < static_cast<int>(duration_s * 200.0); ++i) {
      const double t = i / 200.0;
      ImuSample x;
      x.t_ns = kT0 + static_cast<TimeNs>(i) * 5'000'000LL;
      x.omega_B = Vec3(0.4 * std::sin(2.0 * t), 0.3 * std::cos(1.5 * t), 0.5 * std::sin(t));
      x.a_B = Vec3(1.5 * std::sin(3.0 * t), 1.0 * std::cos(2.0 * t), kGravity + 0.5 * std::sin(t));
      for (int k = 0; k < 3; ++k) {
        x.omega_B[k] += sw * n(rng);
        x.a_B[k] += sa * n(rng);
      }
      s.push_back(x);
    }
  }
  /// Samples with t in [t0, t1) [s from the start].
  void each(double t0, double t1, const std::function<void(ImuSample&)>& f) {
    for (auto& x : s) {
      const double t = ns_to_s(x.t_ns - kT0);
      if (t >= t0 && t < t1) f(x);
    }
  }
};

struct Trace {
  std::vector<double> t;            ///< frame times [s from the start]
  std::vector<vio::Verdicts> v;
  std::vector<Use> use;             ///< per sample fed
  std::vector<double> gain;
  /// First frame time at or after t0 where `stream` has p >= 0.5 with `kind`; NaN if none.
  double first(int stream, FaultKind kind, double t0 = 0.0) const {
    for (std::size_t i = 0; i < t.size(); ++i)
      if (t[i] >= t0 && v[i][stream].p >= 0.5 && v[i][stream].kind == kind) return t[i];
    return NAN;
  }
  double max_p(int stream) const {
    double m = 0.0;
    for (const auto& x : v) m = std::max(m, x[stream].p);
    return m;
  }
};

/// Feeds the samples and 20 Hz frames without observations through a monitor.
Trace run_imu(const std::vector<ImuSample>& samples, double duration_s,
              const vio::ResilienceConfig& cfg = {}) {
  vio::FaultMonitor m(cfg, ImuCalib{}, 1.0);
  Trace tr;
  std::size_t k = 0;
  for (int i = 1; i <= static_cast<int>(duration_s * 20.0); ++i) {
    const TimeNs tf = kT0 + static_cast<TimeNs>(i) * 50'000'000LL;
    for (; k < samples.size() && samples[k].t_ns <= tf; ++k) {
      double g = 1.0;
      tr.use.push_back(m.on_imu(samples[k], g));
      tr.gain.push_back(g);
    }
    m.begin_frame(tf);
    m.frame_propagated();
    FrameObservations f;
    f.t_ns = tf;
    end_frame(m, f, false, Vec3::Zero(), Vec3::Zero(), 0.05, 0.0, true);
    tr.t.push_back(ns_to_s(tf - kT0));
    tr.v.push_back(m.verdicts());
  }
  return tr;
}

/// Feeds the stream's samples up to t_ns (each kept) and opens the frame at t_ns.
void begin_clean_frame(vio::FaultMonitor& m, const Stream& st, std::size_t& k, TimeNs t_ns) {
  double g = 1.0;
  for (; k < st.s.size() && st.s[k].t_ns <= t_ns; ++k) REQUIRE(m.on_imu(st.s[k], g) == Use::kKeep);
  m.begin_frame(t_ns);
  m.frame_propagated();
}

}  // namespace

TEST_CASE("monitor: a clean moving IMU stream raises nothing") {
  Stream st(8.0);
  const Trace tr = run_imu(st.s, 8.0);
  CHECK(tr.max_p(kGyro) < 0.5);
  CHECK(tr.max_p(kAccel) < 0.5);
  for (const Use u : tr.use) REQUIRE(u == Use::kKeep);
}

TEST_CASE("monitor: imu_scale x5 is a gain episode: detected within a frame, divided out") {
  Stream st(6.0);
  st.each(2.0, 3.0, [](ImuSample& x) {
    x.omega_B *= 5.0;
    x.a_B *= 5.0;
  });
  const Trace tr = run_imu(st.s, 6.0);
  const double t = tr.first(kAccel, FaultKind::kImuScale, 1.9);
  REQUIRE(std::isfinite(t));
  CHECK(t - 2.0 <= 0.05 + 1e-9);
  CHECK(tr.first(kAccel, FaultKind::kImuScale) >= 2.0);  // nothing before the fault
  // Samples 400..599 are the scaled ones: the first two are left out (the episode needs two
  // implausible samples), the rest rescaled with a gain near 5.
  int rescaled = 0;
  for (std::size_t i = 402; i < 600; ++i) {
    if (tr.use[i] == Use::kRescale) {
      ++rescaled;
      CHECK(std::abs(tr.gain[i] - 5.0) < 0.5);
    }
  }
  CHECK(rescaled >= 190);
  for (std::size_t i = 650; i < tr.use.size(); ++i) REQUIRE(tr.use[i] == Use::kKeep);
  // Cleared within half a second of the end.
  CHECK(tr.v[static_cast<std::size_t>(3.5 * 20) - 1][kAccel].p < 0.5);
}

TEST_CASE("monitor: freeze, dropout, spike, clipping, noise and jitter each named right") {
  SUBCASE("imu_freeze") {
    Stream st(4.0);
    const ImuSample held = st.s[400];
    st.each(2.0, 2.5, [&](ImuSample& x) {
      x.omega_B = held.omega_B;
      x.a_B = held.a_B;
    });
    const Trace tr = run_imu(st.s, 4.0);
    CHECK(tr.first(kGyro, FaultKind::kImuFreeze) == doctest::Approx(2.05));
    CHECK(tr.first(kAccel, FaultKind::kImuFreeze) == doctest::Approx(2.05));
  }
  SUBCASE("imu_dropout") {
    Stream st(4.0);
    std::vector<ImuSample> kept;
    for (const auto& x : st.s)
      if (!(x.t_ns >= kT0 + s_to_ns(2.0) && x.t_ns < kT0 + s_to_ns(2.5))) kept.push_back(x);
    const Trace tr = run_imu(kept, 4.0);
    CHECK(tr.first(kGyro, FaultKind::kImuDropout) == doctest::Approx(2.05));
    CHECK(tr.first(kAccel, FaultKind::kImuDropout) <= 2.05 + 1e-9);
  }
  SUBCASE("imu_spike: one sample out, left out") {
    Stream st(4.0);
    st.s[410].omega_B += Vec3(1.0, 0.0, 0.0);
    const Trace tr = run_imu(st.s, 4.0);
    // The sample at 2.05 s ends that frame; its return (2.055 s) confirms it at the next frame.
    CHECK(tr.first(kGyro, FaultKind::kImuSpike) == doctest::Approx(2.1));
    CHECK(tr.use[410] == Use::kDrop);
    CHECK(tr.use[411] == Use::kKeep);
    CHECK(tr.max_p(kAccel) < 0.5);
  }
  SUBCASE("imu_saturation") {
    // A faster turn about x (noise unchanged), clipped at 0.6 rad/s, against the same unclipped.
    auto turn = [](ImuSample& x) {
      x.omega_B.x() += 0.8 * std::sin(2.0 * ns_to_s(x.t_ns - kT0));
    };
    Stream st(4.0), clean(4.0);
    st.each(0.0, 4.0, [&](ImuSample& x) {
      turn(x);
      x.omega_B.x() = std::clamp(x.omega_B.x(), -0.6, 0.6);
    });
    clean.each(0.0, 4.0, turn);
    const Trace tr = run_imu(st.s, 4.0);
    CHECK(std::isfinite(tr.first(kGyro, FaultKind::kImuSaturation)));
    CHECK(run_imu(clean.s, 4.0).max_p(kGyro) < 0.5);
  }
  SUBCASE("imu_noise x5 within 200 ms") {
    Stream st(5.0);
    std::mt19937 rng(9);
    std::normal_distribution<double> n(0.0, 1.0);
    const ImuNoise noise;
    const double extra = std::sqrt(24.0);  // total std 5x
    st.each(2.0, 3.0, [&](ImuSample& x) {
      for (int k = 0; k < 3; ++k) {
        x.omega_B[k] += extra * noise.gyro_noise_density * std::sqrt(200.0) * n(rng);
        x.a_B[k] += extra * noise.accel_noise_density * std::sqrt(200.0) * n(rng);
      }
    });
    const Trace tr = run_imu(st.s, 5.0);
    const double t = tr.first(kGyro, FaultKind::kImuNoise);
    REQUIRE(std::isfinite(t));
    CHECK(t >= 2.0);
    CHECK(t - 2.0 <= 0.2);
    CHECK(tr.first(kAccel, FaultKind::kImuNoise) - 2.0 <= 0.2);
    CHECK(tr.v[static_cast<std::size_t>(3.6 * 20) - 1][kGyro].p < 0.5);  // cleared after 0.6 s
  }
  SUBCASE("imu_jitter") {
    Stream st(4.0);
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0.0, 0.5e-3);
    TimeNs last = 0;
    for (auto& x : st.s) {
      if (x.t_ns >= kT0 + s_to_ns(2.0)) x.t_ns += static_cast<TimeNs>(n(rng) * 1e9);
      x.t_ns = std::max(x.t_ns, last + 1);
      last = x.t_ns;
    }
    const Trace tr = run_imu(st.s, 4.0);
    CHECK(tr.first(kGyro, FaultKind::kImuJitter) <= 2.1);
    CHECK(tr.first(kGyro, FaultKind::kImuJitter) >= 2.0);
  }
}

TEST_CASE("monitor: a bias step in the samples is named a step within 100 ms; clean motion none") {
  // The stream's motion is smooth at the step fit's scale; the steps are the example plan's
  // (plans/imu_bias_step.json): 0.02 rad/s on the gyro, 0.3 m/s^2 on the accelerometer.
  for (const int k : {kGyro, kAccel}) {
    Stream st(8.0);
    st.each(4.0, 8.0, [&](ImuSample& x) {
      if (k == kGyro) x.omega_B.x() += 0.02;
      else x.a_B.y() += 0.3;
    });
    const Trace tr = run_imu(st.s, 8.0);
    const double t = tr.first(k, FaultKind::kImuBiasStep, 4.0);
    MESSAGE(std::string(k == kGyro ? "gyro" : "accel") << " step named after " << (t - 4.0) * 1e3 << " ms");
    REQUIRE(std::isfinite(t));
    CHECK(t - 4.0 <= 0.1);
    double before = 0.0;
    for (std::size_t i = 0; i < tr.t.size() && tr.t[i] < 4.0; ++i) before = std::max(before, tr.v[i][k].p);
    CHECK(before < 0.5);
  }
  const Trace clean = run_imu(Stream(8.0).s, 8.0);
  CHECK(std::isnan(clean.first(kGyro, FaultKind::kImuBiasStep)));
  CHECK(std::isnan(clean.first(kAccel, FaultKind::kImuBiasStep)));
  // A drift (ten times the example's 0.01 rad/s^2) is no step.
  Stream drift(8.0);
  drift.each(4.0, 8.0, [&](ImuSample& x) { x.omega_B.x() += 0.1 * (ns_to_s(x.t_ns - kT0) - 4.0); });
  CHECK(std::isnan(run_imu(drift.s, 8.0).first(kGyro, FaultKind::kImuBiasStep)));
}

TEST_CASE("monitor: cameras: a random drop, a drop, an occlusion and a freeze on one camera; rest hides a freeze") {
  vio::FaultMonitor m(vio::ResilienceConfig{}, ImuCalib{}, 1.0);
  auto frame = [&](int i, int n0, int n1, bool frozen1, double expected_px) {
    FrameObservations f;
    f.t_ns = kT0 + i * 50'000'000LL;
    for (int c = 0; c < 2; ++c)
      for (int j = 0; j < (c == 0 ? n0 : n1); ++j) {
        FeatureObservation o;
        o.id = static_cast<std::uint64_t>(j);
        o.cam = c;
        const double shift = (c == 1 && frozen1) ? 0.0 : 3.0 * i;
        o.uv = Vec2(100.0 + 5.0 * j + shift, 200.0);
        f.obs.push_back(o);
      }
    m.begin_frame(f.t_ns);
    m.frame_propagated();
    end_frame(m, f, true, Vec3::Zero(), Vec3::Zero(), 0.05, expected_px, true);
    return m.verdicts();
  };
  for (int i = 1; i <= 20; ++i) {
    const auto v = frame(i, 60, 60, false, 3.0);
    REQUIRE(v[0].p < 0.5);
    REQUIRE(v[1].p < 0.5);
  }
  // One missing frame: a random drop, named when the camera is back.
  auto v = frame(21, 60, 0, false, 3.0);
  CHECK(v[1].p < 0.5);
  v = frame(22, 60, 60, false, 3.0);
  CHECK(v[1].kind == FaultKind::kCameraRandomDrop);
  CHECK(v[1].p >= 0.5);
  CHECK(v[0].p < 0.5);
  // Two and more: a drop.
  for (int i = 23; i < 40; ++i) frame(i, 60, 60, false, 3.0);
  frame(40, 60, 0, false, 3.0);
  v = frame(41, 60, 0, false, 3.0);
  CHECK(v[1].kind == FaultKind::kCameraDrop);
  CHECK(v[1].p >= 0.5);
  for (int i = 42; i < 60; ++i) frame(i, 60, 60, false, 3.0);
  v = frame(60, 5, 60, false, 3.0);
  CHECK(v[0].kind == FaultKind::kCameraOcclusion);
  for (int i = 61; i < 65; ++i) frame(i, 60, 60, false, 3.0);
  frame(65, 60, 60, true, 3.0);  // this frame's cam1 positions become the frozen ones
  v = frame(66, 60, 60, true, 3.0);
  CHECK(v[1].kind == FaultKind::kCameraFreeze);
  CHECK(v[1].p >= 0.5);
  CHECK(v[0].p < 0.5);
  for (int i = 67; i < 75; ++i) frame(i, 60, 60, false, 3.0);
  frame(75, 60, 60, true, 0.0);
  v = frame(76, 60, 60, true, 0.0);  // nothing moves the view: a freeze cannot be told
  CHECK(v[1].p < 0.5);
}

TEST_CASE("monitor: bias: corrections larger and steadier than the filter expects are a drift") {
  vio::FaultMonitor m(vio::ResilienceConfig{}, ImuCalib{}, 1.0);
  Stream st(20.0);
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 2e-4);
  double first = NAN, max_clean = 0.0;
  std::size_t k = 0;
  for (int i = 1; i <= 400; ++i) {
    FrameObservations f;
    f.t_ns = kT0 + i * 50'000'000LL;
    const double t = i * 0.05;
    // Zero-mean corrections until 12 s, then a residual bias error of 0.02 rad/s.
    Vec3 dth(n(rng), n(rng), n(rng));
    if (t >= 12.0) dth += Vec3(0.02, 0.0, 0.0) * 0.05;
    begin_clean_frame(m, st, k, f.t_ns);
    // The filter's claim: each update removed 3 (2e-4)^2 rad^2 of orientation variance.
    end_frame(m, f, true, dth, Vec3::Zero(), 0.05, 0.0, true, 3.0 * 4e-8, 0.0);
    const auto& v = m.verdicts()[kGyro];
    if (t < 12.0) {
      max_clean = std::max(max_clean, v.p);
      REQUIRE(m.gyro_bias_variance(0.05) == 0.0);  // no inflation without a detection
    }
    if (t >= 12.0 && std::isnan(first) && v.p >= 0.5 && v.kind == FaultKind::kImuBiasDrift)
      first = t;
  }
  CHECK(max_clean < 0.5);
  REQUIRE(std::isfinite(first));
  CHECK(first - 12.0 <= 0.5);
  CHECK(m.gyro_bias_variance(0.05) > 0.0);
}

TEST_CASE("monitor: update scores along the time offset beyond their information are an offset") {
  vio::FaultMonitor m(vio::ResilienceConfig{}, ImuCalib{}, 1.0);
  Stream st(20.0);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  // Each frame's update knows the offset to 1 ms (information 1e6 s^-2); from 12 s the frames
  // are 2 ms off, so the scores gain a mean of information x 2 ms.
  const double info = 1e6, td = 0.002;
  double first = NAN, max_clean = 0.0;
  std::size_t k = 0;
  for (int i = 1; i <= 400; ++i) {
    FrameObservations f;
    f.t_ns = kT0 + i * 50'000'000LL;
    const double t = i * 0.05;
    begin_clean_frame(m, st, k, f.t_ns);
    m.set_offset_score(std::sqrt(info) * n(rng) + (t >= 12.0 ? info * td : 0.0), info);
    end_frame(m, f, true, Vec3::Zero(), Vec3::Zero(), 0.05, 0.0, true, 0.0, 0.0, nullptr, 50, 0);
    const auto& v = m.verdicts()[0];
    if (t < 12.0) {
      max_clean = std::max(max_clean, v.p);
      REQUIRE(!m.time_offset_seen());
    }
    if (t >= 12.0 && std::isnan(first) && v.p >= 0.5 && v.kind == FaultKind::kCameraTimeOffset) {
      first = t;
      CHECK(m.verdicts()[1].kind == FaultKind::kCameraTimeOffset);  // both cameras named
    }
  }
  CHECK(max_clean < 0.5);
  REQUIRE(std::isfinite(first));
  // The 12 s of clean scores before weigh against the new ones (a 5 s window): about 1.5 s.
  CHECK(first - 12.0 <= 2.0);
  CHECK(m.time_offset_seen());
}

TEST_CASE("init: a rest window with a ramping gyro is rest with a drift; a clean one is not") {
  vio::MsckfConfig cfg;
  const ImuCalib calib;
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0.0, 1.0);
  const double sw = calib.noise.gyro_noise_density * std::sqrt(200.0);
  const double sa = calib.noise.accel_noise_density * std::sqrt(200.0);
  auto window = [&](double slope) {
    std::deque<ImuSample> w;
    for (int i = 0; i <= 240; ++i) {
      ImuSample x;
      x.t_ns = kT0 + i * 5'000'000LL;
      const double t = i / 200.0;
      x.omega_B = Vec3::Constant(0.01 + slope * t) + sw * Vec3(n(rng), n(rng), n(rng));
      x.a_B = Vec3(0.0, 0.0, kGravity) + sa * Vec3(n(rng), n(rng), n(rng));
      w.push_back(x);
    }
    return w;
  };
  const TimeNs t_end = kT0 + 240 * 5'000'000LL;
  Vec3 drift;
  const auto ramp = window(0.05);
  CHECK_FALSE(vio::static_initialize(ramp, t_end, vio::init_options(cfg), calib).has_value());
  const auto x = vio::drifting_gyro_initialize(ramp, t_end, vio::init_options(cfg), calib, drift);
  REQUIRE(x.has_value());
  CHECK((drift - Vec3::Constant(0.05)).norm() < 0.005);
  CHECK((x->bg - Vec3::Constant(0.01 + 0.05 * 1.2)).norm() < 0.002);
  const auto flat = window(0.0);
  CHECK(vio::static_initialize(flat, t_end, vio::init_options(cfg), calib).has_value());
  CHECK_FALSE(vio::drifting_gyro_initialize(flat, t_end, vio::init_options(cfg), calib, drift).has_value());
  CHECK(drift.norm() == 0.0);
}

TEST_CASE("detections.csv: onsets at p >= 0.5, offsets below, open intervals closed at the end") {
  std::vector<TimeNs> t{100, 200, 300, 400};
  std::vector<vio::Verdicts> v(4);
  v[1][2] = {1.0, FaultKind::kImuScale};
  v[2][2] = {0.4, FaultKind::kImuScale};
  v[2][0] = {0.75, FaultKind::kCameraDrop};
  v[3][0] = {0.6, FaultKind::kCameraDrop};
  CHECK(vio::detections_csv(t, v) ==
        "t_ns,stream,event,kind,confidence\n"
        "100,all,start,,0.000\n"
        "200,gyro,onset,imu_scale,1.000\n"
        "300,cam0,onset,camera_drop,0.750\n"
        "300,gyro,offset,imu_scale,0.400\n"
        "400,cam0,offset,camera_drop,0.600\n"
        "400,all,end,,0.000\n");
}

TEST_CASE("detections.csv: an interval is named by the kind that holds it longest") {
  // A desync whose first late frame repeats the previous one: freeze at onset, then desync.
  std::vector<TimeNs> t{100, 200, 300, 400, 500};
  std::vector<vio::Verdicts> v(5);
  v[1][1] = {1.0, FaultKind::kCameraFreeze};
  v[2][1] = {1.0, FaultKind::kCameraDesync};
  v[3][1] = {1.0, FaultKind::kCameraDesync};
  v[1][2] = {0.6, FaultKind::kImuSpike};  // a tie of sums goes to the first kind in order
  v[2][2] = {0.6, FaultKind::kImuNoise};
  CHECK(vio::detections_csv(t, v) ==
        "t_ns,stream,event,kind,confidence\n"
        "100,all,start,,0.000\n"
        "200,cam1,onset,camera_desync,1.000\n"
        "200,gyro,onset,imu_spike,0.600\n"
        "400,gyro,offset,imu_spike,0.000\n"
        "500,cam1,offset,camera_desync,0.000\n"
        "500,all,end,,0.000\n");
}

TEST_CASE("resilience config: strict keys, every problem listed, round trip") {
  const vio::ResilienceConfig c = vio::parse_resilience_config(
      Json::parse(R"({"mitigation": true, "max_dynamic_accel": 5})"), "vio.json");
  CHECK(c.mitigation);
  CHECK(c.max_dynamic_accel == 5.0);
  CHECK(vio::to_json(vio::parse_resilience_config(vio::to_json(c), "x")) == vio::to_json(c));
  CHECK_THROWS_AS(vio::parse_resilience_config(Json::parse(R"({"mitigaton": true})"), "v"),
                  InputError);
  vio::ResilienceConfig bad;
  bad.decay = 1.5;
  bad.noise_alarm_ratio = 0.5;
  CHECK(bad.validate().size() == 2);
}

TEST_CASE("run: an imu_scale x5 burst detected within 200 ms; protected it stays under 0.5 m; "
          "the clean sequence raises no alarm") {
  const Sequence seq = test::short_sequence(14.0, 7, 3.0);
  const faults::FaultPlan plan = faults::parse_fault_plan(Json::parse(R"({"seed": 1, "faults": [
      {"id": "x5", "type": "imu_scale", "start": {"time_s": 8}, "duration": {"samples": 200},
       "factor": 5}]})"), "plan.json");
  app::RunOptions opt;
  opt.frontend = app::FrontendMode::kSimulated;
  opt.init = app::InitMode::kStatic;
  std::vector<StampedPose> ref;
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  auto ate_max = [&](const app::RunOutput& r) {
    const metrics::EvalOptions eo;
    const metrics::Evaluation ev = metrics::evaluate(app::estimate_poses(r.results), ref, eo);
    return ev.ate.at(0).translation_m.max;
  };
  auto alarms = [](const app::RunOutput& r, TimeNs t0, TimeNs t1) {
    int n = 0;
    for (const auto& f : r.results)
      for (int s = 0; s < vio::kNumStreams; ++s)
        if (f.t_ns >= t0 && f.t_ns <= t1 && f.health.verdicts[s].p >= 0.5) ++n;
    return n;
  };
  const TimeNs t_fault = seq.cam0.t_ns.front() + s_to_ns(8.0);
  app::RunConfig on;
  on.msckf.resilience.mitigation = true;
  const app::RunOutput clean = app::run_sequence(seq, on, opt, nullptr, {}, "");
  const app::RunOutput prot = app::run_sequence(seq, on, opt, &plan, {}, "plan.json");
  const app::RunOutput unprot = app::run_sequence(seq, app::RunConfig{}, opt, &plan, {}, "plan.json");
  CHECK(alarms(clean, 0, seq.cam0.t_ns.back()) == 0);
  CHECK(alarms(prot, 0, t_fault - 1) == 0);
  TimeNs first = -1;
  for (const auto& f : prot.results)
    if (first < 0 && f.t_ns >= t_fault && f.health.verdicts[kAccel].p >= 0.5 &&
        f.health.verdicts[kAccel].kind == FaultKind::kImuScale)
      first = f.t_ns;
  REQUIRE(first >= 0);
  CHECK(ns_to_s(first - t_fault) <= 0.2);
  const double e_prot = ate_max(prot), e_unprot = ate_max(unprot), e_clean = ate_max(clean);
  MESSAGE("max error: clean " << e_clean << " m, protected " << e_prot << " m, unprotected "
                              << e_unprot << " m");
  CHECK(e_prot < 0.5);
  CHECK(e_unprot > 5.0);  // the control: without mitigation the burst does the damage
}

TEST_CASE("run: a 10 ms camera time offset is seen, then estimated and named with mitigation on; "
          "the clean sequence raises no alarm and runs as without mitigation") {
  const Sequence seq = test::short_sequence(14.0, 7, 3.0);
  const faults::FaultPlan plan = faults::parse_fault_plan(Json::parse(R"({"seed": 1, "faults": [
      {"id": "late", "type": "camera_time_offset", "start": {"frame": 0}, "duration": "end",
       "offset_s": 0.01}]})"), "plan.json");
  app::RunOptions opt;
  opt.frontend = app::FrontendMode::kSimulated;
  opt.init = app::InitMode::kStatic;
  std::vector<StampedPose> ref;
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  auto ate = [&](const app::RunOutput& r) {
    const metrics::EvalOptions eo;
    const metrics::Evaluation ev = metrics::evaluate(app::estimate_poses(r.results), ref, eo);
    return ev.ate.at(0).translation_m.rmse;
  };
  app::RunConfig on;
  on.msckf.resilience.mitigation = true;
  const app::RunOutput clean = app::run_sequence(seq, on, opt, nullptr, {}, "");
  const app::RunOutput prot = app::run_sequence(seq, on, opt, &plan, {}, "plan.json");
  const app::RunOutput unprot = app::run_sequence(seq, app::RunConfig{}, opt, &plan, {}, "plan.json");
  const app::RunOutput clean_off = app::run_sequence(seq, app::RunConfig{}, opt, nullptr, {}, "");
  REQUIRE(!prot.results.empty());
  // Without evidence of an offset the protected filter is the unprotected one, to the bit.
  REQUIRE(clean.results.size() == clean_off.results.size());
  int differ = 0;
  for (std::size_t i = 0; i < clean.results.size(); ++i) {
    const auto& a = clean.results[i].state;
    const auto& b = clean_off.results[i].state;
    differ += !(a.p_W_B == b.p_W_B && a.q_W_B.coeffs() == b.q_W_B.coeffs() && a.v_W_B == b.v_W_B);
  }
  CHECK(differ == 0);
  // Never estimated: the variance stays at the covariance conditioning's floor (1e-14 s^2).
  CHECK(clean.results.back().health.td_sigma_s <= 1e-6);
  // Frames stamped 10 ms late were taken 10 ms before their stamps in IMU time.
  const vio::FrameHealth& last = prot.results.back().health;
  MESSAGE("time offset: estimated " << last.td_s * 1e3 << " +- " << last.td_sigma_s * 1e3
                                    << " ms (truth -10 ms); clean " << clean.results.back().health.td_s * 1e3
                                    << " ms");
  CHECK(std::abs(last.td_s + 0.01) < 0.001);
  CHECK(last.td_sigma_s > 0.0);
  CHECK(std::abs(clean.results.back().health.td_s) < 0.0005);
  int named = 0, clean_alarms = 0;
  for (const auto& f : prot.results)
    named += f.health.verdicts[0].p >= 0.5 && f.health.verdicts[0].kind == FaultKind::kCameraTimeOffset;
  for (const auto& f : clean.results)
    for (int k = 0; k < vio::kNumStreams; ++k) clean_alarms += f.health.verdicts[k].p >= 0.5;
  CHECK(named > 0);
  CHECK(clean_alarms == 0);
  const double e_prot = ate(prot), e_unprot = ate(unprot);
  MESSAGE("ATE: protected " << e_prot << " m, unprotected " << e_unprot << " m, clean " << ate(clean) << " m");
  CHECK(e_prot < e_unprot);
}

namespace {

/// Frame i (50 ms apart) of 40 moving features in each camera, with the frontend's image health
/// `st`, through the monitor; its verdicts after the frame.
vio::Verdicts image_frame(vio::FaultMonitor& m, int i, const vio::FrontendStats& st) {
  FrameObservations f;
  f.t_ns = kT0 + i * 50'000'000LL;
  for (int c = 0; c < 2; ++c)
    for (int j = 0; j < 40; ++j) {
      FeatureObservation o;
      o.id = static_cast<std::uint64_t>(j);
      o.cam = c;
      o.uv = Vec2(100.0 + 5.0 * j + 3.0 * i, 200.0);
      f.obs.push_back(o);
    }
  m.begin_frame(f.t_ns);
  m.frame_propagated();
  end_frame(m, f, true, Vec3::Zero(), Vec3::Zero(), 0.05, 3.0, true, 0.0, 0.0, &st);
  return m.verdicts();
}

}  // namespace

TEST_CASE("monitor: image health names frozen, exposure-changed and desynchronized frames") {
  vio::FaultMonitor m(vio::ResilienceConfig{}, ImuCalib{}, 1.0);
  auto frame = [&](int i, const vio::FrontendStats& st) { return image_frame(m, i, st); };
  vio::FrontendStats clean;
  clean.mean_intensity[0] = clean.mean_intensity[1] = 100.0;
  clean.stereo_matched = 60;
  clean.stereo_rejected = 2;
  for (int i = 1; i <= 20; ++i) {
    const auto v = frame(i, clean);
    REQUIRE(v[0].p < 0.5);
    REQUIRE(v[1].p < 0.5);
  }
  vio::FrontendStats s = clean;
  s.frozen[0] = true;
  auto v = frame(21, s);
  CHECK(v[0].kind == FaultKind::kCameraFreeze);
  CHECK(v[1].p < 0.5);
  for (int i = 22; i < 26; ++i) frame(i, clean);
  s = clean;
  s.mean_intensity[1] = 250.0;
  v = frame(26, s);
  CHECK(v[1].kind == FaultKind::kCameraExposure);
  for (int i = 27; i < 31; ++i) frame(i, clean);
  s = clean;
  s.stereo_matched = 20;
  s.stereo_rejected = 40;
  v = frame(31, s);
  CHECK(v[1].kind == FaultKind::kCameraDesync);
  CHECK(v[0].p < 0.5);
}

TEST_CASE("monitor: image statistics name pixel noise, blur and a covering; clean frames none") {
  vio::FaultMonitor m(vio::ResilienceConfig{}, ImuCalib{}, 1.0);
  auto frame = [&](int i, const vio::FrontendStats& st) { return image_frame(m, i, st); };
  // Clean: the rendered default's figures (noise 2.47-2.97 grey levels, sharpness 0.375-0.489).
  vio::FrontendStats clean;
  clean.mean_intensity[0] = clean.mean_intensity[1] = 100.0;
  clean.stereo_matched = 60;
  clean.noise_dn[0] = clean.noise_dn[1] = 2.7;
  for (int i = 1; i <= 20; ++i) {
    clean.sharpness[0] = clean.sharpness[1] = i % 2 ? 0.375 : 0.489;
    const auto v = frame(i, clean);
    REQUIRE(v[0].p < 0.5);
    REQUIRE(v[1].p < 0.5);
  }
  clean.sharpness[0] = clean.sharpness[1] = 0.43;
  auto settle = [&](int from) {
    for (int i = from; i < from + 4; ++i) frame(i, clean);
  };
  vio::FrontendStats s = clean;
  s.noise_dn[0] = 10.4;  // sigma 10 added
  auto v = frame(21, s);
  CHECK(v[0].kind == FaultKind::kCameraNoise);
  CHECK(v[0].p == doctest::Approx(1.0));
  CHECK(v[1].p < 0.5);
  settle(22);
  s = clean;
  s.noise_dn[0] = 4.0;  // below the alarm
  CHECK(frame(26, s)[0].p < 0.5);
  settle(27);
  s = clean;
  s.sharpness[1] = 0.26;  // a 15 px motion blur: 0.226-0.260, at most 0.62 of the level
  s.smooth_cells[1] = 0.01;
  v = frame(31, s);
  CHECK(v[1].kind == FaultKind::kCameraBlur);
  CHECK(v[1].p >= 0.5);
  CHECK(v[0].p < 0.5);
  settle(32);
  s = clean;
  s.sharpness[1] = 0.36;  // 0.84 of the level: no blur
  CHECK(frame(36, s)[1].p < 0.5);
  settle(37);
  // A covering over 30 % of the left image darkens it by more than half: named a covering by
  // its smooth cells, not an exposure change; 1 % smooth cells alone are not one.
  s = clean;
  s.smooth_cells[0] = 0.23;
  s.mean_intensity[0] = 40.0;
  v = frame(41, s);
  CHECK(v[0].kind == FaultKind::kCameraOcclusion);
  CHECK(v[0].p >= 0.5);
  settle(42);
  s = clean;
  s.smooth_cells[0] = 0.005;
  CHECK(frame(46, s)[0].p < 0.5);
}

TEST_CASE("monitor: jittered frame time stamps are camera jitter; regular ones and gaps are not") {
  auto run = [](double sigma_s, bool gaps) {
    vio::FaultMonitor m(vio::ResilienceConfig{}, ImuCalib{}, 1.0);
    std::mt19937 rng(2);
    std::normal_distribution<double> n(0.0, 1.0);
    double max_p = 0.0;
    FaultKind kind = FaultKind::kNone;
    int first = -1;  // first frame at p >= 0.5
    for (int i = 1; i <= 100; ++i) {
      // Whole frames missing from the sequence, two of them among the first three spacings.
      if (gaps && (i % 7 == 0 || i == 2)) continue;
      FrameObservations f;
      f.t_ns = kT0 + i * 50'000'000LL + static_cast<TimeNs>(sigma_s * n(rng) * 1e9);
      m.begin_frame(f.t_ns);
      m.frame_propagated();
      end_frame(m, f, true, Vec3::Zero(), Vec3::Zero(), 0.05, 0.0, true);
      if (m.verdicts()[0].p > max_p) {
        max_p = m.verdicts()[0].p;
        kind = m.verdicts()[0].kind;
      }
      if (first < 0 && m.verdicts()[0].p >= 0.5) first = i;
    }
    return std::make_tuple(max_p, kind, first);
  };
  CHECK(std::get<0>(run(0.0, false)) < 0.5);
  CHECK(std::get<0>(run(0.0, true)) < 0.5);
  const auto [p, kind, first] = run(0.002, false);
  CHECK(p >= 0.5);
  CHECK(kind == FaultKind::kCameraJitter);
  // Jitter of 2 ms from the first frame (i = 1): named within 200 ms of it (four spacings).
  MESSAGE("2 ms jitter named " << (first - 1) * 50 << " ms after the first frame");
  CHECK(first >= 1);
  CHECK((first - 1) * 50 <= 200);
}

TEST_CASE("slow: mitigation on the default 60 s sequence (simulated tracks, seed 1): every IMU "
          "family of Table 1 stays near the fault-free run, camera faults run as without it") {
  // The sequence and the plans of campaigns/paper_table1_tracks_resilience.json (plans/paper/).
  const Sequence seq = sim::simulate_sequence(sim::SimulateConfig());
  app::RunOptions opt;
  opt.frontend = app::FrontendMode::kSimulated;
  opt.init = app::InitMode::kStatic;
  opt.seed = 1;
  app::RunConfig on;
  on.msckf.resilience.mitigation = true;
  const app::RunConfig off;
  auto plan = [](const std::string& fault) {
    return faults::parse_fault_plan(Json::parse(R"({"seed": 1, "faults": [)" + fault + "]}"),
                                    "plan.json");
  };
  // ATE rmse of a run against the fault-free run of the same setting [m], as the campaign
  // scores it; infinite without a pose.
  auto vs_baseline = [&](const app::RunOutput& r, const app::RunOutput& base) {
    const auto est = app::estimate_poses(r.results);
    if (est.size() < 2) return std::numeric_limits<double>::infinity();
    return metrics::evaluate(est, app::estimate_poses(base.results), metrics::EvalOptions())
        .ate.at(0).translation_m.rmse;
  };
  const app::RunOutput base_on = app::run_sequence(seq, on, opt, nullptr, {}, "");
  const app::RunOutput base_off = app::run_sequence(seq, off, opt, nullptr, {}, "");
  CHECK(app::estimate_csv(base_on.results) == app::estimate_csv(base_off.results));
  struct Row {
    std::string name, fault;
    double bound_on_m;   // mitigation on: within this of the fault-free run
    double off_beyond_m;  // the control: without mitigation (0: not a control)
  };
  // Bounds: with this static start seed 1 gave 0.39, 0.13, 0.34, 1.17 and 0.36 cm (the medians
  // over seeds 1-3 were 0.37, 0.13, 0.34, 1.11 and 0.34 cm; docs/results.md now starts the
  // drift rows from the truth, where the drift is contained worse: 9.1 cm). Each bound
  // is about 1.5 times its row's figure. Without mitigation the scale and drift rows are off by
  // 1.3 km and 3.6 km (the controls); the noise x5 row by 0.38 cm, past its bound too.
  const std::vector<Row> rows = {
      {"imu_scale x5", R"({"id": "a", "type": "imu_scale", "start": {"time_s": 25},
        "duration": {"samples": 200}, "factor": 5})", 0.006, 10.0},
      {"imu_noise x5 at 30 s", R"({"id": "a", "type": "imu_noise", "start": {"sample": 6000},
        "duration": {"samples": 200}, "factor": 5})", 0.002, 0.0},
      {"imu_noise x10", R"({"id": "a", "type": "imu_noise", "start": {"time_s": 25},
        "duration": {"samples": 200}, "factor": 10})", 0.005, 0.0},
      {"imu_bias_drift 0.01", R"({"id": "a", "type": "imu_bias_drift", "start": {"sample": 0},
        "duration": "end", "gyro_rate": 0.01})", 0.017, 10.0},
      {"imu_dropout 200", R"({"id": "a", "type": "imu_dropout", "start": {"time_s": 25},
        "duration": {"samples": 200}})", 0.005, 0.0},
  };
  for (const Row& row : rows) {
    CAPTURE(row.name);
    const faults::FaultPlan p = plan(row.fault);
    const double e_on = vs_baseline(app::run_sequence(seq, on, opt, &p, {}, "plan.json"), base_on);
    const double e_off = vs_baseline(app::run_sequence(seq, off, opt, &p, {}, "plan.json"), base_off);
    MESSAGE(row.name << ": " << e_on * 100 << " cm with mitigation, " << e_off * 100 << " cm without");
    CHECK(e_on <= row.bound_on_m);
    if (row.off_beyond_m > 0) CHECK(e_off > row.off_beyond_m);
  }
  // Camera faults: mitigation acts on detections only, and these call for none, so the run is
  // the unprotected one to the bit.
  for (const std::string& fault :
       {std::string(R"({"id": "b", "type": "camera_drop", "start": {"time_s": 25}, "duration": {"frames": 50}})"),
        std::string(R"({"id": "r", "type": "camera_random_drop", "start": {"frame": 0}, "duration": "end", "probability": 0.2})")}) {
    CAPTURE(fault);
    const faults::FaultPlan p = plan(fault);
    CHECK(app::estimate_csv(app::run_sequence(seq, on, opt, &p, {}, "plan.json").results) ==
          app::estimate_csv(app::run_sequence(seq, off, opt, &p, {}, "plan.json").results));
  }
  // The control of the comparison: an IMU fault makes the two differ.
  const faults::FaultPlan scale = plan(rows[0].fault);
  CHECK(app::estimate_csv(app::run_sequence(seq, on, opt, &scale, {}, "plan.json").results) !=
        app::estimate_csv(app::run_sequence(seq, off, opt, &scale, {}, "plan.json").results));
}

TEST_CASE("every fault type of the registry has its FaultKind or is listed as seen by another; "
          "every FaultKind names a fault type") {
  const std::vector<std::string> types = faults::all_fault_type_names();
  REQUIRE(types.size() >= 20);
  const auto listed = [](const std::string& type) {
    return std::any_of(std::begin(vio::kUnnamedFaultTypes), std::end(vio::kUnnamedFaultTypes),
                       [&](const vio::UnnamedFaultType& u) { return type == u.type; });
  };
  // Named by its own kind, or listed: exactly one of the two.
  const auto accounted = [&](const std::string& type) {
    return (vio::fault_kind_from_name(type) != FaultKind::kUnknown) != listed(type);
  };
  for (const std::string& t : types) {
    CAPTURE(t);
    CHECK(accounted(t));
  }
  // Control: a type the registry might gain tomorrow is neither.
  CHECK_FALSE(accounted("camera_smear"));
  for (const vio::UnnamedFaultType& u : vio::kUnnamedFaultTypes) {
    CAPTURE(u.type);
    CHECK(std::find(types.begin(), types.end(), u.type) != types.end());
    CHECK(u.seen_as != FaultKind::kUnknown);
  }
  // The other way round: no kind is left over from a type that is gone.
  for (int k = static_cast<int>(FaultKind::kUnknown) + 1; k < vio::kFaultKindCount; ++k) {
    const std::string name = vio::fault_kind_name(static_cast<FaultKind>(k));
    CAPTURE(name);
    CHECK(std::find(types.begin(), types.end(), name) != types.end());
    CHECK(vio::fault_kind_from_name(name) == static_cast<FaultKind>(k));
  }
}

TEST_CASE("run: camera stamps jittered by 3 ms while walking: named camera_jitter; protected, "
          "the updates' pixel noise grows with it and the filter stays found") {
  sim::SimulateConfig sc;
  sc.duration_s = 20.0;
  const Sequence seq = sim::simulate_sequence(sc);
  // Plan 33 of campaigns/random_tracks.json (its seed draws this jitter).
  const faults::FaultPlan plan = faults::parse_fault_plan(Json::parse(R"({"seed": 535283, "faults": [
      {"id": "j", "type": "camera_jitter", "start": {"time_s": 7.42}, "duration": {"time_s": 8},
       "sigma_s": 0.003135}]})"), "plan.json");
  app::RunOptions opt;
  opt.frontend = app::FrontendMode::kSimulated;
  opt.init = app::InitMode::kAuto;
  std::vector<StampedPose> ref;
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  auto ate = [&](const app::RunOutput& r) {
    const metrics::EvalOptions eo;
    return metrics::evaluate(app::estimate_poses(r.results), ref, eo).ate.at(0).translation_m.mean;
  };
  auto losses = [](const app::RunOutput& r) {
    int n = 0;
    for (const auto& f : r.results) n += (f.health.flags & vio::kFlagLost) ? 1 : 0;
    return n;
  };
  app::RunConfig on;
  on.msckf.resilience.mitigation = true;
  const app::RunOutput prot = app::run_sequence(seq, on, opt, &plan, {}, "plan.json");
  const app::RunOutput unprot = app::run_sequence(seq, app::RunConfig{}, opt, &plan, {}, "plan.json");
  bool named = false;
  for (const auto& f : prot.results)
    named = named || (f.health.verdicts[0].p >= 0.5 &&
                      f.health.verdicts[0].kind == FaultKind::kCameraJitter);
  CHECK(named);
  const double e_prot = ate(prot), e_unprot = ate(unprot);
  MESSAGE("ATE: protected " << e_prot << " m, unprotected " << e_unprot << " m");
  CHECK(losses(prot) == 0);
  CHECK(e_prot < 0.02);
  CHECK(e_unprot > 0.2);  // the control: the jitter's damage without the mitigation
}
