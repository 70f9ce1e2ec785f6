// The stage benchmark behind `make bench`: times every stage of the pipeline on the default
// scene and rig, after a warm-up, over repeated runs, and prints a table and JSON with the
// machine, compiler, build type and commit. Also measures how cost grows with the sequence
// length and the feature count. Usage: bench_pipeline [--out FILE.json] [--quick]
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "bench_table.hpp"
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
using namespace vifault::bench;

namespace {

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

/// What the stages share: the 60 s sequence, its rendered frames, the rows measured so far.
struct Bench {
  bool quick = false;
  int reps = 5;
  Sequence seq;
  std::vector<StereoFrame> frames;
  std::vector<Row> rows;
  std::string gl;

  /// Runs fn once to warm up, then n times, into a row of CPU and wall times.
  void measure(const std::string& stage, const std::string& unit, double budget_ms, int n,
               const std::function<void()>& fn) {
    fn();
    std::vector<double> c, w;
    for (int i = 0; i < n; ++i) {
      const double c0 = thread_cpu_ms(), w0 = wall_ms();
      fn();
      c.push_back(thread_cpu_ms() - c0);
      w.push_back(wall_ms() - w0);
    }
    rows.push_back({stage, unit, stats(c), stats(w), budget_ms});
  }
  Pose pose_at(TimeNs t) const {
    const auto it = std::lower_bound(seq.groundtruth.begin(), seq.groundtruth.end(), t,
                                     [](const GroundTruthState& g, TimeNs x) { return g.t_ns < x; });
    return it->T_W_B;
  }
  /// The frontend's CPU time per frame on the rendered frames (second pass), with the rotation
  /// prior of a run (there the integrated gyro; here the true rotation between the frames) or
  /// without one (every pyramid level, as before initialization).
  std::vector<double> frontend_times(int features, bool prior) const {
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
  }
};

/// Rendering, per stereo frame: consecutive frames from t = 10 s, encoded and decoded as a
/// sequence is (they also feed the frontend).
void bench_render(Bench& b) {
  const int render_frames = b.quick ? 20 : 60;
  render::StereoRenderer renderer(render::RenderConfig{}, b.seq.cam0.calib, b.seq.cam1.calib);
  b.gl = renderer.gl_description();
  const std::size_t f0 = 200;
  std::vector<double> r_c, r_render, r_warp, r_noise, e_c, d_c;
  renderer.render(b.pose_at(b.seq.cam0.t_ns[f0]), b.seq.cam0.t_ns[f0], 0);  // warm-up
  for (int i = 0; i < render_frames; ++i) {
    const std::size_t fi = f0 + i;
    const TimeNs t = b.seq.cam0.t_ns[fi];
    const double c0 = thread_cpu_ms();
    render::StereoImages im = renderer.render(b.pose_at(t), t, fi);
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
    b.frames.push_back({t, static_cast<std::int64_t>(fi), l.clone(), r.clone()});
  }
  // The render stage uses GL worker threads (llvmpipe): report wall time too.
  auto& rows = b.rows;
  rows.push_back({"render: GL draw + read-back (both cameras)", "stereo frame", stats(r_render), stats(r_render), 0});
  rows.push_back({"render: distortion warp", "stereo frame", stats(r_warp), stats(r_warp), 0});
  rows.push_back({"render: photometric noise", "stereo frame", stats(r_noise), stats(r_noise), 0});
  std::vector<double> r_tot;
  for (std::size_t i = 0; i < r_render.size(); ++i) r_tot.push_back(r_render[i] + r_warp[i] + r_noise[i] + e_c[i]);
  rows.push_back({"render: PNG encode", "stereo frame", stats(e_c), stats(e_c), 0});
  rows.push_back({"render: total incl. PNG encode (wall)", "stereo frame", stats(r_tot), stats(r_tot), 50.0});
  rows.push_back({"io: PNG decode", "stereo frame", stats(d_c), stats(d_c), 50.0});
}

/// The fault layer: the paper's combined plan on the IMU (per sample) and frames (per frame).
void bench_faults(Bench& b) {
  const Json combined = Json::parse(R"({"seed": 1, "faults": [
    {"id": "drop", "type": "camera_random_drop", "start": {"frame": 0}, "duration": "end", "probability": 0.1},
    {"id": "imu5x", "type": "imu_noise", "start": {"time_s": 25}, "duration": {"samples": 200}, "factor": 5},
    {"id": "drift", "type": "imu_bias_drift", "start": {"sample": 0}, "duration": "end", "gyro_rate": 0.01}]})");
  const faults::FaultPlan plan = faults::parse_fault_plan(combined, "bench plan");
  const Sequence& seq = b.seq;
  b.measure("faults: IMU stream, 3 faults (per sample)", "IMU sample", 5.0, b.reps, [&] {
    faults::FaultInjector inj = faults::FaultInjector::for_sequence(plan, seq);
    (void)inj.apply_imu(seq.imu);
  });
  Row& imu = b.rows.back();
  for (double* v : {&imu.cpu.median, &imu.cpu.p90, &imu.cpu.p99, &imu.cpu.max, &imu.cpu.mean})
    *v /= seq.imu.size();
  imu.wall = imu.cpu;
  auto per_frame = [&](const faults::FaultPlan& p, const std::string& stage) {
    faults::FaultInjector inj = faults::FaultInjector::for_sequence(p, seq);
    std::vector<double> c;
    for (const auto& fr : b.frames) {
      StereoFrame f = fr;
      const double c0 = thread_cpu_ms();
      inj.apply_frame(f);
      c.push_back(thread_cpu_ms() - c0);
    }
    b.rows.push_back({stage, "stereo frame", stats(c), stats(c), 50.0});
  };
  per_frame(plan, "faults: camera frame, random drop (per frame)");
  per_frame(faults::parse_fault_plan(Json::parse(
                R"({"faults": [{"id": "n", "type": "camera_noise", "start": {"frame": 0}, "duration": "end", "sigma": 10}]})"),
                "bench plan"),
            "faults: camera_noise sigma 10 (per frame)");
}

