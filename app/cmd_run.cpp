// vifault run: the VIO on a sequence (feature tracks simulated from its ground truth).
#include <memory>
#include <string>

#include "vifault/app/command.hpp"
#include "vifault/app/run_pipeline.hpp"

namespace vifault::app {

void add_run_command(CLI::App& app, Action& action) {
  struct Args {
    std::string in, out, vio, frontend = "simulated", init = "truth";
    std::uint64_t seed = 1;
    bool eval = false, force = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand("run", "Run the MSCKF VIO on a sequence");
  c->add_option("--in", a->in, "EuRoC ASL sequence folder")->required();
  c->add_option("--out", a->out, "output folder")->required();
  c->add_option("--frontend", a->frontend, "feature source: simulated (tracks from ground truth)")
      ->check(CLI::IsMember({"simulated"}));
  c->add_option("--init", a->init, "initialization: static (rest detection) or truth")
      ->check(CLI::IsMember({"static", "truth"}));
  c->add_option("--vio", a->vio, "JSON config {\"msckf\": {...}, \"feature_sim\": {...}}");
  c->add_option("--seed", a->seed, "seed of the simulated feature tracks");
  c->add_flag("--eval", a->eval, "score against the ground truth, write metrics.json");
  c->add_flag("--force", a->force, "replace an existing output folder");
  c->callback([a, &action] {
    action = [a] {
      RunOptions o;
      o.frontend = a->frontend;
      o.init = a->init == "static" ? InitMode::kStatic : InitMode::kTruth;
      o.seed = a->seed;
      o.eval = a->eval;
      return run_command(a->in, a->out, a->vio, o, a->force);
    };
  });
}

}  // namespace vifault::app
