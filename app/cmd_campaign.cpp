// vifault campaign FILE --out DIR [--jobs N] [--shard i/N] [--cache DIR] [--force]
// vifault campaign merge --out DIR SHARD_DIR...
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "vifault/app/campaign.hpp"
#include "vifault/app/command.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

fs::path self_exe() { return fs::read_symlink("/proc/self/exe"); }

// More parallel runs than this is a typo, not a machine: each run is a process holding the
// sequence in memory.
constexpr int kMaxJobs = 4096;

fs::path default_cache() {
  if (const char* c = std::getenv("VIFAULT_CACHE")) return c;
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return fs::path(x) / "vifault";
  if (const char* h = std::getenv("HOME")) return fs::path(h) / ".cache" / "vifault";
  return fs::temp_directory_path() / "vifault-cache";
}

void print_summary(const fs::path& out) {
  const Json res = load_json_file(out / "results.json");
  std::printf("%-44s %12s %12s %12s %5s\n", "run", "ATE [m]", "RPE [m]", "ATE vs base", "div");
  for (const auto& r : res["runs"]) {
    auto num = [&](const char* k) {
      return r[k].is_number() ? r[k].get<double>() : std::nan("");
    };
    std::printf("%-44s %12.4g %12.4g %12.4g %5s\n", r["id"].get<std::string>().c_str(),
                num("ate_m"), num("rpe_m"), num("ate_vs_baseline_m"),
                r["diverged"].get<bool>() ? "yes" : "no");
  }
  std::printf("results: %s\n", (out / "results.csv").c_str());
}

}  // namespace

void add_campaign_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("campaign", "Run a whole fault study (simulate, baseline, faulted runs, metrics)");
  struct Args {
    std::string file, out, shard = "0/1", cache;
    int jobs = 0;
    bool force = false, no_frame_store = false, merge_force = false;
    std::string merge_out;
    std::vector<std::string> shards;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("file", a->file, "Campaign file (JSON), e.g. campaigns/paper_table1.json");
  cmd->add_option("--out", a->out, "Output folder (resumed if it holds an earlier run of the same campaign)");
  cmd->add_option("--jobs,-j", a->jobs, "Parallel runs (default: number of cores)")
      ->transform(integer_in(1, 4096));
  cmd->add_option("--shard", a->shard, "Run only shard i of N (i/N, 0-based), for clusters");
  cmd->add_option("--cache", a->cache, "Cache for simulated sequences (default $VIFAULT_CACHE or ~/.cache/vifault)");
  cmd->add_flag("--force", a->force, "Start over: delete earlier results in --out");
  cmd->add_flag("--no-frame-store", a->no_frame_store,
                "Image frontend: let every run decode the PNGs itself (default: decode them once "
                "into a frame store beside the cached sequence)");
  auto* merge = cmd->add_subcommand("merge", "Combine shard outputs into one campaign folder and score it");
  merge->add_option("--out", a->merge_out, "Merged campaign folder")->required();
  merge->add_option("shards", a->shards, "Shard output folders")->required();
  merge->add_flag("--force", a->merge_force,
                  "Replace an existing --out that is not a folder of this campaign");

  cmd->callback([merge, a, &action] {
    if (merge->parsed()) {
      action = [a] {
        std::vector<fs::path> shards(a->shards.begin(), a->shards.end());
        const fs::path out = merge_campaign(shards, a->merge_out, a->merge_force);
        print_summary(out);
        return 0;
      };
      return;
    }
    if (a->file.empty()) throw CLI::RequiredError("file");
    if (a->out.empty()) throw CLI::RequiredError("--out");
    action = [a] {
      // Every argument and input is checked before anything is written.
      CampaignOptions opt;
      std::tie(opt.shard_index, opt.shard_count) = parse_shard(a->shard);
      if (a->jobs < 0 || a->jobs > kMaxJobs)
        throw InputError("--jobs: " + std::to_string(a->jobs) + " must be 0 (one per core) to " +
                         std::to_string(kMaxJobs));
      const CampaignSpec spec = load_campaign(a->file);
      opt.out = a->out;
      opt.vifault_exe = self_exe();
      opt.cache_dir = a->cache.empty() ? default_cache() : fs::path(a->cache);
      opt.jobs = a->jobs > 0 ? a->jobs
                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
      opt.force = a->force;
      opt.frame_store = !a->no_frame_store;
      const int failed = run_campaign(spec, a->file, opt);
      if (failed > 0) {
        std::fprintf(stderr, "campaign: %d runs failed\n", failed);
        return 1;
      }
      if (opt.shard_count == 1) {
        collect_results(spec, opt.out);
        print_summary(opt.out);
      } else {
        std::fprintf(stderr, "campaign: shard %d/%d done; combine with `vifault campaign merge`\n",
                     opt.shard_index, opt.shard_count);
      }
      return 0;
    };
  });
}

}  // namespace vifault::app