/// The frontend per stereo frame on the rendered frames, the backend per update on simulated
/// tracks over the 60 s sequence, and their sum.
void bench_vio(Bench& b) {
  std::fprintf(stderr, "bench: frontend\n");
  const auto fe = b.frontend_times(200, true);
  b.rows.push_back({"vio: frontend (200 features, rotation prior)", "stereo frame", stats(fe), stats(fe), 50.0});
  const auto fe_np = b.frontend_times(200, false);
  b.rows.push_back({"vio: frontend (200 features, no prior)", "stereo frame", stats(fe_np), stats(fe_np), 50.0});
  std::fprintf(stderr, "bench: backend\n");
  const auto [be_c, be_w] = run_backend(b.seq, 200);
  b.rows.push_back({"vio: backend update (200 tracks, 13 clones, 20 SLAM)", "stereo frame", stats(be_c), stats(be_w), 50.0});
  const Stats f = stats(fe), k = stats(be_c);
  Row r{"vio: frontend + backend (sum of medians)", "stereo frame", f, f, 50.0};
  r.cpu.median = f.median + k.median;
  r.cpu.p90 = f.p90 + k.p90;
  r.cpu.p99 = f.p99 + k.p99;
  r.cpu.max = f.max + k.max;
  r.cpu.mean = f.mean + k.mean;
  r.wall = r.cpu;
  b.rows.push_back(r);
}

