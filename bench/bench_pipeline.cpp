// The stage benchmark behind `make bench`: times every stage of the pipeline on the default
// scene and rig, after a warm-up, over repeated runs, and prints a table and JSON with the
// machine, compiler, build type and commit. Also measures how cost grows with the sequence
// length and the feature count. Usage: bench_pipeline [--out FILE.json] [--quick]
#include <sys/resource.h>
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "vifault/core/allocator.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/png_io.hpp"
#include "vifault/core/time.hpp"
#include "vifault/faults/injector.hpp"
#include "vifault/faults/plan.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/render/stereo_renderer.hpp"
#include "vifault/sim/feature_sim.hpp"
#include "vifault/sim/simulate.hpp"
#include "vifault/vio/frontend.hpp"
#include "vifault/vio/msckf.hpp"

using namespace vifault;

namespace {

double wall_ms() {
  using namespace std::chrono;
  return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

struct Stats {
  double median = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
  std::size_t n = 0;
};
Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))]; };
  s.n = v.size();
  s.median = q(0.5);
  s.p90 = q(0.9);
  s.p99 = q(0.99);
  s.max = v.back();
  for (double x : v) s.mean += x / v.size();
  return s;
}

struct Row {
  std::string stage, unit;
  Stats cpu, wall;
  double budget_ms = 0;  ///< real-time budget per unit (0: none)
};

Json row_json(const Row& r) {
  Json j;
  j["stage"] = r.stage;
  j["unit"] = r.unit;
  for (auto [name, s] : {std::pair<const char*, const Stats*>{"cpu_ms", &r.cpu}, {"wall_ms", &r.wall}}) {
    j[name] = {{"median", s->median}, {"p90", s->p90}, {"p99", s->p99}, {"max", s->max},
               {"mean", s->mean}, {"count", s->n}};
  }
  if (r.budget_ms > 0) j["real_time_factor"] = r.budget_ms / r.cpu.median;
  return j;
}

std::string sh_out(const std::string& cmd) {
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[256];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

Json machine_json() {
  utsname u{};
  uname(&u);
  Json m;
  m["host"] = u.nodename;
  m["kernel"] = std::string(u.sysname) + " " + u.release;
  m["cpu"] = sh_out("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'");
  m["cores"] = sh_out("nproc");
  m["load_average"] = sh_out("cut -d' ' -f1-3 /proc/loadavg");
  m["compiler"] = std::string("g++ ") + __VERSION__;
  m["build_type"] = VIFAULT_BUILD_TYPE;
  m["commit"] = sh_out(std::string("git -C ") + VIFAULT_SOURCE_DIR + " rev-parse --short HEAD 2>/dev/null");
  m["opencv_threads"] = cv::getNumThreads();
  return m;
}

// Rendering per shipped rig (rigs/*): the rig's head-frame walk, consecutive frames from
// t = 10 s; wall time of render + warp + noise per stereo frame (a row each), and the pixels
// drawn (the JSON).
Json rig_render_rows(bool quick, std::vector<Row>& rows) {
  Json out = Json::array();
  std::vector<std::filesystem::path> rigs;
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(VIFAULT_SOURCE_DIR) / "rigs"))
    if (e.is_directory()) rigs.push_back(e.path());
  std::sort(rigs.begin(), rigs.end());
  for (const auto& dir : rigs) {
    const sim::SimulateConfig rc =
        sim::parse_simulate_config(Json{{"duration_s", 20.0}, {"rig", dir.string()}}, "bench");
    const auto traj = sim::make_trajectory(rc);
    const CameraCalib& c0 = rc.rig_calib->cam0;
    render::StereoRenderer rr(render::RenderConfig{}, c0, rc.rig_calib->cam1);
    const TimeNs t0 = traj->t_begin_ns() + 10'000'000'000LL;
    rr.render(traj->at(t0).T_W_B, t0, 0);  // warm-up
    std::vector<double> tot;
    for (int i = 0; i < (quick ? 10 : 30); ++i) {
      const TimeNs t = t0 + i * 50'000'000LL;
      rr.render(traj->at(t).T_W_B, t, static_cast<std::uint64_t>(i));
      const auto& tm = rr.last_timings();
      tot.push_back(tm.render_ms + tm.warp_ms + tm.noise_ms);
    }
    const std::string name = dir.filename().string();
    const int W = c0.model.width(), H = c0.model.height();
    const render::PinholeView& p = rr.pinhole(0);
    rows.push_back({"render: rig " + name + " (" + std::to_string(W) + "x" + std::to_string(H) +
                        " " + to_string(c0.model.model()) + ", drawn " +
                        std::to_string(p.width) + "x" + std::to_string(p.height) + ")",
                    "stereo frame", stats(tot), stats(tot), 0});
    out.push_back({{"rig", name}, {"output_pixels_per_camera", W * H},
                   {"drawn_pixels_cam0", p.width * p.height},
                   {"render_warp_noise_wall_ms_median", stats(tot).median}});
  }
  return out;
}

