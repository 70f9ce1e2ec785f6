#pragma once
// What the parts of the campaign runner share: the sequence cache and leftover partial folders
// (campaign_cache.cpp). Child processes and the stop signal are app/process.hpp's.
// The scheduler is campaign.cpp, the campaign file campaign_spec.cpp, the result tables
// campaign_results.cpp.
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "vifault/app/campaign.hpp"
#include "vifault/app/process.hpp"

namespace vifault::app::campaign_internal {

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
