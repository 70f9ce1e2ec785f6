#include <doctest/doctest.h>

#include <cmath>

#include "metrics_test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/metrics/evaluate.hpp"

using namespace vifault;
using namespace vifault::metrics;
using vifault::test::make_trajectory;
using vifault::test::transformed;

namespace {
// n poses at 10 Hz on a straight line along x at 1.25 m/s (0.125 m per frame, exact in binary).
void line(std::size_t n, std::vector<TimeNs>& t, std::vector<Vec3>& p) {
  for (std::size_t i = 0; i < n; ++i) {
    t.push_back(static_cast<TimeNs>(i) * 100'000'000LL);
    p.emplace_back(0.125 * static_cast<double>(i), 0.0, 0.0);
  }
}
}  // namespace

TEST_CASE("RPE delta parsing") {
  CHECK(parse_rpe_delta("1f", "x").unit == DeltaUnit::frames);
  CHECK(parse_rpe_delta("0.5s", "x").value == 0.5);
  CHECK(parse_rpe_delta("0.50s", "x").label == "0.5s");
  CHECK(parse_rpe_delta("2m", "x").unit == DeltaUnit::metres);
  for (const char* bad : {"", "1", "1x", "-1s", "0f", "1.5f", "abcs", "nans"})
    CHECK_THROWS_AS(parse_rpe_delta(bad, "--rpe-delta"), InputError);
}

TEST_CASE("RPE pairs: frames, seconds and metres select the expected pairs") {
  std::vector<TimeNs> t;
  std::vector<Vec3> p;
  line(100, t, p);
  auto pairs = select_rpe_pairs(t, p, parse_rpe_delta("2f", ""), false);
  REQUIRE(pairs.size() == 49);
  CHECK(pairs[0] == std::make_pair<std::size_t, std::size_t>(0, 2));
  CHECK(pairs[1] == std::make_pair<std::size_t, std::size_t>(2, 4));
  CHECK(select_rpe_pairs(t, p, parse_rpe_delta("1f", ""), true).size() == 99);
  CHECK(select_rpe_pairs(t, p, parse_rpe_delta("2f", ""), true).size() == 98);

  pairs = select_rpe_pairs(t, p, parse_rpe_delta("0.5s", ""), false);
  REQUIRE(pairs.size() == 19);  // (0,5), (5,10), ..., (90,95); (95,100) is past the end
  CHECK(pairs.back() == std::make_pair<std::size_t, std::size_t>(90, 95));
  CHECK(select_rpe_pairs(t, p, parse_rpe_delta("0.5s", ""), true).size() == 95);

  pairs = select_rpe_pairs(t, p, parse_rpe_delta("1m", ""), false);
  REQUIRE(pairs.size() == 12);  // every 8 frames of 0.125 m
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    CHECK(pairs[k].first == 8 * k);
    CHECK(pairs[k].second == 8 * k + 8);
  }
  CHECK(select_rpe_pairs(t, p, parse_rpe_delta("1m", ""), true).size() == 92);
  CHECK(select_rpe_pairs(t, p, parse_rpe_delta("100m", ""), false).empty());
}

TEST_CASE("RPE pairs in seconds never span a gap in the estimate") {
  std::vector<TimeNs> t0;
  std::vector<Vec3> p0;
  line(100, t0, p0);
  std::vector<TimeNs> t;
  std::vector<Vec3> p;
  for (std::size_t i = 0; i < 100; ++i)
    if (i < 30 || i >= 50) {  // 3.0 .. 4.9 s missing
      t.push_back(t0[i]);
      p.push_back(p0[i]);
    }
  for (bool all : {false, true}) {
    const auto pairs = select_rpe_pairs(t, p, parse_rpe_delta("0.5s", ""), all);
    CHECK_FALSE(pairs.empty());
    for (const auto& [i, j] : pairs) {
      const double dt = ns_to_s(t[j] - t[i]);
      CHECK(dt >= 0.45);
      CHECK(dt <= 0.55);
    }
  }
  // Frames count matched poses, so a 1-frame step spans the gap (as evo).
  const auto f = select_rpe_pairs(t, p, parse_rpe_delta("1f", ""), false);
  CHECK(ns_to_s(t[f[29].second] - t[f[29].first]) == doctest::Approx(2.1));
}

