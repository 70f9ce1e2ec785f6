#pragma once
// What the parts of the campaign runner share: child processes and the stop signal
// (campaign_process.cpp), the sequence cache and leftover partial folders (campaign_cache.cpp).
// The scheduler is campaign.cpp, the campaign file campaign_spec.cpp, the result tables
// campaign_results.cpp.
#include <sys/types.h>

#include <csignal>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "vifault/app/campaign.hpp"

namespace vifault::app::campaign_internal {

/// Seconds on the steady clock.
double now_s();

/// Runs a command with stdout+stderr into `log` and stdin from /dev/null; returns the pid.
/// RuntimeFailure if it cannot be started.
pid_t spawn(const std::vector<std::string>& args, const std::filesystem::path& log);
/// spawn() and wait: the exit status, 128 + the signal that killed it, -1 if waiting failed.
/// A stop signal received meanwhile is passed on to the child (SIGTERM).
int run_and_wait(const std::vector<std::string>& args, const std::filesystem::path& log);

/// While it lives, SIGINT and SIGTERM only record the signal (stop_signal()); the previous
/// handlers are restored when it goes.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};
/// The SIGINT or SIGTERM received (0 if none) since the last clear_stop_signal().
int stop_signal();
void clear_stop_signal();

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
