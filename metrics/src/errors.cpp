#include "vifault/metrics/errors.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace vifault::metrics {

namespace {
constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Rotation angle of a unit quaternion [rad], accurate near zero.
double quat_angle(const Quat& q) { return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())); }
// evo's filter_pairs_by_path (rel_delta_tol 0.1), operation for operation, so that its
// threshold and argmin decisions come out the same.
std::vector<std::pair<std::size_t, std::size_t>> evo_path_pairs(const std::vector<Vec3>& p,
                                                                double delta, bool all_pairs) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  const std::size_t n = p.size();
  if (n < 2) return pairs;
  if (!all_pairs) {
    // Record every pose at which the summed segment lengths reach delta (then restart the sum);
    // pairs join consecutive recorded poses, so the first pair starts at the first record.
    std::vector<std::size_t> ids;
    double path = 0.0;
    for (std::size_t k = 1; k < n; ++k) {
      path += (p[k] - p[k - 1]).norm();
      if (path >= delta) {
        ids.push_back(k);
        path = 0.0;
      }
    }
    for (std::size_t m = 1; m < ids.size(); ++m) pairs.emplace_back(ids[m - 1], ids[m]);
    return pairs;
  }
  std::vector<double> dist(n, 0.0);  // cumulative sum of segment lengths (numpy cumsum)
  for (std::size_t k = 1; k < n; ++k) dist[k] = dist[k - 1] + (p[k - 1] - p[k]).norm();
  const double tol = delta * 0.1;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    // |(d_k - d_i) - delta| falls then rises along k (d is non-decreasing), so the first
    // minimum (numpy's argmin) is found by scanning until the value rises above it.
    std::size_t best_k = i + 1;
    double best = std::abs((dist[i + 1] - dist[i]) - delta);
    for (std::size_t k = i + 2; k < n; ++k) {
      const double v = std::abs((dist[k] - dist[i]) - delta);
      if (v < best) {
        best = v;
        best_k = k;
      } else if (v > best) {
        break;
      }
    }
    if (!(best > tol)) pairs.emplace_back(i, best_k);
  }
  return pairs;
}

}  // namespace

PoseErrors absolute_errors(const std::vector<Pose>& est, const std::vector<Pose>& ref) {
  PoseErrors out;
  out.translation_m.resize(est.size());
  out.rotation_deg.resize(est.size());
  for (std::size_t i = 0; i < est.size(); ++i) {
    out.translation_m[i] = (ref[i].p - est[i].p).norm();
    out.rotation_deg[i] = quat_angle(ref[i].q.conjugate() * est[i].q) * kRadToDeg;
  }
  return out;
}

RpeDelta parse_rpe_delta(const std::string& text, const std::string& where) {
  const std::string valid = "expected <positive number><f|s|m>, e.g. 1f, 0.5s, 2m";
  if (text.size() < 2) throw InputError(where + ": RPE delta '" + text + "' is not valid, " + valid);
  RpeDelta d;
  const char u = text.back();
  if (u == 'f') d.unit = DeltaUnit::frames;
  else if (u == 's') d.unit = DeltaUnit::seconds;
  else if (u == 'm') d.unit = DeltaUnit::metres;
  else throw InputError(where + ": RPE delta '" + text + "' has no unit, " + valid);
  try {
    d.value = parse_double(text.substr(0, text.size() - 1), where);
  } catch (const InputError&) {
    throw InputError(where + ": RPE delta '" + text + "' is not valid, " + valid);
  }
  if (!(d.value > 0.0)) throw InputError(where + ": RPE delta '" + text + "' must be positive");
  // Seconds become int64 nanoseconds, frames an index: both bounded (kMaxDurationS).
  if (d.value > 1e9) throw InputError(where + ": RPE delta '" + text + "' must be at most 1e9");
  if (d.unit == DeltaUnit::frames && d.value != std::floor(d.value))
    throw InputError(where + ": RPE delta '" + text + "': frames must be a whole number");
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.12g%c", d.value, u);
  d.label = buf;
  return d;
}

