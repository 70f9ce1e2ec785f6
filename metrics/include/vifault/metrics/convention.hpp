#pragma once
// The two rule sets the metrics can follow where vifault and evo choose differently
// (docs/metrics.md, "Matching evo").
#include <string>

namespace vifault::metrics {

enum class Convention {
  /// The default. Association always matches estimate stamps into the reference; RPE is taken
  /// on the unaligned estimate; a metre delta walks the reference path, starting at pose 0.
  vifault,
  /// evo v1.36 (evo_ape / evo_rpe): the shorter trajectory's stamps are matched into the
  /// longer; RPE is taken on the estimate after the first alignment (scale included, as
  /// `evo_rpe -as`); a metre delta walks that estimate's path with evo's filter_pairs_by_path.
  evo,
};

/// "vifault" | "evo".
std::string to_string(Convention c);
/// Inverse of to_string; throws InputError naming `where` otherwise.
Convention parse_convention(const std::string& s, const std::string& where);

}  // namespace vifault::metrics
