// vifault simulate [--config FILE] [--rig DIR] [--trajectory xr_walk|FILE] [--duration S] [--seed N]
//                  [--no-images] [--depth] [--force] --out DIR
#include <cmath>
#include <cstdio>
#include <memory>

#include "vifault/app/command.hpp"
#include "vifault/app/version.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/sim/simulate.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

/// RENDERER HOOK, defined in app/src/simulate_images.cpp: the image callback for a simulated
/// sequence, or an empty one (no images) when want_images is false or no renderer is there yet.
sim::ImageCallback simulate_image_source(const sim::SimulateConfig& cfg, const Sequence& seq,
                                         bool want_images);

void add_simulate_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "simulate",
      "Simulate a EuRoC ASL sequence (IMU, camera timestamps, exact ground truth) for a headset "
      "moving through the room");
  struct Args {
    std::string config, rig, trajectory, out;
    double duration_s = 0.0;
    unsigned long long seed = 0;
    bool seed_set = false, duration_set = false, no_images = false, depth = false, force = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--config", a->config, "Simulate config (JSON); default: built in (60 s, EuRoC rig)");
  cmd->add_option("--rig", a->rig,
                  "Kalibr rig folder (camchain-imucam.yaml, imu.yaml), e.g. rigs/xr_headset; "
                  "overrides the config's 'rig'");
  cmd->add_option("--trajectory", a->trajectory,
                  "xr_walk, circle, static, or a TUM / EuRoC ground-truth file to replay");
  auto* duration_opt =
      cmd->add_option("--duration", a->duration_s, "Duration [s] (overrides the config)")
          ->transform(real_in(sim::kMinDurationS, sim::kMaxDurationS));
  auto* seed_opt =
      cmd->add_option("--seed", a->seed, "Master seed of the sensor noise (overrides the config)")
          ->transform(unsigned_in());
  cmd->add_flag("--no-images", a->no_images, "Write no images (IMU, timestamps and ground truth only)");
  cmd->add_flag("--depth", a->depth,
                "Also write 16-bit depth PNGs [mm] into mav0/depth0/ and mav0/depth1/ (render.depth)");
  cmd->add_flag("--force", a->force, "Replace an existing output folder");
  cmd->add_option("--out", a->out, "Output folder (EuRoC ASL: DIR/mav0/..., DIR/vifault.json)")
      ->required();

  cmd->callback([a, seed_opt, duration_opt, &action] {
    a->seed_set = seed_opt->count() > 0;
    a->duration_set = duration_opt->count() > 0;
    action = [a] {
      Json j = Json::object();
      std::string source = "built-in default config";
      fs::path base;
      if (!a->config.empty()) {
        j = load_json_file(a->config);
        source = a->config;
        base = fs::path(a->config).parent_path();
      }
      // Command-line overrides go through the same strict parser as the file.
      if (!j.is_object()) throw InputError(source + ": top level: expected a JSON object");
      if (!a->trajectory.empty()) {
        if (!j.contains("trajectory")) j["trajectory"] = Json::object();
        if (a->trajectory == "xr_walk" || a->trajectory == "circle" || a->trajectory == "static") {
          j["trajectory"]["type"] = a->trajectory;
        } else {
          if (!fs::is_regular_file(a->trajectory))
            throw InputError("--trajectory: '" + a->trajectory +
                             "' is neither xr_walk, circle, static nor an existing file");
          j["trajectory"]["type"] = "file";
          j["trajectory"]["file"] = fs::absolute(a->trajectory).string();
        }
      }
      if (!a->rig.empty()) j["rig"] = fs::absolute(a->rig).string();
      if (a->duration_set) j["duration_s"] = a->duration_s;  // range checked by real_in
      if (a->seed_set) j["seed"] = a->seed;
      if (a->depth) {
        if (a->no_images) throw InputError("--depth: needs images (drop --no-images)");
        if (!j.contains("render")) j["render"] = Json::object();
        if (!j["render"].is_object()) throw InputError(source + ": key 'render': expected an object");
        j["render"]["depth"] = true;
      }
      const sim::SimulateConfig cfg = sim::parse_simulate_config(j, source, base);

      // Everything that can fail on the input fails here, before the output folder exists.
      const auto traj = sim::make_trajectory(cfg);
      AtomicOutputDir out(a->out, a->force);
      const Sequence seq = sim::simulate_sequence(cfg, *traj);
      sim::WriteOptions wo;
      wo.app_version = std::string("vifault ") + kVersion;
      wo.images = simulate_image_source(cfg, seq, !a->no_images);
      Progress progress("simulate: writing frames", seq.cam0.t_ns.size());
      wo.progress = [&progress](std::size_t done, std::size_t) { progress.update(done); };
      sim::write_sequence(out.path(), seq, cfg, wo);
      progress.finish();
      write_text_file(out.path() / "simulate_config.json", to_json(cfg).dump(2) + "\n");
      out.commit();
      std::printf("simulate: %s: %zu IMU samples, %zu stereo frames (%s), %.1f s of %s\n",
                  a->out.c_str(), seq.imu.size(), seq.cam0.t_ns.size(),
                  wo.images ? "with images" : "no images", cfg.duration_s,
                  cfg.trajectory.type.c_str());
      return 0;
    };
  });
}

}  // namespace vifault::app