std::vector<std::pair<std::size_t, std::size_t>> select_rpe_pairs(
    const std::vector<TimeNs>& t_ns, const std::vector<Vec3>& p_ref, const RpeDelta& delta,
    bool all_pairs, Convention convention) {
  if (delta.unit == DeltaUnit::metres && convention == Convention::evo)
    return evo_path_pairs(p_ref, delta.value, all_pairs);
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  const std::size_t n = t_ns.size();
  if (n < 2) return pairs;
  switch (delta.unit) {
    case DeltaUnit::frames: {
      const auto d = static_cast<std::size_t>(delta.value);
      const std::size_t step = all_pairs ? 1 : d;
      for (std::size_t i = 0; i + d < n; i += step) pairs.emplace_back(i, i + d);
      break;
    }
    case DeltaUnit::seconds: {
      // j nearest in time to t_i + delta, accepted within 10 % of delta. Consecutive pairs
      // start where the previous ended; after a gap, at the first pose past t_i + delta.
      const TimeNs d_ns = s_to_ns(delta.value);
      const TimeNs tol_ns = s_to_ns(0.1 * delta.value);
      std::size_t i = 0;
      while (i + 1 < n) {
        const TimeNs target = t_ns[i] + d_ns;
        const auto it = std::lower_bound(t_ns.begin() + static_cast<std::ptrdiff_t>(i) + 1,
                                         t_ns.end(), target);
        std::size_t j = static_cast<std::size_t>(it - t_ns.begin());
        const std::size_t after = j;  // first pose at or past the target
        if (j == n || (j > i + 1 && target - t_ns[j - 1] <= t_ns[j] - target)) --j;
        const bool ok = j > i && std::llabs(t_ns[j] - target) <= tol_ns;
        if (ok) pairs.emplace_back(i, j);
        if (all_pairs) ++i;
        else if (ok) i = j;
        else if (after >= n) break;
        else i = std::max(after, i + 1);
      }
      break;
    }
    case DeltaUnit::metres: {
      std::vector<double> dist(n, 0.0);  // distance travelled along the reference
      for (std::size_t k = 1; k < n; ++k) dist[k] = dist[k - 1] + (p_ref[k] - p_ref[k - 1]).norm();
      if (!all_pairs) {
        // evo's walk: record an index each time the summed path reaches delta, then reset.
        std::size_t last = 0;
        double acc = 0.0;
        for (std::size_t k = 1; k < n; ++k) {
          acc += dist[k] - dist[k - 1];
          if (acc >= delta.value) {
            pairs.emplace_back(last, k);
            last = k;
            acc = 0.0;
          }
        }
      } else {
        const double tol = 0.1 * delta.value;
        for (std::size_t i = 0; i + 1 < n; ++i) {
          const double target = dist[i] + delta.value;
          const auto it = std::lower_bound(dist.begin() + static_cast<std::ptrdiff_t>(i) + 1,
                                           dist.end(), target);
          std::size_t j = static_cast<std::size_t>(it - dist.begin());
          if (j == n || (j > i + 1 && target - dist[j - 1] <= dist[j] - target)) --j;
          if (j > i && std::abs(dist[j] - target) <= tol) pairs.emplace_back(i, j);
        }
      }
      break;
    }
  }
  return pairs;
}

PoseErrors relative_errors(const std::vector<Pose>& est, const std::vector<Pose>& ref,
                           const std::vector<std::pair<std::size_t, std::size_t>>& pairs) {
  PoseErrors out;
  out.translation_m.reserve(pairs.size());
  out.rotation_deg.reserve(pairs.size());
  for (const auto& [i, j] : pairs) {
    const Pose Q = ref[i].inverse() * ref[j];
    const Pose P = est[i].inverse() * est[j];
    const Pose E = Q.inverse() * P;
    out.translation_m.push_back(E.p.norm());
    out.rotation_deg.push_back(quat_angle(E.q) * kRadToDeg);
  }
  return out;
}

Growth error_growth(const std::vector<double>& t_in, const std::vector<double>& e_in,
                    double window_s) {
  Growth g;
  g.window_s = window_s;
  g.rate_mean_m_per_s = g.rate_peak_m_per_s = g.rate_peak_t_s = kNaN;
  g.final_error_m = g.final_t_s = kNaN;
  std::vector<double> t, e;
  for (std::size_t k = 0; k < t_in.size(); ++k)
    if (std::isfinite(e_in[k])) {
      t.push_back(t_in[k]);
      e.push_back(e_in[k]);
    }
  if (t.empty()) return g;
  g.final_error_m = e.back();
  g.final_t_s = t.back();
  const double half = 0.5 * window_s;
  constexpr double eps = 1e-9;  // 1 ns, so that sample times on a grid give symmetric windows
  std::size_t lo = 0, hi = 0;  // window [lo, hi)
  double sum = 0.0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (t[k] - half < t.front() - eps || t[k] + half > t.back() + eps) continue;
    while (lo < t.size() && t[lo] < t[k] - half - eps) ++lo;
    hi = std::max(hi, lo);
    while (hi < t.size() && t[hi] <= t[k] + half + eps) ++hi;
    const std::size_t m = hi - lo;
    if (m < 3) continue;
    double st = 0.0, se = 0.0, stt = 0.0, ste = 0.0;  // centred on t[k] for accuracy
    for (std::size_t q = lo; q < hi; ++q) {
      const double dt = t[q] - t[k];
      st += dt;
      se += e[q];
      stt += dt * dt;
      ste += dt * e[q];
    }
    const double md = static_cast<double>(m);
    const double den = md * stt - st * st;
    if (!(den > 0.0)) continue;
    const double slope = (md * ste - st * se) / den;
    g.t_s.push_back(t[k]);
    g.rate_m_per_s.push_back(slope);
    sum += slope;
    if (!(slope <= g.rate_peak_m_per_s)) {  // also replaces the initial NaN
      g.rate_peak_m_per_s = slope;
      g.rate_peak_t_s = t[k];
    }
  }
  if (!g.rate_m_per_s.empty()) g.rate_mean_m_per_s = sum / static_cast<double>(g.rate_m_per_s.size());
  return g;
}

}  // namespace vifault::metrics
