#include "vifault/app/run_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/metrics/evaluate.hpp"

namespace vifault::app {

RunConfig parse_run_config(const Json& j, const std::string& source) {
  RunConfig c;
  JsonReader r(j, source);
  if (const Json* m = r.raw("msckf")) c.msckf = vio::parse_msckf_config(*m, source + " msckf");
  if (const Json* f = r.raw("feature_sim"))
    c.feature_sim = sim::parse_feature_sim_config(*f, source + " feature_sim");
  r.finish();
  return c;
}

RunConfig load_run_config(const std::filesystem::path& file) {
  return parse_run_config(load_json_file(file), file.string());
}

namespace {

const GroundTruthState* gt_at(const std::vector<GroundTruthState>& gt, TimeNs t) {
  auto it = std::lower_bound(gt.begin(), gt.end(), t,
                             [](const GroundTruthState& g, TimeNs x) { return g.t_ns < x; });
  if (it == gt.end()) return gt.empty() ? nullptr : &gt.back();
  if (it != gt.begin() && (t - (it - 1)->t_ns) < (it->t_ns - t)) --it;
  return &*it;
}

}  // namespace

FilterRun run_filter(const Sequence& seq, const std::vector<FrameObservations>& frames,
                     const vio::MsckfConfig& cfg, InitMode init) {
  FilterRun run;
  vio::Msckf filter(cfg, seq.cam0.calib, seq.cam1.calib, seq.imu_calib);
  if (init == InitMode::kTruth) {
    if (seq.groundtruth.empty() || frames.empty())
      throw InputError("--init truth needs a sequence with ground truth and camera frames");
    const TimeNs t0 = frames.front().t_ns;
    const GroundTruthState* g = gt_at(seq.groundtruth, t0);
    Pose T;
    if (!sim::pose_at(seq.groundtruth, t0, T))
      throw InputError("--init truth: the ground truth does not cover the first frame time");
    vio::ImuState x;
    x.t_ns = t0;
    x.q_W_B = T.q;
    x.p_W_B = T.p;
    x.v_W_B = g->v_W_B;
    x.bg = g->bg;
    x.ba = g->ba;
    filter.initialize(x);
  }
  run.results.reserve(frames.size());
  std::size_t k = 0;
  for (const FrameObservations& f : frames) {
    for (; k < seq.imu.size() && seq.imu[k].t_ns <= f.t_ns; ++k) filter.add_imu(seq.imu[k]);
    run.results.push_back(filter.process_frame(f));
  }
  return run;
}

Nees compute_nees(const std::vector<vio::FrameResult>& results,
                  const std::vector<GroundTruthState>& gt) {
  Nees n;
  for (const auto& r : results) {
    if (!r.initialized || r.health.mode == vio::Mode::kRejected) continue;
    Pose T;
    if (!sim::pose_at(gt, r.t_ns, T)) continue;
    const Vec3 dth = quat_log(T.q * r.state.q_W_B.conjugate());
    const Vec3 dp = T.p - r.state.p_W_B;
    const Mat3 Pth = r.P_pose.topLeftCorner<3, 3>();
    const Mat3 Pp = r.P_pose.bottomRightCorner<3, 3>();
    const double ep = dp.dot(Pp.ldlt().solve(dp));
    const double eo = dth.dot(Pth.ldlt().solve(dth));
    if (!std::isfinite(ep) || !std::isfinite(eo)) continue;
    n.position += ep;
    n.orientation += eo;
    ++n.n;
  }
  if (n.n) {
    n.position /= static_cast<double>(n.n);
    n.orientation /= static_cast<double>(n.n);
  }
  return n;
}

std::vector<StampedPose> estimate_poses(const std::vector<vio::FrameResult>& results) {
  std::vector<StampedPose> p;
  for (const auto& r : results) {
    // Rejected frames (stale timestamps) and uninitialized frames carry no new pose.
    if (!r.initialized || r.health.mode == vio::Mode::kRejected) continue;
    if (!p.empty() && r.t_ns <= p.back().t_ns) continue;
    p.push_back({r.t_ns, Pose(r.state.q_W_B, r.state.p_W_B)});
  }
  return p;
}

std::string estimate_csv(const std::vector<vio::FrameResult>& results) {
  std::string s =
      "#t_ns,initialized,mode,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bgx,bgy,bgz,bax,bay,baz,"
      "var_thx,var_thy,var_thz,var_px,var_py,var_pz,var_vx,var_vy,var_vz,var_bgx,var_bgy,"
      "var_bgz,var_bax,var_bay,var_baz\n";
  char buf[128];
  for (const auto& r : results) {
    const auto& x = r.state;
    std::snprintf(buf, sizeof buf, "%lld,%d,%s", static_cast<long long>(r.t_ns),
                  r.initialized ? 1 : 0, vio::to_string(r.health.mode).c_str());
    s += buf;
    auto add = [&](double v) {
      std::snprintf(buf, sizeof buf, ",%.9g", v);
      s += buf;
    };
    for (int i = 0; i < 3; ++i) add(x.p_W_B[i]);
    add(x.q_W_B.w());
    add(x.q_W_B.x());
    add(x.q_W_B.y());
    add(x.q_W_B.z());
    for (int i = 0; i < 3; ++i) add(x.v_W_B[i]);
    for (int i = 0; i < 3; ++i) add(x.bg[i]);
    for (int i = 0; i < 3; ++i) add(x.ba[i]);
    for (int i = 0; i < 15; ++i) add(r.P_diag[i]);
    s += "\n";
  }
  return s;
}

std::string health_csv(const std::vector<vio::FrameResult>& results) {
  std::string s = vio::health_csv_header();
  for (const auto& r : results) s += vio::health_csv_row(r.health);
  return s;
}

namespace {

Json timing_stats(std::vector<double> v) {
  Json j;
  if (v.empty()) return j;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) {
    const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
    return v[i];
  };
  double sum = 0;
  for (double x : v) sum += x;
  j["count"] = v.size();
  j["mean_ms"] = sum / static_cast<double>(v.size());
  j["median_ms"] = q(0.5);
  j["p90_ms"] = q(0.9);
  j["p99_ms"] = q(0.99);
  j["max_ms"] = v.back();
  return j;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int run_command(const std::filesystem::path& in, const std::filesystem::path& out,
                const std::filesystem::path& vio_config, const RunOptions& opt, bool force) {
  using clock = std::chrono::steady_clock;
  const RunConfig cfg = vio_config.empty() ? RunConfig() : load_run_config(vio_config);
  if (opt.frontend != "simulated")
    throw InputError("--frontend '" + opt.frontend + "' is not available, expected 'simulated'");
  AtomicOutputDir dir(out, force);
  auto t = clock::now();
  const Sequence seq = read_euroc(in);
  const double t_read = ms_since(t);
  if (seq.groundtruth.empty())
    throw InputError(in.string() + ": --frontend simulated needs the sequence's ground truth");
  t = clock::now();
  const sim::FeatureSimOutput tracks = sim::simulate_features(
      seq.groundtruth, seq.cam0.t_ns, seq.cam0.calib, seq.cam1.calib, cfg.feature_sim, opt.seed);
  const double t_sim = ms_since(t);
  t = clock::now();
  const FilterRun run = run_filter(seq, tracks.frames, cfg.msckf, opt.init);
  const double t_filter = ms_since(t);

  write_tum(dir.path() / "estimate.tum", estimate_poses(run.results));
  write_text_file(dir.path() / "estimate.csv", estimate_csv(run.results));
  write_text_file(dir.path() / "health.csv", health_csv(run.results));
  Json eff;
  eff["input"] = in.string();
  eff["frontend"] = opt.frontend;
  eff["init"] = opt.init == InitMode::kTruth ? "truth" : "static";
  eff["seed"] = opt.seed;
  eff["msckf"] = vio::to_json(cfg.msckf);
  eff["feature_sim"] = sim::to_json(cfg.feature_sim);
  write_text_file(dir.path() / "config.json", eff.dump(2) + "\n");

  std::vector<double> total;
  for (const auto& r : run.results) total.push_back(r.update_ms);
  Json tj;
  tj["read_sequence_ms"] = t_read;
  tj["feature_sim_ms"] = t_sim;
  tj["filter_ms"] = t_filter;
  tj["total"] = timing_stats(total);
  write_text_file(dir.path() / "timing.json", tj.dump(2) + "\n");

  if (opt.eval) {
    std::vector<StampedPose> ref;
    for (const auto& g : seq.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
    metrics::EvalOptions eo;
    const metrics::Evaluation ev = metrics::evaluate(estimate_poses(run.results), ref, eo);
    Json mj = metrics::to_json(ev);
    const Nees n = compute_nees(run.results, seq.groundtruth);
    mj["nees"] = {{"position_mean", n.position}, {"orientation_mean", n.orientation},
                  {"frames", n.n}};
    write_text_file(dir.path() / "metrics.json", mj.dump(2) + "\n");
  }
  dir.commit();
  return 0;
}

}  // namespace vifault::app