/// Metrics per trajectory (1200 poses, 60 s at 20 Hz) and at 100 000 poses.
void bench_metrics(Bench& b) {
  std::vector<StampedPose> ref, est;
  for (std::size_t i = 0; i < b.seq.groundtruth.size(); i += 10) {
    ref.push_back({b.seq.groundtruth[i].t_ns, b.seq.groundtruth[i].T_W_B});
    Pose p = b.seq.groundtruth[i].T_W_B;
    p.p += Vec3(0.01 * std::sin(i * 0.01), 0.005, 0.0);
    est.push_back({b.seq.groundtruth[i].t_ns, p});
  }
  metrics::EvalOptions eo;
  b.measure("metrics: ATE + RPE, 1200 poses", "trajectory", 0.0, b.reps, [&] { (void)metrics::evaluate(est, ref, eo); });
  std::vector<StampedPose> big_ref, big_est;
  for (int i = 0; i < 100000; ++i) {
    const TimeNs t = 1000000000LL + i * 5000000LL;
    const Pose p(quat_exp(Vec3(0, 0, 0.001 * i)), Vec3(std::cos(i * 1e-3), std::sin(i * 1e-3), 1.5));
    big_ref.push_back({t, p});
    Pose q = p;
    q.p += Vec3(0.001 * std::sin(i * 0.1), 0, 0);
    big_est.push_back({t, q});
  }
  b.measure("metrics: ATE + RPE, 100000 poses", "trajectory", 0.0, 3, [&] { (void)metrics::evaluate(big_est, big_ref, eo); });
}

/// Scaling with the sequence length and the feature count.
Json bench_scaling(const Bench& b) {
  Json scaling;
  for (double d : b.quick ? std::vector<double>{30, 60} : std::vector<double>{30, 60, 120, 240}) {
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
  for (int nf : b.quick ? std::vector<int>{100, 200} : std::vector<int>{50, 100, 200, 400}) {
    const auto [bc, bw] = run_backend(s30, nf);
    const auto fc = b.frontend_times(nf, true);
    scaling["features"].push_back({{"features", nf}, {"backend_median_ms", stats(bc).median},
                                   {"backend_p99_ms", stats(bc).p99}, {"frontend_median_ms", stats(fc).median},
                                   {"frontend_p99_ms", stats(fc).p99}});
  }
  return scaling;
}

void print_table(const std::vector<Row>& rows, const Json& scaling) {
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
}

}  // namespace

int main(int argc, char** argv) {
  vifault::tune_allocator_for_filtering();  // as the vifault binary does
  std::string out_path;
  Bench b;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out_path = argv[++i];
    else if (a == "--quick") b.quick = true;
    else {
      std::fprintf(stderr, "usage: bench_pipeline [--out FILE.json] [--quick]\n");
      return 2;
    }
  }
  cv::setNumThreads(0);  // one core, as `vifault run` and the targets assume
  b.reps = b.quick ? 2 : 5;

  std::fprintf(stderr, "bench: IMU synthesis\n");
  b.measure("sim: trajectory + IMU + ground truth (60 s)", "sequence", 60000.0, b.reps,
            [&] { b.seq = simulated(60.0); });
  std::fprintf(stderr, "bench: rendering\n");
  bench_render(b);
  std::fprintf(stderr, "bench: rendering per rig\n");
  const Json rig_rows = rig_render_rows(b.quick, b.rows);
  std::fprintf(stderr, "bench: fault layer\n");
  bench_faults(b);
  bench_vio(b);
  std::fprintf(stderr, "bench: metrics\n");
  bench_metrics(b);
  std::fprintf(stderr, "bench: scaling\n");
  const Json scaling = bench_scaling(b);
  print_table(b.rows, scaling);

  Json j;
  j["machine"] = machine_json();
  j["gl"] = b.gl;
  j["note"] = "cpu_ms is the calling thread's CPU time (one core); render stages are wall time "
              "(llvmpipe draws on its own threads). RTF = real-time budget / median.";
  for (const auto& r : b.rows) j["stages"].push_back(row_json(r));
  j["scaling"] = scaling;
  j["rigs"] = rig_rows;
  if (!out_path.empty()) {
    write_text_file(out_path, j.dump(2) + "\n");
    std::printf("bench: wrote %s\n", out_path.c_str());
  }
  return 0;
}