// Backend over a whole sequence on simulated tracks (start from truth): per-update times.
std::pair<std::vector<double>, std::vector<double>> run_backend(const Sequence& seq, int features) {
  sim::FeatureSimConfig fc;
  fc.target_tracks = features;
  const auto tracks = sim::simulate_features(seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib,
                                             seq.cam1.calib, fc, 1);
  vio::Msckf f(vio::MsckfConfig{}, seq.cam0.calib, seq.cam1.calib, seq.imu_calib);
  const auto& g = seq.groundtruth.front();
  vio::ImuState x0;
  x0.t_ns = g.t_ns;
  x0.q_W_B = g.T_W_B.q;
  x0.p_W_B = g.T_W_B.p;
  x0.v_W_B = g.v_W_B;
  x0.bg = g.bg;
  x0.ba = g.ba;
  f.initialize(x0);
  std::size_t k = 0;
  std::vector<double> cpu, wall;
  for (const auto& fr : tracks.frames) {
    while (k < seq.imu.size() && seq.imu[k].t_ns <= fr.t_ns) f.add_imu(seq.imu[k++]);
    const double c0 = thread_cpu_ms(), w0 = wall_ms();
    f.process_frame(fr);
    cpu.push_back(thread_cpu_ms() - c0);
    wall.push_back(wall_ms() - w0);
  }
  return {cpu, wall};
}

Sequence simulated(double duration_s) {
  sim::SimulateConfig c;
  c.duration_s = duration_s;
  return sim::simulate_sequence(c);
}

}  // namespace

