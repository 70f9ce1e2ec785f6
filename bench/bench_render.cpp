// bench_render [--frames N] [--texture] [--backend osmesa|egl] [--msaa N] [--pinhole-scale S]: renders the default 60 s
// xr_walk sequence (1200 stereo frames at 20 Hz) in the default industrial room and reports
// ms per stereo frame for render (GL + read-back), warp, noise and PNG encoding, the total
// and the real-time factor. --texture also checks the texture criterion on every frame
// (>= 150 FAST corners at threshold 20 over >= 10 of 16 grid cells, both cameras, and no
// empty background: fewer than 20 pixels at <= 2 DN).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include <sys/resource.h>


#include "../tests/render/render_test_util.hpp"
#include "vifault/core/png_io.hpp"
#include "vifault/render/stereo_renderer.hpp"
#include "vifault/sim/simulate.hpp"

using namespace vifault;

namespace {

struct Args {
  int frames = -1;
  bool texture = false;
  std::string backend = "osmesa";
  int msaa = render::RenderConfig{}.msaa_samples;
  double pinhole_scale = render::RenderConfig{}.pinhole_scale;
};

bool parse_args(int argc, char** argv, Args& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) {
      o.frames = std::atoi(argv[++i]);
    } else if (a == "--texture") {
      o.texture = true;
    } else if (a == "--backend" && i + 1 < argc) {
      o.backend = argv[++i];
    } else if (a == "--msaa" && i + 1 < argc) {
      o.msaa = std::atoi(argv[++i]);
    } else if (a == "--pinhole-scale" && i + 1 < argc) {
      o.pinhole_scale = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: bench_render [--frames N] [--texture] [--backend osmesa|egl] [--msaa N] "
                   "[--pinhole-scale S]\n");
      return false;
    }
  }
  return true;
}

/// Sums over the frames, and the texture criterion's worst case.
struct Totals {
  double render = 0, warp = 0, noise = 0, png = 0, total = 0;
  std::vector<double> totals;
  int tex_fail = 0, min_corners = 1 << 30, min_cells = 16, max_dark = 0;
};

// Process CPU time (all threads, llvmpipe's included): on a shared machine a steadier figure
// than wall time, and on 2 cores the bound on what a frame can take.
double cpu_ms() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return (ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 +
         (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-3;
}

/// Renders and encodes one stereo frame into the sums (and checks its texture).
void frame(render::StereoRenderer& r, const Pose& T_W_B, TimeNs t_ns, int i, bool texture,
           Totals& s) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto img = r.render(T_W_B, t_ns, static_cast<std::uint64_t>(i));
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<std::uint8_t> buf = encode_png(img.left);  // as simulate
  buf = encode_png(img.right);
  const auto t2 = std::chrono::steady_clock::now();
  const auto& tm = r.last_timings();
  const double total = std::chrono::duration<double, std::milli>(t2 - t0).count();
  s.render += tm.render_ms;
  s.warp += tm.warp_ms;
  s.noise += tm.noise_ms;
  s.png += std::chrono::duration<double, std::milli>(t2 - t1).count();
  s.total += total;
  s.totals.push_back(total);
  if (!texture) return;
  for (const cv::Mat* im : {&img.left, &img.right}) {
    const auto st = test::fast_texture_stats(*im);
    s.min_corners = std::min(s.min_corners, st.corners);
    s.min_cells = std::min(s.min_cells, st.cells);
    // Empty background renders 0 DN before noise (sigma ~1 DN): as tests/render, fewer than 20
    // pixels at <= 2 DN.
    const int dark = cv::countNonZero(*im <= 2);
    s.max_dark = std::max(s.max_dark, dark);
    if (st.corners < 150 || st.cells < 10 || dark >= 20) ++s.tex_fail;
  }
}

/// Prints the table; the exit status (1 when --texture found a failing image).
int report(Totals& s, int frames, double cpu_per_frame, double period_ns, bool texture) {
  std::sort(s.totals.begin(), s.totals.end());
  const double n = frames;
  const double mean_total = s.total / n;
  std::printf("frames %d: ms per stereo frame: render %.2f, warp %.2f, noise %.2f, png %.2f, "
              "total %.2f (median %.2f, p95 %.2f)\n",
              frames, s.render / n, s.warp / n, s.noise / n, s.png / n, mean_total,
              s.totals[s.totals.size() / 2], s.totals[s.totals.size() * 95 / 100]);
  std::printf("CPU time (all threads) %.2f ms per stereo frame\n", cpu_per_frame);
  std::printf("real-time factor %.2f (camera period %.1f ms)\n", period_ns * 1e-6 / mean_total,
              period_ns * 1e-6);
  if (!texture) return 0;
  std::printf("texture: %d of %d images fail (fewest corners %d, fewest cells %d of 16, "
              "most pixels <= 2 DN %d)\n",
              s.tex_fail, 2 * frames, s.min_corners, s.min_cells, s.max_dark);
  return s.tex_fail == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (!parse_args(argc, argv, a)) return 2;
  try {
    sim::SimulateConfig sim_cfg;  // default: 60 s xr_walk at 20 Hz
    const auto traj = sim::make_trajectory(sim_cfg);
    const auto n_total = static_cast<int>(sim_cfg.duration_s * sim_cfg.camera_rate_hz);
    const int frames = a.frames < 0 || a.frames > n_total ? n_total : a.frames;
    render::RenderConfig cfg;
    cfg.backend = a.backend;
    cfg.msaa_samples = a.msaa;
    cfg.pinhole_scale = a.pinhole_scale;
    const auto t_setup = std::chrono::steady_clock::now();
    render::StereoRenderer r(cfg, euroc_cam0(), euroc_cam1());
    const double setup_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_setup)
            .count();
    std::printf("%s\nscene %s: %zu triangles, %zu textures; setup %.0f ms\n",
                r.gl_description().c_str(), r.scene().source.c_str(),
                r.scene().triangle_count(), r.scene().textures.size(), setup_ms);
    const double period_ns = 1e9 / sim_cfg.camera_rate_hz;
    Totals s;
    const double cpu0 = cpu_ms();
    for (int i = 0; i < frames; ++i) {
      const TimeNs t_ns = traj->t_begin_ns() + static_cast<TimeNs>(i * period_ns);
      frame(r, traj->at(t_ns).T_W_B, t_ns, i, a.texture, s);
    }
    return report(s, frames, (cpu_ms() - cpu0) / frames, period_ns, a.texture);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_render: error: %s\n", e.what());
    return 1;
  }
}
