// The campaign scheduler: the runs of this shard, `--jobs` child processes at a time.
#include "vifault/app/campaign.hpp"

#include <signal.h>
#include <sys/wait.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <map>
#include <set>

#include "campaign_internal.hpp"
#include "vifault/app/command.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

using namespace campaign_internal;

namespace {

/// Seconds on the steady clock.
double now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

/// The inputs are checked before anything is written or removed: a sequence folder, then the
/// output folder (--force starts over; without it only an absent, empty or same-campaign
/// folder is written into).
void prepare_output(const CampaignSpec& spec, const fs::path& campaign_file,
                    const CampaignOptions& opt) {
  std::error_code ec;
  if (spec.sequence.contains("path"))
    check_sequence_folder(spec.sequence["path"].get<std::string>());
  else if (fs::exists(opt.cache_dir, ec) && !fs::is_directory(opt.cache_dir, ec))
    throw InputError(opt.cache_dir.string() + ": the sequence cache (--cache) is not a folder");
  if (!opt.force) {
    check_campaign_output(opt.out, campaign_file, opt.cache_dir);
    return;
  }
  // Starting over must not delete an input.
  std::vector<fs::path> inputs{campaign_file};
  if (spec.sequence.contains("path")) inputs.emplace_back(spec.sequence["path"].get<std::string>());
  for (const auto& e : spec.estimators)
    if (!e.file.empty()) inputs.push_back(e.file);
  for (const fs::path& p : inputs)
    if (fs::exists(opt.out, ec) && lies_within(p, opt.out))
      throw InputError(opt.out.string() + ": holds " + p.string() +
                       ", which --force would delete; use another --out");
  fs::remove_all(opt.out);
}

/// This shard's runs without metrics yet; `mine` gets the folder names of all its runs.
std::vector<const CampaignRun*> runs_to_do(const CampaignSpec& spec, const CampaignOptions& opt,
                                           std::set<std::string>& mine, std::size_t& skipped) {
  std::vector<const CampaignRun*> todo;
  for (std::size_t i = 0; i < spec.runs.size(); ++i) {
    if (static_cast<int>(i % static_cast<std::size_t>(opt.shard_count)) != opt.shard_index)
      continue;
    const CampaignRun& r = spec.runs[i];
    mine.insert(run_dir_name(r));
    if (fs::exists(opt.out / "runs" / run_dir_name(r) / "metrics.json")) {
      ++skipped;
      continue;
    }
    todo.push_back(&r);
  }
  return todo;
}

/// The `vifault run` command line of one run (its plan written to plans/).
std::vector<std::string> run_arguments(const CampaignSpec& spec, const CampaignRun& r,
                                       const CampaignOptions& opt, const fs::path& seq,
                                       const fs::path& frames) {
  const std::string name = run_dir_name(r);
  const fs::path plan = opt.out / "plans" / (name + ".json");
  write_text_file(plan, r.plan.dump(2) + "\n");
  const EstimatorSpec& est = spec.estimators[r.estimator];
  std::vector<std::string> args = {opt.vifault_exe.string(), "run",
                                   "--in", seq.string(),
                                   "--out", (opt.out / "runs" / name).string(),
                                   "--eval", "--force"};
  const auto add = [&args](const std::string& key, const std::string& value) {
    args.push_back(key);
    args.push_back(value);
  };
  if (est.internal) {
    add("--frontend", to_string(spec.frontend));
    add("--init", run_init(spec, r));
    if (!frames.empty()) add("--frame-store", frames.string());
    if (!spec.vio.is_null()) {
      const fs::path vio = opt.out / "plans" / "vio.json";
      if (!fs::exists(vio)) write_text_file(vio, spec.vio.dump(2) + "\n");
      add("--vio", vio.string());
    }
    if (!r.resilience.empty()) add("--resilience", r.resilience);
  } else {
    add("--estimator", est.file.string());
  }
  if (!r.plan["faults"].empty()) add("--faults", plan.string());
  return args;
}

/// Runs `todo`, `opt.jobs` child processes at a time, until done or a stop signal; records
/// each complete run's wall time in `timing`. Returns the number of failed runs.
int run_children(const CampaignSpec& spec, const std::vector<const CampaignRun*>& todo,
                 const CampaignOptions& opt, const fs::path& seq, const fs::path& frames,
                 Json& timing) {
  Progress progress("campaign " + spec.name, todo.size());
  std::map<pid_t, std::pair<const CampaignRun*, double>> running;
  std::size_t next = 0, done = 0;
  int failed = 0;
  while ((next < todo.size() || !running.empty())) {
    while (!stop_signal() && next < todo.size() && static_cast<int>(running.size()) < opt.jobs) {
      const CampaignRun& r = *todo[next++];
      const pid_t pid = spawn_child({run_arguments(spec, r, opt, seq, frames),
                                     opt.out / "logs" / (run_dir_name(r) + ".log"), true});
      running[pid] = {&r, now_s()};
    }
    if (stop_signal()) {
      for (const auto& [pid, rr] : running) kill(pid, SIGTERM);
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const CampaignRun& r = *it->second.first;
    const double dt = now_s() - it->second.second;
    running.erase(it);
    const int rc = exit_code(status);
    // The estimator failed, but the run is complete, with its status in metrics.json.
    const bool ok = (rc == 0 || rc == kExitEstimatorFailed) &&
                    fs::exists(opt.out / "runs" / run_dir_name(r) / "metrics.json");
    if (!ok && !stop_signal()) {
      ++failed;
      std::fprintf(stderr, "\ncampaign: run %s failed (exit %d), see %s\n", r.id.c_str(), rc,
                   (opt.out / "logs" / (run_dir_name(r) + ".log")).c_str());
    }
    if (ok) timing[r.id] = dt;
    ++done;
    progress.update(done);
  }
  if (!stop_signal()) progress.finish();
  return failed;
}

}  // namespace

int run_campaign(const CampaignSpec& spec, const fs::path& campaign_file, const CampaignOptions& opt) {
  prepare_output(spec, campaign_file, opt);
  const fs::path seq = prepare_sequence(spec, opt);
  fs::create_directories(opt.out / "runs");
  fs::create_directories(opt.out / "plans");
  fs::create_directories(opt.out / "logs");
  write_text_file(opt.out / "campaign.json", read_text_file(campaign_file));
  write_text_file(opt.out / "sequence.txt", fs::absolute(seq).string() + "\n");
  const fs::path frames =
      opt.frame_store && spec.frontend == FrontendMode::kImages ? prepare_frame_store(seq, opt) : fs::path();

  std::set<std::string> mine;
  std::size_t skipped = 0;
  const std::vector<const CampaignRun*> todo = runs_to_do(spec, opt, mine, skipped);
  remove_partials(opt.out / "runs", mine);
  if (!opt.quiet)
    std::fprintf(stderr, "campaign %s: %zu runs to do, %zu already complete, %d jobs\n",
                 spec.name.c_str(), todo.size(), skipped, opt.jobs);

  const StopSignals sigs;
  const fs::path timing_file =
      opt.out / "logs" / ("timing-shard" + std::to_string(opt.shard_index) + ".json");
  Json timing = fs::exists(timing_file) ? load_json_file(timing_file) : Json::object();
  const int failed = run_children(spec, todo, opt, seq, frames, timing);
  write_text_file(timing_file, timing.dump(2) + "\n");
  remove_partials(opt.out / "runs", mine);
  if (stop_signal()) {
    const int sig = stop_signal();
    clear_stop_signal();
    throw RuntimeFailure("campaign interrupted by signal " + std::to_string(sig) +
                         "; complete runs are kept, rerun the same command to resume");
  }
  return failed;
}

}  // namespace vifault::app