int main(int argc, char** argv) {
  vifault::tune_allocator_for_filtering();  // as the vifault binary does
  std::string out_path;
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out_path = argv[++i];
    else if (a == "--quick") quick = true;
    else {
      std::fprintf(stderr, "usage: bench_pipeline [--out FILE.json] [--quick]\n");
      return 2;
    }
  }
  cv::setNumThreads(0);  // one core, as `vifault run` and the targets assume
  const int reps = quick ? 2 : 5;
  const int render_frames = quick ? 20 : 60;
  std::vector<Row> rows;
  auto measure = [&](const std::string& stage, const std::string& unit, double budget_ms, int n,
                     const std::function<void()>& fn) {
    fn();  // warm-up
    std::vector<double> c, w;
    for (int i = 0; i < n; ++i) {
      const double c0 = thread_cpu_ms(), w0 = wall_ms();
      fn();
      c.push_back(thread_cpu_ms() - c0);
      w.push_back(wall_ms() - w0);
    }
    rows.push_back({stage, unit, stats(c), stats(w), budget_ms});
  };

  // 1. Trajectory + IMU + ground truth synthesis, 60 s.
  std::fprintf(stderr, "bench: IMU synthesis\n");
  Sequence seq;
  measure("sim: trajectory + IMU + ground truth (60 s)", "sequence", 60000.0, reps,
          [&] { seq = simulated(60.0); });

  // 2. Rendering, per stereo frame: consecutive frames from t = 10 s (also feed the frontend).
  std::fprintf(stderr, "bench: rendering\n");
  render::StereoRenderer renderer(render::RenderConfig{}, seq.cam0.calib, seq.cam1.calib);
  const std::size_t f0 = 200;
  std::vector<StereoFrame> frames;
  std::vector<double> r_c, r_render, r_warp, r_noise, e_c, d_c;
  std::vector<std::vector<uchar>> encoded;
  auto pose_at = [&](TimeNs t) {
    const auto it = std::lower_bound(seq.groundtruth.begin(), seq.groundtruth.end(), t,
                                     [](const GroundTruthState& g, TimeNs x) { return g.t_ns < x; });
    return it->T_W_B;
  };
  renderer.render(pose_at(seq.cam0.t_ns[f0]), seq.cam0.t_ns[f0], 0);  // warm-up
  for (int i = 0; i < render_frames; ++i) {
    const std::size_t fi = f0 + i;
    const TimeNs t = seq.cam0.t_ns[fi];
    const double c0 = thread_cpu_ms();
    render::StereoImages im = renderer.render(pose_at(t), t, fi);
    r_c.push_back(thread_cpu_ms() - c0);
    r_render.push_back(renderer.last_timings().render_ms);
    r_warp.push_back(renderer.last_timings().warp_ms);
    r_noise.push_back(renderer.last_timings().noise_ms);
    const double e0 = thread_cpu_ms();
    const std::vector<std::uint8_t> b0 = encode_png(im.left), b1 = encode_png(im.right);  // as simulate
    e_c.push_back(thread_cpu_ms() - e0);
    // Decoded as Sequence::load_image does; kept as copies made outside the timing, so that
    // the decoder writes into reused memory as in a run (which frees frames as it goes)
    // instead of paying the page faults of fresh memory for every frame.
    const double d0 = thread_cpu_ms();
    cv::Mat l = decode_png(b0, "left"), r = decode_png(b1, "right");
    d_c.push_back(thread_cpu_ms() - d0);
    frames.push_back({t, static_cast<std::int64_t>(fi), l.clone(), r.clone()});
  }
  // The render stage uses GL worker threads (llvmpipe): report wall time too.
  rows.push_back({"render: GL draw + read-back (both cameras)", "stereo frame", stats(r_render), stats(r_render), 0});
  rows.push_back({"render: distortion warp", "stereo frame", stats(r_warp), stats(r_warp), 0});
  rows.push_back({"render: photometric noise", "stereo frame", stats(r_noise), stats(r_noise), 0});
  std::vector<double> r_tot;
  for (std::size_t i = 0; i < r_render.size(); ++i) r_tot.push_back(r_render[i] + r_warp[i] + r_noise[i] + e_c[i]);
  rows.push_back({"render: PNG encode", "stereo frame", stats(e_c), stats(e_c), 0});
  rows.push_back({"render: total incl. PNG encode (wall)", "stereo frame", stats(r_tot), stats(r_tot), 50.0});
  rows.push_back({"io: PNG decode", "stereo frame", stats(d_c), stats(d_c), 50.0});

  // 2b. Rendering per shipped rig.
  std::fprintf(stderr, "bench: rendering per rig\n");
  const Json rig_rows = rig_render_rows(quick, rows);

  // 3. Fault layer: the paper's combined plan on the IMU (per sample) and frames (per frame).
  std::fprintf(stderr, "bench: fault layer\n");
  const Json combined = Json::parse(R"({"seed": 1, "faults": [
    {"id": "drop", "type": "camera_random_drop", "start": {"frame": 0}, "duration": "end", "probability": 0.1},
    {"id": "imu5x", "type": "imu_noise", "start": {"time_s": 25}, "duration": {"samples": 200}, "factor": 5},
    {"id": "drift", "type": "imu_bias_drift", "start": {"sample": 0}, "duration": "end", "gyro_rate": 0.01}]})");
  const faults::FaultPlan plan = faults::parse_fault_plan(combined, "bench plan");
  measure("faults: IMU stream, 3 faults (per sample)", "IMU sample", 5.0, reps, [&] {
    faults::FaultInjector inj = faults::FaultInjector::for_sequence(plan, seq);
    (void)inj.apply_imu(seq.imu);
  });
  rows.back().cpu.median /= seq.imu.size();
  rows.back().cpu.p90 /= seq.imu.size();
  rows.back().cpu.p99 /= seq.imu.size();
  rows.back().cpu.max /= seq.imu.size();
  rows.back().cpu.mean /= seq.imu.size();
  rows.back().wall = rows.back().cpu;
  {
    faults::FaultInjector inj = faults::FaultInjector::for_sequence(plan, seq);
    std::vector<double> c;
    for (const auto& fr : frames) {
      StereoFrame f = fr;
      const double c0 = thread_cpu_ms();
      inj.apply_frame(f);
      c.push_back(thread_cpu_ms() - c0);
    }
    rows.push_back({"faults: camera frame, random drop (per frame)", "stereo frame", stats(c), stats(c), 50.0});
    const faults::FaultPlan noise = faults::parse_fault_plan(Json::parse(
        R"({"faults": [{"id": "n", "type": "camera_noise", "start": {"frame": 0}, "duration": "end", "sigma": 10}]})"),
        "bench plan");
    faults::FaultInjector inj2 = faults::FaultInjector::for_sequence(noise, seq);
    c.clear();
    for (const auto& fr : frames) {
      StereoFrame f = fr;
      const double c0 = thread_cpu_ms();
      inj2.apply_frame(f);
      c.push_back(thread_cpu_ms() - c0);
    }
    rows.push_back({"faults: camera_noise sigma 10 (per frame)", "stereo frame", stats(c), stats(c), 50.0});
  }

  // 4. Frontend per stereo frame on the rendered frames.
  std::fprintf(stderr, "bench: frontend\n");
  // With the rotation prior of a run (there the integrated gyro; here the true rotation between
  // the frames), and without one (every pyramid level, as before initialization).
  auto frontend_times = [&](int features, bool prior) {
    vio::FrontendConfig fc;
    fc.max_features = features;
    vio::StereoTracker tr(fc, seq.cam0.calib, seq.cam1.calib);
    std::vector<double> c;
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t i = 0; i < frames.size(); ++i) {
        std::optional<Mat3> R_prior;
        if (prior && i > 0)
          R_prior = vio::camera_rotation_from_body(
              pose_at(frames[i].t_ns).R().transpose() * pose_at(frames[i - 1].t_ns).R(),
              seq.cam0.calib.T_B_C);
        const double c0 = thread_cpu_ms();
        tr.track(frames[i], R_prior);
        if (pass == 1) c.push_back(thread_cpu_ms() - c0);
      }
    return c;
  };
  const auto fe = frontend_times(200, true);
  rows.push_back({"vio: frontend (200 features, rotation prior)", "stereo frame", stats(fe), stats(fe), 50.0});
  const auto fe_np = frontend_times(200, false);
  rows.push_back({"vio: frontend (200 features, no prior)", "stereo frame", stats(fe_np), stats(fe_np), 50.0});

  // 5. Backend per update, simulated tracks over the 60 s sequence.
  std::fprintf(stderr, "bench: backend\n");
  const auto [be_c, be_w] = run_backend(seq, 200);
  rows.push_back({"vio: backend update (200 tracks, 13 clones, 20 SLAM)", "stereo frame", stats(be_c), stats(be_w), 50.0});
  {
    std::vector<double> tot;
    const Stats a = stats(fe), b = stats(be_c);
    Row r{"vio: frontend + backend (sum of medians)", "stereo frame", a, a, 50.0};
    r.cpu.median = a.median + b.median;
    r.cpu.p90 = a.p90 + b.p90;
    r.cpu.p99 = a.p99 + b.p99;
    r.cpu.max = a.max + b.max;
    r.cpu.mean = a.mean + b.mean;
    r.wall = r.cpu;
    rows.push_back(r);
  }

  // 6. Metrics per trajectory (1200 poses, 60 s at 20 Hz) and at 100 000 poses.
  std::fprintf(stderr, "bench: metrics\n");
  std::vector<StampedPose> ref, est;
  for (std::size_t i = 0; i < seq.groundtruth.size(); i += 10) {
    ref.push_back({seq.groundtruth[i].t_ns, seq.groundtruth[i].T_W_B});
    Pose p = seq.groundtruth[i].T_W_B;
    p.p += Vec3(0.01 * std::sin(i * 0.01), 0.005, 0.0);
    est.push_back({seq.groundtruth[i].t_ns, p});
  }
  metrics::EvalOptions eo;
  measure("metrics: ATE + RPE, 1200 poses", "trajectory", 0.0, reps, [&] { (void)metrics::evaluate(est, ref, eo); });
  {
    std::vector<StampedPose> big_ref, big_est;
    for (int i = 0; i < 100000; ++i) {
      const TimeNs t = 1000000000LL + i * 5000000LL;
      const Pose p(quat_exp(Vec3(0, 0, 0.001 * i)), Vec3(std::cos(i * 1e-3), std::sin(i * 1e-3), 1.5));
      big_ref.push_back({t, p});
      Pose q = p;
      q.p += Vec3(0.001 * std::sin(i * 0.1), 0, 0);
      big_est.push_back({t, q});
    }
    measure("metrics: ATE + RPE, 100000 poses", "trajectory", 0.0, 3, [&] { (void)metrics::evaluate(big_est, big_ref, eo); });
  }

  // Scaling: sequence length and feature count.
  std::fprintf(stderr, "bench: scaling\n");
  Json scaling;
  for (double d : quick ? std::vector<double>{30, 60} : std::vector<double>{30, 60, 120, 240}) {
    const double c0 = thread_cpu_ms();
    const Sequence s = simulated(d);
    const double sim_ms = thread_cpu_ms() - c0;
    const auto [bc, bw] = run_backend(s, 200);
    double be_total = 0;
    for (double x : bc) be_total += x;
    scaling["length"].push_back({{"duration_s", d}, {"sim_cpu_ms", sim_ms}, {"backend_total_cpu_ms", be_total},
                                 {"backend_median_ms", stats(bc).median}});
  }
  const Sequence s30 = simulated(30);
  for (int nf : quick ? std::vector<int>{100, 200} : std::vector<int>{50, 100, 200, 400}) {
    const auto [bc, bw] = run_backend(s30, nf);
    const auto fc = frontend_times(nf, true);
    scaling["features"].push_back({{"features", nf}, {"backend_median_ms", stats(bc).median},
                                   {"backend_p99_ms", stats(bc).p99}, {"frontend_median_ms", stats(fc).median},
                                   {"frontend_p99_ms", stats(fc).p99}});
  }

  // Table.
  std::printf("%-48s %-13s %9s %9s %9s %9s %8s\n", "stage", "per", "median", "p90", "p99", "max", "RTF");
  for (const auto& r : rows) {
    const bool wall = r.stage.rfind("render:", 0) == 0;
    const Stats& s = wall ? r.wall : r.cpu;
    const double unit = r.unit == "IMU sample" ? 1e3 : 1.0;  // us for samples
    char rtf[16] = "";
    if (r.budget_ms > 0 && s.median > 0) std::snprintf(rtf, sizeof rtf, "%.1fx", r.budget_ms / s.median);
    std::printf("%-48s %-13s %9.3f %9.3f %9.3f %9.3f %8s %s\n", r.stage.c_str(), r.unit.c_str(),
                s.median * unit, s.p90 * unit, s.p99 * unit, s.max * unit, rtf,
                r.unit == "IMU sample" ? "(us)" : "(ms)");
  }
  std::printf("scaling (length): ");
  for (const auto& e : scaling["length"])
    std::printf("%gs: sim %.1f ms, backend %.0f ms; ", e["duration_s"].get<double>(),
                e["sim_cpu_ms"].get<double>(), e["backend_total_cpu_ms"].get<double>());
  std::printf("\nscaling (features): ");
  for (const auto& e : scaling["features"])
    std::printf("%d: frontend %.2f ms, backend %.2f ms; ", e["features"].get<int>(),
                e["frontend_median_ms"].get<double>(), e["backend_median_ms"].get<double>());
  std::printf("\n");

  Json j;
  j["machine"] = machine_json();
  j["gl"] = renderer.gl_description();
  j["note"] = "cpu_ms is the calling thread's CPU time (one core); render stages are wall time "
              "(llvmpipe draws on its own threads). RTF = real-time budget / median.";
  for (const auto& r : rows) j["stages"].push_back(row_json(r));
  j["scaling"] = scaling;
  j["rigs"] = rig_rows;
  if (!out_path.empty()) {
    write_text_file(out_path, j.dump(2) + "\n");
    std::printf("bench: wrote %s\n", out_path.c_str());
  }
  return 0;
}
