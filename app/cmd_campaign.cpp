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
    bool force = false, no_frame_store = false;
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

  cmd->callback([merge, a, &action] {
    if (merge->parsed()) {
      action = [a] {
        const fs::path out = a->merge_out;
        fs::create_directories(out / "runs");
        fs::create_directories(out / "logs");
        fs::path campaign_file;
        for (const auto& s : a->shards) {
          const fs::path sd = s;
          if (!fs::exists(sd / "campaign.json"))
            throw InputError(sd.string() + ": not a campaign output folder (no campaign.json)");
          if (campaign_file.empty()) campaign_file = sd / "campaign.json";
          if (read_text_file(sd / "campaign.json") != read_text_file(campaign_file))
            throw InputError(sd.string() + ": holds a different campaign than " + campaign_file.string());
          if (fs::equivalent(sd, out)) continue;
          for (const auto& e : fs::directory_iterator(sd / "runs")) {
            const fs::path dst = out / "runs" / e.path().filename();
            if (e.path().filename().string().front() == '.' || fs::exists(dst)) continue;
            if (!fs::exists(e.path() / "metrics.json")) continue;
            fs::copy(e.path(), dst, fs::copy_options::recursive);
          }
          for (const auto& e : fs::directory_iterator(sd / "logs")) {
            const fs::path dst = out / "logs" / e.path().filename();
            if (!fs::exists(dst)) fs::copy(e.path(), dst);
          }
          for (const char* f : {"sequence.txt"})
            if (fs::exists(sd / f) && !fs::exists(out / f)) fs::copy(sd / f, out / f);
        }
        if (!fs::exists(out / "campaign.json")) fs::copy(campaign_file, out / "campaign.json");
        const CampaignSpec spec = load_campaign(out / "campaign.json");
        collect_results(spec, out, self_exe());
        print_summary(out);
        return 0;
      };
      return;
    }
    if (a->file.empty()) throw CLI::RequiredError("file");
    if (a->out.empty()) throw CLI::RequiredError("--out");
    action = [a] {
      const CampaignSpec spec = load_campaign(a->file);
      CampaignOptions opt;
      opt.out = a->out;
      opt.vifault_exe = self_exe();
      opt.cache_dir = a->cache.empty() ? default_cache() : fs::path(a->cache);
      opt.jobs = a->jobs > 0 ? a->jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
      std::tie(opt.shard_index, opt.shard_count) = parse_shard(a->shard);
      opt.force = a->force;
      opt.frame_store = !a->no_frame_store;
      if (fs::exists(opt.out / "campaign.json") && !a->force &&
          read_text_file(opt.out / "campaign.json") != read_text_file(a->file))
        throw InputError(opt.out.string() +
                         ": holds a different campaign; use another --out or --force");
      if (a->force) fs::remove_all(opt.out);
      const int failed = run_campaign(spec, a->file, opt);
      if (failed > 0) {
        std::fprintf(stderr, "campaign: %d runs failed\n", failed);
        return 1;
      }
      if (opt.shard_count == 1) {
        collect_results(spec, opt.out, opt.vifault_exe);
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
