#include "vifault/metrics/association.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "vifault/core/error.hpp"

namespace vifault::metrics {

bool is_finite(const Pose& T) { return T.p.allFinite() && T.q.coeffs().allFinite(); }

namespace {

void check_increasing(const std::vector<StampedPose>& v, const char* what) {
  for (std::size_t i = 1; i < v.size(); ++i)
    if (v[i].t_ns <= v[i - 1].t_ns)
      throw InputError(std::string(what) + " trajectory: pose " + std::to_string(i) +
                       " has timestamp " + std::to_string(v[i].t_ns) +
                       " not after the previous one; timestamps must increase strictly");
}

// Index of the element of sorted `t` nearest to x (ties go to the earlier one); t non-empty.
std::size_t nearest(const std::vector<TimeNs>& t, TimeNs x) {
  const auto it = std::lower_bound(t.begin(), t.end(), x);
  if (it == t.begin()) return 0;
  if (it == t.end()) return t.size() - 1;
  const std::size_t j = static_cast<std::size_t>(it - t.begin());
  return (x - t[j - 1] <= t[j] - x) ? j - 1 : j;
}

}  // namespace

Association associate(const std::vector<StampedPose>& est, const std::vector<StampedPose>& ref,
                      const AssociationOptions& opts) {
  if (!(opts.max_dt_s >= 0.0) || !std::isfinite(opts.max_dt_s))
    throw InputError("association: max_dt_s must be a finite number >= 0, got " +
                     std::to_string(opts.max_dt_s));
  if (!std::isfinite(opts.offset_s))
    throw InputError("association: offset_s must be finite");
  check_increasing(est, "estimate");
  check_increasing(ref, "reference");
  Association a;
  a.est_count = est.size();
  a.ref_count = ref.size();
  if (est.empty() || ref.empty()) return a;

  const TimeNs max_dt_ns = s_to_ns(opts.max_dt_s);
  const TimeNs offset_ns = s_to_ns(opts.offset_s);
  std::vector<TimeNs> t_ref(ref.size());
  for (std::size_t j = 0; j < ref.size(); ++j) t_ref[j] = ref[j].t_ns;

  std::vector<TimeNs> t_est_finite;  // shifted stamps of finite estimates (for coverage)
  t_est_finite.reserve(est.size());
  for (std::size_t i = 0; i < est.size(); ++i)
    if (is_finite(est[i].T)) t_est_finite.push_back(est[i].t_ns + offset_ns);

  if (opts.convention == Convention::evo && est.size() > ref.size()) {
    // evo matches the shorter trajectory into the longer: each reference stamp to the nearest
    // shifted estimate stamp (ties to the earlier, as numpy's argmin).
    std::vector<TimeNs> t_est(est.size());
    for (std::size_t i = 0; i < est.size(); ++i) t_est[i] = est[i].t_ns + offset_ns;
    for (std::size_t j = 0; j < ref.size(); ++j) {
      const std::size_t i = nearest(t_est, t_ref[j]);
      if (std::llabs(t_est[i] - t_ref[j]) <= max_dt_ns) {
        const bool fin = is_finite(est[i].T);
        a.pairs.push_back({i, j, fin});
        if (!fin) ++a.nonfinite;
      }
    }
  } else {
    for (std::size_t i = 0; i < est.size(); ++i) {
      const TimeNs t = est[i].t_ns + offset_ns;
      const std::size_t j = nearest(t_ref, t);
      if (std::llabs(t_ref[j] - t) <= max_dt_ns) {
        const bool fin = is_finite(est[i].T);
        a.pairs.push_back({i, j, fin});
        if (!fin) ++a.nonfinite;
      }
    }
  }
  a.matched = a.pairs.size();

  // Coverage: a reference stamp is covered by a finite estimate within
  // max(max_dt, half the median estimate period).
  if (!t_est_finite.empty()) {
    TimeNs half_period = 0;
    if (t_est_finite.size() >= 2) {
      std::vector<TimeNs> d(t_est_finite.size() - 1);
      for (std::size_t i = 0; i + 1 < t_est_finite.size(); ++i)
        d[i] = t_est_finite[i + 1] - t_est_finite[i];
      std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
      half_period = d[d.size() / 2] / 2;
    }
    const TimeNs h = std::max(max_dt_ns, half_period);
    std::size_t covered = 0;
    for (TimeNs tr : t_ref) {
      const std::size_t k = nearest(t_est_finite, tr);
      if (std::llabs(t_est_finite[k] - tr) <= h) ++covered;
    }
    a.coverage = static_cast<double>(covered) / static_cast<double>(ref.size());
  }
  return a;
}

}  // namespace vifault::metrics
