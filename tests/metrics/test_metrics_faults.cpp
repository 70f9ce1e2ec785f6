#include <doctest/doctest.h>

#include <cmath>

#include "metrics_test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/metrics/evaluate.hpp"

using namespace vifault;
using namespace vifault::metrics;

namespace {
constexpr TimeNs kT0 = 1'000'000'000'000LL;

// 30 s at 100 Hz: 0.02 m before 10 s, a ramp to 0.5 m during the fault [10, 12] s, then an
// exponential return e = 0.02 + 0.48 exp(-(t - 12) / 1 s).
void profile(std::vector<TimeNs>& t_ns, std::vector<double>& e) {
  for (int i = 0; i <= 3000; ++i) {
    const double t = 0.01 * i;
    t_ns.push_back(kT0 + static_cast<TimeNs>(i) * 10'000'000LL);
    if (i < 1000) e.push_back(0.02);
    else if (i <= 1200) e.push_back(0.02 + 0.48 * (t - 10.0) / 2.0);
    else e.push_back(0.02 + 0.48 * std::exp(-(t - 12.0)));
  }
}
const FaultWindow kWin{"drop", "camera_drop", kT0 + 10'000'000'000LL, kT0 + 12'000'000'000LL};
}  // namespace

TEST_CASE("fault windows: before, during, after, peak and time to recover") {
  std::vector<TimeNs> t;
  std::vector<double> e;
  profile(t, e);
  const auto r = fault_window_metrics(t, e, {kWin}, FaultWindowOptions{}, kT0);
  REQUIRE(r.size() == 1);
  CHECK(r[0].pre_count == 500);
  CHECK(r[0].pre_mean_m == doctest::Approx(0.02).epsilon(1e-12));
  CHECK(r[0].during_count == 201);
  CHECK(r[0].during_mean_m == doctest::Approx(0.26).epsilon(1e-9));
  CHECK(r[0].after_mean_m == doctest::Approx(0.068).epsilon(0.01));  // 0.02 + 0.48 * 1/10
  CHECK(r[0].peak_m == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(r[0].peak_t_s == doctest::Approx(12.0));
  CHECK(r[0].threshold_m == doctest::Approx(0.07).epsilon(1e-12));  // max(2 * 0.02, 0.02 + 0.05)
  CHECK(r[0].recovered);
  // 0.48 exp(-tau) <= 0.05  ->  tau >= ln(9.6) = 2.2618 s; the next 10 ms sample.
  CHECK(r[0].time_to_recover_s >= std::log(9.6));
  CHECK(r[0].time_to_recover_s <= std::log(9.6) + 0.0101);
  CHECK_FALSE(r[0].diverged);

  FaultWindowOptions o;
  o.recover_factor = 5.0;  // threshold max(0.1, 0.07) = 0.1: 0.48 exp(-tau) <= 0.08
  const auto r5 = fault_window_metrics(t, e, {kWin}, o, kT0);
  CHECK(r5[0].time_to_recover_s == doctest::Approx(std::log(6.0)).epsilon(0.01));
}

TEST_CASE("fault windows: a short dip is not a recovery; never recovering is reported") {
  std::vector<TimeNs> t;
  std::vector<double> e;
  profile(t, e);
  for (std::size_t i = 1201; i < e.size(); ++i)  // 0.5 s dip at 14 s, down for good at 20 s
    e[i] = (i >= 1400 && i < 1450) || i >= 2000 ? 0.03 : 0.3;
  auto r = fault_window_metrics(t, e, {kWin}, FaultWindowOptions{}, kT0);
  CHECK(r[0].recovered);
  CHECK(r[0].time_to_recover_s == doctest::Approx(8.0).epsilon(1e-9));
  for (std::size_t i = 1201; i < e.size(); ++i) e[i] = 0.3;
  r = fault_window_metrics(t, e, {kWin}, FaultWindowOptions{}, kT0);
  CHECK_FALSE(r[0].recovered);
  CHECK(std::isnan(r[0].time_to_recover_s));
  // A non-finite estimate or an error past the threshold inside the window is divergence.
  e[1500] = std::nan("");
  r = fault_window_metrics(t, e, {kWin}, FaultWindowOptions{}, kT0);
  CHECK(r[0].diverged);
  // No pose before the fault: no pre-fault level, so no threshold.
  const FaultWindow early{"early", "", kT0, kT0 + 1'000'000'000LL};
  r = fault_window_metrics(t, e, {early}, FaultWindowOptions{}, kT0);
  CHECK(r[0].pre_count == 0);
  CHECK(std::isnan(r[0].threshold_m));
  CHECK_FALSE(r[0].recovered);
}

TEST_CASE("fault windows through evaluate: error profile added to a copy of the reference") {
  std::vector<TimeNs> t;
  std::vector<double> e;
  profile(t, e);
  std::vector<StampedPose> ref(t.size()), est;
  for (std::size_t i = 0; i < t.size(); ++i) {
    ref[i].t_ns = t[i];
    ref[i].T.p = Vec3(std::cos(0.01 * double(i)), 0.5, 1.0);
  }
  est = ref;
  for (std::size_t i = 0; i < t.size(); ++i) est[i].T.p.y() += e[i];
  EvalOptions o;
  o.align = {"none"};
  o.fault_windows = {kWin};
  const Evaluation ev = evaluate(est, ref, o);
  REQUIRE(ev.fault_windows.size() == 1);
  CHECK(ev.fault_windows[0].recovered);
  CHECK(ev.fault_windows[0].time_to_recover_s == doctest::Approx(2.27).epsilon(0.005));
  const Json j = to_json(ev);
  CHECK(j["fault_windows"][0]["id"] == "drop");
  CHECK(j["fault_windows"][0]["t0_s"].get<double>() == doctest::Approx(10.0));
  CHECK(j["fault_windows"][0]["pre_mean_m"].get<double>() == doctest::Approx(0.02).epsilon(1e-9));
}

TEST_CASE("fault event log: windows per fault_id from columns found by header name") {
  const std::string log =
      "t_ns,stream,index,fault_id,type,action\n"
      "1000,cam0,5,drop1,camera_drop,start\n"
      "2000,cam0,6,drop1,camera_drop,apply\n"
      "3000,cam0,7,drop1,camera_drop,end\n"
      "500,imu0,1,noise,imu_noise,start\n"
      "4000,imu0,2,noise,imu_noise,end\n";
  const auto w = parse_fault_windows(log, "events.csv");
  REQUIRE(w.size() == 2);
  CHECK(w[0].id == "noise");
  CHECK(w[0].t0_ns == 500);
  CHECK(w[0].t1_ns == 4000);
  CHECK(w[0].type == "imu_noise");
  CHECK(w[1].id == "drop1");
  CHECK(w[1].t0_ns == 1000);
  CHECK(w[1].t1_ns == 3000);
  const auto p = parse_fault_windows("fault_id,x,t_ns\na,1,7\na,2,9\n", "p.csv");
  REQUIRE(p.size() == 1);
  CHECK(p[0].t0_ns == 7);
  CHECK(p[0].t1_ns == 9);
  CHECK(p[0].type.empty());
  CHECK(parse_fault_windows("t_ns,fault_id\n", "e.csv").empty());
  auto msg = [](const std::string& text) {
    try {
      parse_fault_windows(text, "bad.csv");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(msg("t_ns,stream,index,type\n1,a,2,b\n").find("fault_id") != std::string::npos);
  CHECK(msg("t_ns,fault_id\n1,a\n2\n").find("bad.csv:3") != std::string::npos);
  CHECK(msg("t_ns,fault_id\n1.5,a\n").find("bad.csv:2") != std::string::npos);
  CHECK(msg("").find("empty") != std::string::npos);
}