TEST_CASE("RPE: invariant to an SE(3) change of the estimate's world frame, not to scale") {
  const auto ref = make_trajectory(1000, 20.0);
  auto est = ref;
  Rng rng(3);
  for (auto& sp : est) {
    sp.T.p += 0.02 * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian());
    sp.T.q = (sp.T.q * quat_exp(0.01 * Vec3(rng.gaussian(), rng.gaussian(), rng.gaussian()))).normalized();
  }
  EvalOptions o;
  o.rpe_deltas = {"1f", "7f", "1s", "2m"};
  for (bool all : {false, true}) {
    o.rpe_all_pairs = all;
    const Evaluation a = evaluate(est, ref, o);
    const Pose T(quat_exp(Vec3(1.0, -0.5, 2.0)), Vec3(10.0, -3.0, 4.0));
    const Evaluation b = evaluate(transformed(est, T), ref, o);
    for (std::size_t k = 0; k < a.rpe.size(); ++k) {
      CHECK(a.rpe[k].pairs > 5);
      CHECK(a.rpe[k].pairs == b.rpe[k].pairs);
      CHECK(b.rpe[k].translation_m.rmse == doctest::Approx(a.rpe[k].translation_m.rmse).epsilon(1e-9));
      CHECK(b.rpe[k].rotation_deg.mean == doctest::Approx(a.rpe[k].rotation_deg.mean).epsilon(1e-9));
      CHECK(a.rpe[k].translation_m.mean > 0.01);
    }
    auto scaled = est;
    for (auto& sp : scaled) sp.T.p *= 1.5;
    const Evaluation c = evaluate(scaled, ref, o);
    CHECK(c.rpe[2].translation_m.mean > 1.2 * a.rpe[2].translation_m.mean);
  }
}

TEST_CASE("RPE: a world-frame drift of v m/s gives |v| m per second of delta") {
  // Identity orientations, so E_ij's translation is exactly the drift over the interval.
  std::vector<StampedPose> ref, est;
  const Vec3 v(0.03, -0.04, 0.0);  // |v| = 0.05 m/s
  for (int i = 0; i <= 200; ++i) {  // 0 .. 10 s at 20 Hz, so every step fits exactly
    const double t = 0.05 * i;
    StampedPose r;
    r.t_ns = s_to_ns(t);
    r.T.p = Vec3(std::sin(t), t, 0.0);
    ref.push_back(r);
    r.T.p += v * t;
    est.push_back(r);
  }
  EvalOptions o;
  o.rpe_deltas = {"1s", "2s", "20f"};
  const Evaluation ev = evaluate(est, ref, o);
  CHECK(ev.rpe[0].translation_m.mean == doctest::Approx(0.05).epsilon(1e-9));
  CHECK(ev.rpe[0].translation_m.std < 1e-9);
  CHECK(ev.rpe[1].translation_m.mean == doctest::Approx(0.10).epsilon(1e-9));
  CHECK(ev.rpe[2].translation_m.mean == doctest::Approx(0.05).epsilon(1e-9));
  CHECK(ev.rpe[0].rotation_deg.max < 1e-9);
}

TEST_CASE("growth: regression slope over a sliding window") {
  std::vector<double> t, lin, quad;
  for (int i = 0; i <= 1000; ++i) {
    t.push_back(0.01 * i);  // 10 s at 100 Hz
    lin.push_back(0.02 + 0.1 * t.back());
    quad.push_back(0.01 * t.back() * t.back());
  }
  const Growth g = error_growth(t, lin, 2.0);
  CHECK(g.rate_mean_m_per_s == doctest::Approx(0.1).epsilon(1e-9));
  CHECK(g.rate_peak_m_per_s == doctest::Approx(0.1).epsilon(1e-9));
  CHECK(g.final_error_m == doctest::Approx(1.02).epsilon(1e-12));
  CHECK(g.t_s.front() == doctest::Approx(1.0));
  CHECK(g.t_s.back() == doctest::Approx(9.0));
  // A centred window gives the derivative 0.02 t of 0.01 t^2 exactly at its centre.
  const Growth q = error_growth(t, quad, 2.0);
  for (std::size_t k = 0; k < q.t_s.size(); k += 97)
    CHECK(q.rate_m_per_s[k] == doctest::Approx(0.02 * q.t_s[k]).epsilon(1e-6));
  CHECK(q.rate_peak_t_s == doctest::Approx(9.0));
  CHECK(q.rate_mean_m_per_s == doctest::Approx(0.1).epsilon(1e-6));  // mean of 0.02 t on [1, 9]
  const Growth s = error_growth({0.0, 1.0}, {0.0, 1.0}, 5.0);
  CHECK(s.rate_m_per_s.empty());
  CHECK(std::isnan(s.rate_mean_m_per_s));
}
