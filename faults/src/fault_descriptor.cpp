// Helpers shared by the fault type descriptors and the plan parser.
#include "fault_descriptor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vifault/core/error.hpp"

namespace vifault::faults {

namespace {

// A time-stamp jitter is clamped to +-kJitterClamp of the smaller gap to the neighbours, so
// jitter alone never reorders samples.
constexpr double kJitterClamp = 0.45;

}  // namespace

void Problems::run(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    list.emplace_back(e.what());
  }
}

void Problems::throw_if_any(const std::string& source) const {
  if (list.empty()) return;
  std::string msg = list.size() == 1 ? list.front()
                                     : source + ": " + std::to_string(list.size()) +
                                           " problems in the fault plan:\n  " + join(list, "\n  ");
  throw InputError(msg);
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

void require(JsonReader& r, const std::string& key, const std::string& what) {
  if (!r.has(key)) r.fail(key, "missing; " + what);
}

void get_vec3(JsonReader& r, const std::string& key, Vec3& out) {
  const Json* v = r.raw(key);
  if (!v) return;
  if (v->is_number()) {
    const double x = v->get<double>();
    if (!std::isfinite(x)) r.fail(key, "expected a finite number");
    out = Vec3::Constant(x);
  } else if (v->is_array() && v->size() == 3 &&
             std::all_of(v->begin(), v->end(), [](const Json& e) { return e.is_number(); })) {
    for (int i = 0; i < 3; ++i) out[i] = (*v)[static_cast<std::size_t>(i)].get<double>();
    if (!out.allFinite()) r.fail(key, "expected finite numbers");
  } else {
    r.fail(key, "expected a number or an array [x, y, z], got " + v->dump());
  }
}

void parse_sensors(JsonReader& r, ImuSensors& out) {
  const Json* v = r.raw("sensors");
  if (!v) return;
  if (!v->is_array() || v->empty())
    r.fail("sensors", "expected a non-empty array of \"gyro\", \"accel\"");
  out.gyro = out.accel = false;
  for (const auto& e : *v) {
    const std::string s = e.is_string() ? e.get<std::string>() : e.dump();
    if (s == "gyro") {
      out.gyro = true;
    } else if (s == "accel") {
      out.accel = true;
    } else {
      r.fail("sensors", "'" + s + "' is not valid, expected \"gyro\" and/or \"accel\"");
    }
  }
}

void parse_time_offset(JsonReader& r, Problems& p, double& offset_s) {
  p.run([&] {
    require(r, "offset_s", "the time stamp offset in seconds");
    r.get_in("offset_s", offset_s, -10.0, 10.0);
  });
}

void parse_jitter(JsonReader& r, Problems& p, double& sigma_s) {
  p.run([&] {
    require(r, "sigma_s", "the time stamp jitter std in seconds (>= 0)");
    r.get("sigma_s", sigma_s);
    if (sigma_s < 0.0) r.fail("sigma_s", "negative sigma, expected >= 0");
  });
}

TimeNs neighbour_gap(const std::vector<TimeNs>& t, std::size_t i) {
  TimeNs g = std::numeric_limits<TimeNs>::max();
  if (i > 0) g = std::min(g, t[i] - t[i - 1]);
  if (i + 1 < t.size()) g = std::min(g, t[i + 1] - t[i]);
  return g == std::numeric_limits<TimeNs>::max() ? TimeNs{1000000000} : g;
}

TimeNs jitter_ns(Rng& rng, double sigma_s, TimeNs gap_ns) {
  const double d = sigma_s * 1e9 * rng.gaussian();
  const double lim = kJitterClamp * static_cast<double>(gap_ns);
  return static_cast<TimeNs>(std::llround(std::clamp(d, -lim, lim)));
}

std::string shifted(TimeNs d) { return "shifted_ns=" + std::to_string(d); }

}  // namespace vifault::faults
