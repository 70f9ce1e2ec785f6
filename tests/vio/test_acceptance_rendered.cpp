// Acceptance on rendered images: the default xr_walk (20 s, 3 s of rest first) in the industrial
// room, rendered frame by frame by the OSMesa renderer users get (MSAA, sensor noise), tracked
// by the image frontend and estimated by the MSCKF from a static start, scored against the
// exact ground truth; with its negative control, the same run with vision switched off.
// More seeds for the measured spread behind the bounds (prints one line per seed):
//   VIFAULT_RENDERED_SEEDS=1,2,3,4,5 build/tests/vio/test_vio -tc="slow: acceptance on rendered*"
#include <doctest/doctest.h>

#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "run_util.hpp"
#include "vifault/app/run_pipeline.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/render/stereo_renderer.hpp"
#include "vifault/sim/simulate.hpp"

using namespace vifault;

namespace {

// Bounds from the measured spread (gcc 12 Release, AVX2; seeds 1-5 of this case): ATE se3
// 3.7-6.5 mm (mean 5.0, sd 1.0), RPE 1 s 4.0-6.6 mm (mean 5.2, sd 1.0); the bounds are the
// mean plus about 4 sd. The vision-off control: ATE 0.69-1.54 m, RPE 1 s 0.18-0.38 m. CI runs
// seed 1 (5.3 / 5.2 mm).
constexpr double kAteBound_m = 0.009;
constexpr double kRpe1sBound_m = 0.010;

struct RenderedResult {
  double ate_m = 0.0;    ///< ATE se3 translation RMSE
  double rpe1s_m = 0.0;  ///< RPE over 1 s, translation RMSE
  bool diverged = false;
  std::size_t n_init = 0;  ///< frames with an initialized estimate
};

RenderedResult score(const Sequence& seq, const app::RunOutput& out) {
  std::vector<StampedPose> ref;
  for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  const auto ev = metrics::evaluate(app::estimate_poses(out.results), ref, metrics::EvalOptions());
  RenderedResult r;
  r.ate_m = ev.ate[0].translation_m.rmse;
  for (const auto& e : ev.rpe)
    if (e.delta.label == "1s") r.rpe1s_m = e.translation_m.rmse;
  r.diverged = ev.divergence.diverged;
  for (const auto& f : out.results) r.n_init += f.initialized ? 1 : 0;
  return r;
}

/// Renders frame i of the sequence on demand (both cameras once), with the per-frame noise seed
/// that `vifault simulate` uses.
app::ImageLoader rendered_loader(const Sequence& seq, std::uint64_t seed) {
  auto renderer = std::make_shared<render::StereoRenderer>(render::RenderConfig{}, seq.cam0.calib,
                                                           seq.cam1.calib);
  auto cache_i = std::make_shared<std::size_t>(static_cast<std::size_t>(-1));
  auto cache = std::make_shared<render::StereoImages>();
  return [&seq, seed, renderer, cache_i, cache](int cam, std::size_t i) -> cv::Mat {
    if (*cache_i != i) {
      Pose T_W_B;
      REQUIRE(sim::pose_at(seq.groundtruth, seq.cam0.t_ns[i], T_W_B));
      std::uint64_t s = Rng::stream(seed, "render.frames").next_u64() ^
                        (0x9E3779B97F4A7C15ULL * (static_cast<std::uint64_t>(i) + 1));
      *cache = renderer->render(T_W_B, seq.cam0.t_ns[i], splitmix64(s));
      *cache_i = i;
    }
    return cam == 0 ? cache->left : cache->right;
  };
}

}  // namespace

TEST_CASE("slow: acceptance on rendered images: 20 s walk in the room, static start") {
  std::vector<std::uint64_t> seeds = {1};
  if (const char* env = std::getenv("VIFAULT_RENDERED_SEEDS")) {
    seeds.clear();
    std::stringstream ss(env);
    std::string tok;
    while (std::getline(ss, tok, ',')) seeds.push_back(std::stoull(tok));
  }
  Json figures = {{"duration_s", 20.0}, {"init", "static"}, {"frontend", "images"},
                  {"bounds", {{"ate_m", kAteBound_m}, {"rpe1s_m", kRpe1sBound_m}}}};
  for (const std::uint64_t seed : seeds) {
    sim::SimulateConfig sc;  // the built-in default: xr_walk in the industrial room, EuRoC rig
    sc.duration_s = 20.0;
    sc.trajectory.xr_walk.duration_s = 20.0;
    sc.seed = seed;
    Sequence seq = sim::simulate_sequence(sc);
    seq.has_images = true;  // rendered on demand by the loader below
    app::RunConfig cfg;
    app::RunOptions opt;
    opt.frontend = app::FrontendMode::kImages;
    opt.init = app::InitMode::kStatic;
    opt.seed = seed;
    const app::RunOutput run =
        app::run_sequence(seq, cfg, opt, nullptr, rendered_loader(seq, sc.seed));
    const auto with_vision = score(seq, run);
    // The fault monitors raise nothing on these fault-free images.
    const int alarms = test::detection_intervals(run.results);
    // Negative control: the same run with every image uniform grey (no corners, nothing to
    // track), i.e. the filter on the IMU alone after its static start.
    const cv::Mat grey(seq.cam0.calib.model.height(), seq.cam0.calib.model.width(), CV_8UC1,
                       cv::Scalar(128));
    const app::RunOutput grey_run = app::run_sequence(
        seq, cfg, opt, nullptr, [&grey](int, std::size_t) { return grey.clone(); });
    const auto imu_only = score(seq, grey_run);
    const int grey_alarms = test::detection_intervals(grey_run.results);
    std::cout << "acceptance rendered: seed " << seed << " ATE_se3_mm " << with_vision.ate_m * 1e3
              << " RPE1s_mm " << with_vision.rpe1s_m * 1e3 << " diverged " << with_vision.diverged
              << " initialized " << with_vision.n_init << "/" << seq.cam0.t_ns.size()
              << " | vision off: ATE_se3_mm " << imu_only.ate_m * 1e3 << " RPE1s_mm "
              << imu_only.rpe1s_m * 1e3 << " | detection intervals " << alarms << " (grey "
              << grey_alarms << ")" << std::endl;
    figures["runs"].push_back({{"seed", seed},
                               {"ate_m", with_vision.ate_m},
                               {"rpe1s_m", with_vision.rpe1s_m},
                               {"diverged", with_vision.diverged},
                               {"initialized_frames", with_vision.n_init},
                               {"frames", seq.cam0.t_ns.size()},
                               {"vision_off_ate_m", imu_only.ate_m},
                               {"vision_off_rpe1s_m", imu_only.rpe1s_m},
                               {"detection_intervals", alarms}});
    CHECK(!with_vision.diverged);
    CHECK(with_vision.n_init + 61 >= seq.cam0.t_ns.size());  // static start within the 3 s rest
    CHECK(with_vision.ate_m < kAteBound_m);
    CHECK(with_vision.rpe1s_m < kRpe1sBound_m);
    CHECK(imu_only.ate_m > kAteBound_m);
    CHECK(imu_only.rpe1s_m > kRpe1sBound_m);
    CHECK(alarms == 0);
    CHECK(grey_alarms >= 2);  // the control: blank images on both cameras are named
  }
  // scripts/results.sh collects the figures for docs/results.md.
  if (const char* dir = std::getenv("VIFAULT_RESULTS_DIR"))
    write_text_file(std::filesystem::path(dir) / "acceptance_rendered.json",
                    figures.dump(2) + "\n");
}
