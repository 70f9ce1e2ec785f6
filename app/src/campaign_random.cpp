// A campaign's random fault study (key `random`): plans drawn deterministically from
// documented ranges per fault type, each a run of the family "random".
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "campaign_internal.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/faults/plan.hpp"

namespace vifault::app::campaign_internal {

namespace {

/// One severity parameter: drawn uniformly in [lo, hi], log-uniformly when `log`, rounded to
/// an integer when `integer`.
struct Param {
  const char* key;
  double lo, hi;
  bool log = false;
  bool integer = false;
};

/// A fault type's draw: its duration [s] and its severity parameters, plus fixed keys.
struct TypeRange {
  const char* type;
  double duration_lo_s, duration_hi_s;
  std::vector<Param> params;
  const char* fixed = "{}";  ///< keys every drawn fault of the type carries
};

// The ranges: around the shipped examples (plans/<type>.json) and the paper's severities, a
// little beyond them on both sides. docs/campaigns.md lists them.
const std::vector<TypeRange>& ranges() {
  static const std::vector<TypeRange> r = {
      {"imu_dropout", 0.1, 2.0, {}},
      {"imu_freeze", 0.1, 1.5, {}},
      {"imu_noise", 0.5, 5.0, {{"factor", 2.0, 20.0, true}}},
      {"imu_scale", 0.5, 5.0, {{"factor", 1.5, 10.0, true}}},
      {"imu_spike", 2.0, 10.0,
       {{"probability", 0.002, 0.02, true}, {"gyro_magnitude", 0.3, 2.0}, {"accel_magnitude", 5.0, 30.0}}},
      {"imu_bias_drift", 10.0, 40.0, {{"gyro_rate", 0.002, 0.02, true}}},
      {"imu_saturation", 2.0, 20.0, {{"gyro_limit", 1.0, 3.0}, {"accel_limit", 12.0, 30.0}}},
      {"imu_jitter", 5.0, 30.0, {{"sigma_s", 0.0002, 0.002, true}}},
      {"camera_drop", 0.25, 3.0, {}},
      {"camera_freeze", 0.25, 2.0, {}},
      {"camera_occlusion", 0.5, 4.0, {{"fraction", 0.1, 0.5}}, R"({"mode": "opaque"})"},
      {"camera_noise", 2.0, 20.0, {{"sigma", 5.0, 30.0}}},
      {"camera_random_drop", 5.0, 30.0, {{"probability", 0.05, 0.3}}},
      {"camera_exposure", 0.5, 4.0, {{"gain", 0.3, 3.0, true}, {"offset", 0.0, 40.0}}},
      {"camera_desync", 1.0, 5.0, {{"lag_frames", 1, 2, false, true}}, R"({"streams": ["cam1"]})"},
      {"camera_jitter", 5.0, 20.0, {{"sigma_s", 0.001, 0.005}}},
      {"camera_blur", 0.5, 3.0, {{"length_px", 5.0, 25.0}, {"angle_deg", 0.0, 180.0}},
       R"({"kernel": "motion"})"},
      {"camera_time_offset", 5.0, 30.0, {{"offset_s", 0.002, 0.02, true}}},
  };
  return r;
}

const TypeRange* range_of(const std::string& type) {
  for (const TypeRange& t : ranges())
    if (type == t.type) return &t;
  return nullptr;
}

/// A value printed with 4 significant digits and read back, so the plan file and the
/// parameters table hold the same number.
double rounded(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return std::strtod(buf, nullptr);
}

double draw(Rng& rng, double lo, double hi, bool log) {
  if (hi <= lo) return lo;
  return log ? std::exp(rng.uniform(std::log(lo), std::log(hi))) : rng.uniform(lo, hi);
}

/// One fault of `t` within [t0_s, t1_s] (started at `start_s` when given, else anywhere it
/// fits), with its id and its row of the parameters table.
Json draw_fault(Rng& rng, const TypeRange& t, double t0_s, double t1_s, const std::string& id,
                double start_s, Json& row) {
  // Start times on the millisecond, rounded down: the window ends within [t0_s, t1_s].
  const auto ms_floor = [](double v) { return std::floor(v * 1000.0) / 1000.0; };
  double dur = rounded(std::min(draw(rng, t.duration_lo_s, t.duration_hi_s, true),
                                0.5 * (t1_s - t0_s)));
  double start = 0.0;
  if (start_s >= 0.0) {
    // Within another fault's window: shortened where it would pass the span's end.
    start = ms_floor(std::min(start_s, t1_s - 0.05));
    dur = std::min(dur, ms_floor(t1_s - start));
  } else {
    start = ms_floor(rng.uniform(t0_s, t1_s - dur));
  }
  Json f = Json::parse(t.fixed);
  f["id"] = id;
  f["type"] = t.type;
  f["start"] = {{"time_s", start}};
  f["duration"] = {{"time_s", dur}};
  row = {{"type", t.type}, {"start_s", start}, {"duration_s", dur}};
  for (const Param& p : t.params) {
    double v = draw(rng, p.lo, p.hi, p.log);
    if (p.integer) {
      const auto n = static_cast<long long>(std::floor(v + 0.5));
      f[p.key] = n;
      row[p.key] = n;
    } else {
      v = rounded(v);
      f[p.key] = v;
      row[p.key] = v;
    }
  }
  return f;
}

}  // namespace

std::vector<std::string> random_fault_types() {
  std::vector<std::string> v;
  for (const TypeRange& t : ranges()) v.push_back(t.type);
  return v;
}

std::vector<RandomPlan> draw_random_plans(const RandomStudy& s) {
  Rng rng = Rng::stream(s.seed, "campaign.random");
  std::vector<RandomPlan> out;
  for (int k = 0; k < s.count; ++k) {
    RandomPlan p;
    char label[32];
    std::snprintf(label, sizeof label, "plan-%04d", k + 1);
    p.label = label;
    Json faults = Json::array(), rows = Json::array();
    const std::size_t first = static_cast<std::size_t>(rng.uniform_int(s.types.size()));
    Json row;
    faults.push_back(draw_fault(rng, *range_of(s.types[first]), s.t0_s, s.t1_s, "f1", -1.0, row));
    rows.push_back(row);
    // A second fault of another type, starting within the first one's window.
    if (s.max_faults > 1 && s.types.size() > 1 && rng.bernoulli(0.5)) {
      std::size_t second = static_cast<std::size_t>(rng.uniform_int(s.types.size() - 1));
      if (second >= first) ++second;
      const double a = faults[0]["start"]["time_s"].get<double>();
      const double d = faults[0]["duration"]["time_s"].get<double>();
      faults.push_back(draw_fault(rng, *range_of(s.types[second]), s.t0_s, s.t1_s, "f2",
                                  a + rng.uniform() * d, row));
      rows.push_back(row);
    }
    p.plan = Json{{"seed", rng.uniform_int(1000000) + 1}, {"faults", faults}};
    p.params = {{"faults", rows}};
    out.push_back(std::move(p));
  }
  return out;
}

RandomStudy parse_random_study(const Json& j, const std::string& src, double default_t1_s) {
  JsonReader r(j, src, "random");
  RandomStudy s;
  r.get_in("count", s.count, 1, 10000);
  r.get("seed", s.seed);
  r.get_in("max_faults", s.max_faults, 1, 2);
  if (const Json* t = r.raw("types")) {
    if (!t->is_array() || t->empty()) r.fail("types", "expected a non-empty array of fault types");
    std::set<std::string> seen;
    for (const Json& e : *t) {
      if (!e.is_string() || range_of(e.get<std::string>()) == nullptr) {
        std::string list;
        for (const auto& n : random_fault_types()) list += (list.empty() ? "" : ", ") + n;
        r.fail("types", e.dump() + " is not a fault type with draw ranges, expected one of: " + list);
      }
      if (!seen.insert(e.get<std::string>()).second)
        r.fail("types", e.dump() + " is listed twice");
      s.types.push_back(e.get<std::string>());
    }
  } else {
    s.types = random_fault_types();
  }
  std::vector<double> span = {2.0, default_t1_s};
  r.get("span_s", span);
  if (span.size() != 2 || !(std::isfinite(span[0]) && std::isfinite(span[1])) ||
      !(span[0] >= 0.0 && span[1] - span[0] >= 1.0 && span[1] <= 1e6))
    r.fail("span_s", "expected [t0, t1] in seconds with 0 <= t0, t1 - t0 >= 1 and t1 <= 1e6");
  s.t0_s = span[0];
  s.t1_s = span[1];
  r.finish();
  return s;
}

}  // namespace vifault::app::campaign_internal
