// vifault run: the VIO on a sequence (features tracked in its images, or simulated from its
// ground truth), optionally with a fault plan injected on the way.
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "vifault/app/command.hpp"
#include "vifault/app/estimator.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/error.hpp"

namespace vifault::app {

void add_run_command(CLI::App& app, Action& action) {
  struct Args {
    std::string in, out, vio, faults, frontend = "auto", init = "auto", frame_store, resilience;
    std::string estimator = kInternalEstimator;
    std::uint64_t seed = 1;
    bool eval = false, force = false, no_gyro_prior = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* c = app.add_subcommand("run", "Run the MSCKF VIO (or another estimator) on a sequence");
  c->add_option("--in", a->in, "EuRoC ASL sequence folder")->required();
  c->add_option("--out", a->out, "output folder")->required();
  c->add_option("--faults", a->faults, "fault plan JSON injected into the sensor streams");
  // The options of our filter only: refused with an external --estimator (not silently dropped).
  std::vector<CLI::Option*> internal_only;
  internal_only.push_back(
      c->add_option("--frontend", a->frontend,
                    "feature source: images (KLT tracker), simulated (tracks from ground truth) or "
                    "auto (images when the sequence has them; default)")
          ->check(CLI::IsMember({"auto", "images", "simulated"})));
  internal_only.push_back(
      c->add_option("--init", a->init,
                    "initialization: auto (rest detection at rest, the visual-inertial alignment "
                    "otherwise; default), static (rest only), dynamic (alignment only) or truth "
                    "(from the ground truth, to isolate a fault from the start)")
          ->check(CLI::IsMember({"static", "truth", "auto", "dynamic"})));
  internal_only.push_back(
      c->add_option("--vio", a->vio,
                    "JSON config {\"frontend\": {...}, \"msckf\": {...}, \"feature_sim\": {...}}"));
  internal_only.push_back(c->add_option("--seed", a->seed, "seed of the simulated feature tracks")
                              ->transform(unsigned_in()));
  internal_only.push_back(
      c->add_flag("--no-gyro-prior", a->no_gyro_prior,
                  "images: do not predict the KLT tracks with the gyro-integrated rotation"));
  internal_only.push_back(
      c->add_option("--frame-store", a->frame_store,
                    "decoded images of --in (written by `vifault campaign`) instead of its PNGs; "
                    "the same pixels, read without decoding"));
  c->add_option("--estimator", a->estimator,
                "estimator: 'internal' (our MSCKF in process, the default), a shipped one by "
                "name (estimators/NAME.json) or an estimator file (docs/estimators.md); an "
                "external one gets the faulted sequence as a EuRoC folder, and --frontend, "
                "--init, --vio, --seed, --frame-store, --no-gyro-prior and --resilience are "
                "refused with it");
  internal_only.push_back(
      c->add_option("--resilience", a->resilience,
                    "fault mitigation of our filter: on or off (default: the --vio config's "
                    "msckf.resilience.mitigation, off); the fault monitors run either way")
          ->check(CLI::IsMember({"on", "off"})));
  c->add_flag("--eval", a->eval, "score against the ground truth, write metrics.json");
  c->add_flag("--force", a->force, "replace an existing output folder");
  c->callback([a, internal_only, &action] {
    std::vector<std::string> given;
    for (const CLI::Option* o : internal_only)
      if (o->count() > 0) given.push_back(o->get_name());
    action = [a, given] {
      const EstimatorSpec est = load_estimator(a->estimator);
      if (!est.internal && !given.empty())
        throw InputError(given.front() +
                         ": applies to the internal estimator only, not to "
                         "--estimator " +
                         a->estimator);
      // --eval scores against the sequence's ground truth and --init truth starts from it:
      // refused before anything runs.
      if (a->eval) require_groundtruth(a->in, "--eval");
      if (est.internal && a->init == "truth") require_groundtruth(a->in, "--init truth");
      if (!est.internal) {
        ExternalRunOptions eo;
        eo.faults = a->faults;
        eo.eval = a->eval;
        eo.force = a->force;
        return run_external_command(a->in, a->out, est, eo);
      }
      // One core: timings are per core and the outputs do not depend on OpenCV's threads.
      cv::setNumThreads(0);
      RunOptions o;
      o.frontend = parse_frontend_mode(a->frontend, "--frontend");
      o.init = parse_init_mode(a->init, "--init");
      o.seed = a->seed;
      o.eval = a->eval;
      o.gyro_prior = !a->no_gyro_prior;
      o.faults = a->faults;
      o.frame_store = a->frame_store;
      o.resilience = a->resilience;
      return run_command(a->in, a->out, a->vio, o, a->force);
    };
  });
}

}  // namespace vifault::app
