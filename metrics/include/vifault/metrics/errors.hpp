#pragma once
// Absolute and relative pose errors on matched pose lists, and error growth over time.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "vifault/core/lie.hpp"
#include "vifault/core/time.hpp"
#include "vifault/metrics/convention.hpp"

namespace vifault::metrics {

/// Per-pose absolute errors after alignment: translation |p_ref - p_est| [m] and rotation
/// angle of R_ref^T R_est [deg].
struct PoseErrors {
  std::vector<double> translation_m;
  std::vector<double> rotation_deg;
};

/// est[i] and ref[i] are matched poses; est must already be aligned.
PoseErrors absolute_errors(const std::vector<Pose>& est, const std::vector<Pose>& ref);

enum class DeltaUnit { frames, seconds, metres };

/// An RPE step: "1f" (frames), "0.5s" (seconds), "1m" (metres travelled along the reference).
struct RpeDelta {
  double value = 1.0;
  DeltaUnit unit = DeltaUnit::frames;
  std::string label;  ///< canonical text, used as the JSON key ("1f", "0.5s", "2m")
};

/// Parses "<positive number><f|s|m>" ("1f", "0.5s", "2m"; frames must be a whole number);
/// throws InputError naming `where` and the valid forms.
RpeDelta parse_rpe_delta(const std::string& text, const std::string& where);

/// Index pairs (i, j), i < j, into matched pose lists with stamps t_ns; `p_path` are the
/// positions whose path a metre delta walks (evaluate passes the reference positions, or the
/// aligned estimate's under Convention::evo). Consecutive (all_pairs = false) pairs do not
/// overlap: each pair starts where the previous one ended, as evo. Metre deltas: vifault's walk
/// starts its first pair at pose 0; Convention::evo follows evo's filter_pairs_by_path (the first
/// pair starts at the first pose where the walked path reaches delta; all pairs: the first j
/// minimising |(d_j - d_i) - delta|). Frames and seconds do not depend on the convention. See
/// docs/metrics.md for the rules of each unit.
std::vector<std::pair<std::size_t, std::size_t>> select_rpe_pairs(
    const std::vector<TimeNs>& t_ns, const std::vector<Vec3>& p_path, const RpeDelta& delta,
    bool all_pairs, Convention convention = Convention::vifault);

/// E_ij = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j), Q reference, P estimate: translation |E.p| [m] and
/// rotation angle [deg], one entry per pair.
PoseErrors relative_errors(const std::vector<Pose>& est, const std::vector<Pose>& ref,
                           const std::vector<std::pair<std::size_t, std::size_t>>& pairs);

/// Growth of an error series e(t): slope of the least-squares line through the samples in the
/// centred window [t - W/2, t + W/2], at every sample whose window lies inside the series and
/// holds >= 3 samples.
struct Growth {
  double window_s = 0.0;
  std::vector<double> t_s;            ///< window centres [s]
  std::vector<double> rate_m_per_s;   ///< slope at each centre [m/s]
  double rate_mean_m_per_s = 0.0;     ///< NaN when no window fits
  double rate_peak_m_per_s = 0.0;     ///< largest slope; NaN when no window fits
  double rate_peak_t_s = 0.0;         ///< where the peak is [s]
  double final_error_m = 0.0;         ///< error at the last sample
  double final_t_s = 0.0;
};

/// t_s increasing; non-finite e values are skipped.
Growth error_growth(const std::vector<double>& t_s, const std::vector<double>& e, double window_s);

}  // namespace vifault::metrics
