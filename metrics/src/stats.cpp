#include "vifault/metrics/stats.hpp"

#include <algorithm>
#include <cmath>

namespace vifault::metrics {

Stats compute_stats(const std::vector<double>& e) {
  std::vector<double> v;
  v.reserve(e.size());
  for (double x : e)
    if (std::isfinite(x)) v.push_back(x);
  Stats s;
  s.count = v.size();
  if (v.empty()) return s;
  const double n = static_cast<double>(v.size());
  double sum = 0.0, sum_sq = 0.0;
  for (double x : v) {
    sum += x;
    sum_sq += x * x;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  s.sse = sum_sq;
  double var = 0.0;  // two-pass for accuracy
  for (double x : v) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / n);
  const auto [mn, mx] = std::minmax_element(v.begin(), v.end());
  s.min = *mn;
  s.max = *mx;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  s.median = v[mid];
  if (v.size() % 2 == 0) {
    const double lower = *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid));
    s.median = 0.5 * (s.median + lower);
  }
  return s;
}

}  // namespace vifault::metrics
