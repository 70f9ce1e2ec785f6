#pragma once
// Summary statistics of an error sample, defined as evo defines them.
#include <cstddef>
#include <limits>
#include <vector>

namespace vifault::metrics {

/// rmse = sqrt(mean(e^2)); std is the population standard deviation (ddof = 0, as evo/numpy).
/// An empty sample has count 0 and NaN everywhere else (written as null in JSON).
struct Stats {
  double rmse = std::numeric_limits<double>::quiet_NaN();
  double mean = std::numeric_limits<double>::quiet_NaN();
  double median = std::numeric_limits<double>::quiet_NaN();
  double std = std::numeric_limits<double>::quiet_NaN();
  double min = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  /// Sum of squares (evo's `sse`). Not written to metrics.json (its layout is fixed).
  double sse = std::numeric_limits<double>::quiet_NaN();
  std::size_t count = 0;
};

/// Statistics of the finite values of `e` (non-finite values are skipped, never averaged in).
/// The median of an even count is the mean of the two middle values (numpy).
Stats compute_stats(const std::vector<double>& e);

}  // namespace vifault::metrics
