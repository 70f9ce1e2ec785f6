#pragma once
// Fault campaigns: one file describes a whole study (the sequence, the fault families and their
// runs, seeds for stochastic faults, metric settings). The runner simulates the sequence once
// (cached by content hash), runs the fault-free baseline and every faulted run as separate
// `vifault run` processes in parallel, scores each against truth (in the run) and against the
// baseline, and writes results.csv / results.json. Runs are resumable and shardable.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "vifault/app/estimator.hpp"
#include "vifault/core/config.hpp"

namespace vifault::app {

/// One run of a campaign: a fault plan applied to the campaign's sequence.
struct CampaignRun {
  /// Unique: "[<estimator>/][resilience-<off|on>/]<family>/<label>[-s<seed>]" (the prefixes
  /// only with the keys `estimators` and `resilience`).
  std::string id;
  std::string family;      ///< "baseline" for the fault-free run
  std::string label;       ///< e.g. "start 5 s"
  Json params;             ///< the parameters that vary within the family (for tables)
  Json plan;               ///< the fault plan ({"seed": .., "faults": [...]}); empty faults for baseline
  std::uint64_t seed = 0;  ///< repeat seed (stochastic faults), 0 when not repeated
  std::size_t estimator = 0;  ///< index into CampaignSpec::estimators
  /// "off" / "on", passed to the run as --resilience; empty: the run's default (no key).
  std::string resilience;
  /// The family's own initialization (its key `init`, internal estimator only); empty: the
  /// campaign's. Such runs are scored against a baseline started the same way
  /// ("baseline-init-<mode>").
  std::string init;
};

struct CampaignSpec {
  std::string name;
  std::string description;
  Json sequence;             ///< {"path": ...} or {"simulate": {...simulate config...}}
  FrontendMode frontend = FrontendMode::kImages;  ///< images | simulated
  std::string init = "static";      ///< static | truth | auto | dynamic (vifault run --init)
  Json vio;                  ///< optional VIO config passed as --vio
  Json metrics;              ///< {"align": "se3", "rpe_delta": "1s", ...}
  std::vector<std::uint64_t> seeds{1};  ///< repeats of stochastic runs
  Json choices;              ///< documented choices the paper leaves open (copied to results)
  Json paper;                ///< optional path or object with the paper's numbers
  /// Every fault plan runs on every estimator (key `estimators`: names or files; default our
  /// MSCKF in process, "internal"); each is scored against its own fault-free baseline.
  std::vector<EstimatorSpec> estimators;
  bool estimators_given = false;  ///< the key was given: run ids start with the estimator name
  /// Key `resilience`: every run, the baseline included, runs once per value ("off", "on": the
  /// fault mitigation of our MSCKF, `vifault run --resilience`), each scored against the baseline
  /// of its value; run ids then carry "resilience-<value>/" after the estimator's name. Empty
  /// without the key: one pass with the run's default, ids and outputs as before. The internal
  /// estimator only: the key with an external estimator is refused.
  std::vector<std::string> resilience;
  /// Per estimator and resilience value: baseline first (then one baseline per family
  /// initialization other than `init`), then every family run in file order.
  std::vector<CampaignRun> runs;
  /// Some family sets its own `init`: the result tables get the column `init`.
  bool family_init = false;
};

/// Parses and validates a campaign (strict: unknown keys are errors naming `source` and the
/// key). Relative sequence paths, trajectory files and estimator files are resolved against
/// `base_dir`.
CampaignSpec parse_campaign(const Json& j, const std::string& source,
                            const std::filesystem::path& base_dir);
/// parse_campaign of a campaign file, relative paths resolved against its folder.
CampaignSpec load_campaign(const std::filesystem::path& file);

struct CampaignOptions {
  std::filesystem::path out;
  std::filesystem::path vifault_exe;  ///< path of the vifault binary to spawn
  std::filesystem::path cache_dir;    ///< where simulated sequences are cached
  int jobs = 1;
  int shard_index = 0;
  int shard_count = 1;
  bool force = false;
  bool quiet = false;
  /// Image frontend: decode the sequence's PNGs once into a frame store (core/frame_store.hpp)
  /// that every run reads instead (next to a cached sequence, else OUT/frames.store).
  bool frame_store = true;
};

/// Runs (or resumes) a campaign. Returns the number of runs that failed.
int run_campaign(const CampaignSpec& spec, const std::filesystem::path& campaign_file,
                 const CampaignOptions& opt);

/// Scores every complete run against the baseline and writes results.csv / results.json.
/// Throws InputError when runs are missing (names them).
void collect_results(const CampaignSpec& spec, const std::filesystem::path& out);

/// Refuses (InputError naming the folder) an existing `out` that `vifault campaign` must not
/// write into without --force: a file, a folder holding another campaign (its campaign.json is
/// not `campaign_file` byte for byte), or a folder without campaign.json that holds anything a
/// campaign does not write (`cache_dir` may lie inside it). Absent, empty and same-campaign
/// folders pass (the last is resumed).
void check_campaign_output(const std::filesystem::path& out,
                           const std::filesystem::path& campaign_file,
                           const std::filesystem::path& cache_dir);

/// `vifault campaign merge`: gathers the complete runs of the shard folders (all of the same
/// campaign: their campaign.json byte for byte the same, else InputError naming both files) into
/// `out` and scores them (collect_results). A new `out` is built in a temporary sibling folder
/// and renamed into place at the end, so a failed merge leaves nothing; an existing `out` of the
/// same campaign (e.g. one of the shards) gets the missing runs, each renamed into place, and
/// new tables. Any other existing `out` is refused unless `force` (then replaced). Returns `out`.
std::filesystem::path merge_campaign(const std::vector<std::filesystem::path>& shards,
                                     const std::filesystem::path& out, bool force);

/// The most shards a campaign may be split into.
inline constexpr int kMaxShards = 1000000;
/// Parses "I/N" strictly (decimal integers, 0 <= I < N <= kMaxShards); InputError naming
/// --shard otherwise.
std::pair<int, int> parse_shard(const std::string& s);

/// The id of the fault-free run a run is scored against: the baseline of its estimator and its
/// resilience value ("baseline", "<estimator>/baseline" when the campaign names its estimators,
/// "[<estimator>/]resilience-<value>/baseline" with the key `resilience`).
std::string baseline_id(const CampaignSpec& spec, const CampaignRun& run);
/// The start a run of the internal estimator uses (`vifault run --init`): its family's, else the
/// campaign's.
std::string run_init(const CampaignSpec& spec, const CampaignRun& run);

/// Folder name of a run inside DIR/runs/.
std::string run_dir_name(const CampaignRun& r);

}  // namespace vifault::app
