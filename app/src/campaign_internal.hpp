#pragma once
// What the parts of the campaign runner share: the sequence cache and leftover partial folders
// (campaign_cache.cpp). Child processes and the stop signal are app/process.hpp's.
// The scheduler is campaign.cpp, the campaign file campaign_spec.cpp, the result tables
// campaign_results.cpp.
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "vifault/app/campaign.hpp"
#include "vifault/app/process.hpp"

namespace vifault::app::campaign_internal {

/// Key `random` of a campaign: `count` plans drawn from `seed`, each one fault of `types`
/// (default every type with draw ranges) and, with max_faults 2, half of them a second fault
/// of another type starting within the first one's window; start times in [t0_s, t1_s].
struct RandomStudy {
  int count = 0;
  std::uint64_t seed = 1;
  int max_faults = 2;
  std::vector<std::string> types;
  double t0_s = 0.0, t1_s = 0.0;
};
/// One drawn plan: its run label ("plan-0001"), the fault plan, and its row of drawn values
/// ({"faults": [{"type", "start_s", "duration_s", <severity keys>}, ...]}).
struct RandomPlan {
  std::string label;
  Json plan;
  Json params;
};
/// The duration of a simulated sequence whose config gives none (sim::SimulateConfig's
/// default, held equal to it by a test; the campaign parser does not link the simulator).
inline constexpr double kDefaultSimulateDurationS = 60.0;
/// Strict; `default_t1_s` ends the default span [2, default_t1_s] (NaN: span_s is required).
RandomStudy parse_random_study(const Json& j, const std::string& src, double default_t1_s);
/// The plans of the study, the same for the same key byte for byte.
std::vector<RandomPlan> draw_random_plans(const RandomStudy& s);
/// The fault types with draw ranges (every fault type but imu_bias_step and imu_time_offset).
std::vector<std::string> random_fault_types();

/// Removes temporary folders left by an interrupted run (AtomicOutputDir's ".<name>.partial*"),
/// only for the given folder names (other shards may be writing theirs right now).
void remove_partials(const std::filesystem::path& dir, const std::set<std::string>& names);

/// True when `p` is `dir` or lies inside it (links resolved).
bool lies_within(const std::filesystem::path& p, const std::filesystem::path& dir);

/// InputError unless `p` is a EuRoC ASL folder (holds mav0/).
void check_sequence_folder(const std::filesystem::path& p);
/// Resolves the campaign's sequence: an existing folder, or a simulated one cached by the hash
/// of its effective simulate config (and this binary's version).
std::filesystem::path prepare_sequence(const CampaignSpec& spec, const CampaignOptions& opt);
/// The decoded images every run of an image campaign reads (built once; shards wait on a
/// lock); empty for a sequence without images.
std::filesystem::path prepare_frame_store(const std::filesystem::path& seq_dir,
                                          const CampaignOptions& opt);

}  // namespace vifault::app::campaign_internal
