#pragma once
// Time association of an estimated trajectory with a reference trajectory.
#include <cstddef>
#include <vector>

#include "vifault/core/sequence.hpp"
#include "vifault/metrics/convention.hpp"

namespace vifault::metrics {

struct AssociationOptions {
  double max_dt_s = 0.01;  ///< largest accepted |t_est + offset - t_ref| [s] (evo's max_diff)
  double offset_s = 0.0;   ///< added to every estimate stamp before matching [s]
  /// vifault: estimate stamps are always matched into the reference. evo: when the estimate has
  /// more poses than the reference, the reference stamps are matched into the estimate instead
  /// (evo's associate_trajectories matches the shorter trajectory into the longer).
  Convention convention = Convention::vifault;
};

/// One matched pair: estimate pose est[est_index] with reference pose ref[ref_index].
struct MatchedPair {
  std::size_t est_index = 0;
  std::size_t ref_index = 0;
  bool finite = true;  ///< false when the estimate pose holds NaN/Inf (a diverged estimate)
};

struct Association {
  /// In estimate order (in reference order when evo's rule matched the reference into the
  /// estimate); finite and non-finite.
  std::vector<MatchedPair> pairs;
  std::size_t est_count = 0;
  std::size_t ref_count = 0;
  std::size_t matched = 0;    ///< pairs.size()
  std::size_t nonfinite = 0;  ///< matched pairs whose estimate pose is not finite
  /// Fraction of reference stamps that have a finite estimate within
  /// max(max_dt_s, half the median estimate period) (see docs/metrics.md).
  double coverage = 0.0;
};

/// Matches every estimate pose to the reference pose nearest in time (t_est + offset), kept if
/// the gap is at most max_dt_s. Not one-to-one (as evo). With Convention::evo and more estimate
/// than reference poses, every reference pose is matched to the nearest estimate pose instead.
/// Both inputs must have increasing stamps (as read_trajectory guarantees); throws InputError
/// otherwise or for bad options.
Association associate(const std::vector<StampedPose>& est, const std::vector<StampedPose>& ref,
                      const AssociationOptions& opts);

/// True if position and quaternion are all finite.
bool is_finite(const Pose& T);

}  // namespace vifault::metrics
