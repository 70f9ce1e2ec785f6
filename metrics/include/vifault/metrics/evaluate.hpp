#pragma once
// One call that scores an estimated trajectory against a reference: association, alignment(s),
// ATE, RPE, error growth, fault windows and divergence. Layout of to_json in docs/metrics.md.
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/metrics/alignment.hpp"
#include "vifault/metrics/association.hpp"
#include "vifault/metrics/detection.hpp"
#include "vifault/metrics/errors.hpp"
#include "vifault/metrics/fault_windows.hpp"
#include "vifault/metrics/stats.hpp"

namespace vifault::metrics {

/// Bounds of the evaluation's numbers, so that every time converts to int64 nanoseconds and
/// a shifted stamp stays in range: a duration or tolerance [s] (max_dt_s, growth_window_s,
/// fault.*_s, an RPE delta) at most ~31.7 years, an offset [s] within +-4e9 s (a Unix epoch
/// up to the year 2096 each way; int64 ns end at 9.2e9 s), a distance [m] at most 1e9 m.
inline constexpr double kMaxDurationS = 1e9;
inline constexpr double kMaxOffsetS = 4e9;
inline constexpr double kMaxDistanceM = 1e9;

/// Which matched poses the alignment is fitted on (all poses are scored).
struct AlignFit {
  enum class Mode { kAll, kFirstN, kWindow };
  Mode mode = Mode::kAll;    ///< JSON "all" | "first_n" | "window"
  int first_n = 0;           ///< mode first_n: the first N finite matched poses
  double t0_s = 0.0;         ///< mode window: [t0, t1] in seconds after the first reference stamp
  double t1_s = 0.0;
};

/// "all", "first_n", "window".
const char* to_string(AlignFit::Mode m);

struct EvalOptions {
  double max_dt_s = 0.01;                 ///< association tolerance [s]
  double offset_s = 0.0;                  ///< added to estimate stamps [s]
  std::vector<std::string> align = {"se3"};  ///< methods; the first drives growth/fault windows
  AlignFit align_fit;
  std::vector<std::string> rpe_deltas = {"1f", "1s"};
  bool rpe_all_pairs = false;
  double growth_window_s = 2.0;           ///< sliding regression window [s]
  double divergence_threshold_m = 10.0;   ///< translation error that counts as divergence [m]
  FaultWindowOptions fault;               ///< its divergence threshold is set from the above
  std::vector<FaultWindow> fault_windows;  ///< explicit windows (API; merged with a log's)
  /// "vifault" (default) | "evo": see Convention. Under "evo" the RPE is taken on the estimate
  /// aligned by align[0], as `evo_rpe` with the matching alignment flag.
  std::string convention = "vifault";
  /// Scoring of a detections.csv against the fault log (used only when one is given).
  DetectionScoreOptions detection;

  /// Lists every problem (empty when valid).
  std::vector<std::string> validate() const;
};

/// Throws InputError with all problems of validate(), prefixed by `source` (the error of
/// parse_eval_options), for options built in code.
void require_valid(const EvalOptions& o, const std::string& source);

/// Strict parsing: unknown keys are errors. Keys as the member names; "align_fit" and "fault"
/// are objects; "fault_windows" is a list of {"id", "type", "t0_ns", "t1_ns"}.
EvalOptions parse_eval_options(const Json& j, const std::string& source);
/// "convention" is written only when it is not the default, so that default outputs keep the
/// layout they always had; so is "detection", only when it differs from the defaults.
Json to_json(const EvalOptions& o);

struct AteResult {
  Alignment alignment;
  PoseErrors errors;  ///< per matched pose (NaN for non-finite estimates)
  Stats translation_m;
  Stats rotation_deg;
};

struct RpeResult {
  RpeDelta delta;
  bool all_pairs = false;
  /// The alignment applied to the estimate before the RPE: none under the vifault convention,
  /// options.align[0] under evo's.
  AlignMethod alignment = AlignMethod::none;
  std::size_t pairs = 0;
  Stats translation_m;
  Stats rotation_deg;
};

struct Divergence {
  bool diverged = false;
  std::size_t nonfinite_poses = 0;
  double first_nonfinite_t_s = 0.0;  ///< NaN if none
  double threshold_m = 10.0;
  double max_translation_error_m = 0.0;
  double first_exceed_t_s = 0.0;  ///< first time the error passed the threshold; NaN if never
};

struct Evaluation {
  EvalOptions options;
  Association association;
  TimeNs t_ref0_ns = 0;           ///< first reference stamp: origin of every *_t_s value
  std::vector<TimeNs> t_ns;       ///< reference stamp of each matched pair
  std::vector<AteResult> ate;     ///< one per options.align, same order
  std::vector<RpeResult> rpe;     ///< one per options.rpe_deltas, same order
  Growth growth;                  ///< of ate[0] translation error
  std::vector<FaultWindowResult> fault_windows;
  Divergence divergence;
};

/// Scores `est` against `ref`. Throws InputError for invalid options, empty inputs, no matched
/// pose, or too few poses to fit an alignment.
Evaluation evaluate(const std::vector<StampedPose>& est, const std::vector<StampedPose>& ref,
                    const EvalOptions& opts);

/// Stable layout (docs/metrics.md): schema, options, association, ate.<method>, rpe.<delta>,
/// growth, fault_windows[], divergence. NaN values are written as null. Under the evo
/// convention each rpe.<delta> also names its "alignment".
Json to_json(const Evaluation& ev);

/// Per-pose error series: "t_ns,t_s,finite,<method>_translation_m,<method>_rotation_deg,...".
std::string error_series_csv(const Evaluation& ev);

}  // namespace vifault::metrics
