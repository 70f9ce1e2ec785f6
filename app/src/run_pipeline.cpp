#include "vifault/app/run_pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/metrics/evaluate.hpp"

namespace vifault::app {

RunConfig parse_run_config(const Json& j, const std::string& source) {
  RunConfig c;
  JsonReader r(j, source);
  if (const Json* fe = r.raw("frontend"))
    c.frontend = vio::parse_frontend_config(*fe, source + " frontend");
  if (const Json* m = r.raw("msckf")) c.msckf = vio::parse_msckf_config(*m, source + " msckf");
  if (const Json* f = r.raw("feature_sim"))
    c.feature_sim = sim::parse_feature_sim_config(*f, source + " feature_sim");
  r.finish();
  return c;
}

std::vector<std::string> RunConfig::validate() const {
  std::vector<std::string> p;
  for (const auto& e : frontend.validate()) p.push_back("frontend." + e);
  for (const auto& e : msckf.validate()) p.push_back("msckf." + e);
  for (const auto& e : feature_sim.validate()) p.push_back("feature_sim." + e);
  return p;
}

int clones_for_rate(double camera_rate_hz) {
  if (!(camera_rate_hz > 0.0)) return vio::MsckfConfig{}.max_clones;
  const long long n = std::llround(13.0 * camera_rate_hz / 20.0);
  return static_cast<int>(std::clamp<long long>(n, 3, 40));
}

RunConfig for_sequence(RunConfig c, const Sequence& seq) {
  if (!c.msckf.max_clones_given) {
    c.msckf.max_clones = clones_for_rate(seq.cam0.calib.rate_hz);
    c.msckf.min_track_clones = std::min(c.msckf.min_track_clones, c.msckf.max_clones);
    c.msckf.max_clones_given = true;
  }
  return c;
}

RunConfig load_run_config(const std::filesystem::path& file) {
  return parse_run_config(load_json_file(file), file.string());
}

Json to_json(const RunConfig& c) {
  Json j;
  j["frontend"] = vio::to_json(c.frontend);
  j["msckf"] = vio::to_json(c.msckf);
  j["feature_sim"] = sim::to_json(c.feature_sim);
  return j;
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

void require_groundtruth(const std::filesystem::path& in, const std::string& option) {
  const std::filesystem::path mav = in / "mav0";
  if (!std::filesystem::is_directory(mav)) return;
  const std::filesystem::path gt = mav / "state_groundtruth_estimate0" / "data.csv";
  if (!std::filesystem::exists(gt))
    throw InputError(gt.string() + ": file not found; " + option +
                     " needs the sequence's ground truth");
  if (read_groundtruth_csv(gt).empty())
    throw InputError(gt.string() + ": no ground-truth poses; " + option + " needs them");
}

void initialize_from_truth(vio::Msckf& filter, const Sequence& seq, TimeNs t0) {
  if (seq.groundtruth.empty())
    throw InputError("--init truth needs a sequence with ground truth and camera frames");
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

std::string to_string(InitMode m) {
  switch (m) {
    case InitMode::kStatic: return "static";
    case InitMode::kTruth: return "truth";
    case InitMode::kAuto: return "auto";
    case InitMode::kDynamic: return "dynamic";
  }
  return "static";
}

InitMode parse_init_mode(const std::string& s, const std::string& source) {
  for (InitMode m : {InitMode::kStatic, InitMode::kTruth, InitMode::kAuto, InitMode::kDynamic})
    if (to_string(m) == s) return m;
  throw InputError(source + ": init must be static, truth, auto or dynamic, got '" + s + "'");
}

vio::MsckfConfig with_init_policy(vio::MsckfConfig cfg, InitMode m) {
  switch (m) {
    case InitMode::kStatic: cfg.init_policy = vio::InitPolicy::kStatic; break;
    case InitMode::kAuto: cfg.init_policy = vio::InitPolicy::kAuto; break;
    case InitMode::kDynamic: cfg.init_policy = vio::InitPolicy::kDynamic; break;
    case InitMode::kTruth: break;
  }
  return cfg;
}

Json initialization_summary(const std::vector<vio::FrameResult>& results, InitMode init) {
  Json j;
  j["mode"] = to_string(init);
  std::string started = "none";
  Json first = nullptr;
  int losses = 0, reinits = 0, recoveries = 0;
  double lost_s = 0.0;  // from each loss to the re-initialization or recovery after it (or the end)
  bool lost = false;
  TimeNs lost_since = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const vio::FrameResult& r = results[i];
    if (r.initialized && first.is_null()) {
      first = ns_to_s(r.t_ns - results.front().t_ns);
      started = init == InitMode::kTruth                      ? "truth"
                : (r.health.flags & vio::kFlagDynamicInit) != 0 ? "dynamic"
                : (r.health.flags & vio::kFlagStillInit) != 0   ? "still"
                                                                : "static";
    }
    if ((r.health.flags & (vio::kFlagReinitialized | vio::kFlagRecovered)) && lost) {
      ++((r.health.flags & vio::kFlagReinitialized) ? reinits : recoveries);
      lost_s += ns_to_s(r.t_ns - lost_since);
      lost = false;
    }
    if (r.health.flags & vio::kFlagLost) {
      ++losses;
      lost = true;
      lost_since = r.t_ns;
    }
  }
  if (lost) lost_s += ns_to_s(results.back().t_ns - lost_since);
  j["started"] = started;
  j["time_to_first_pose_s"] = first;
  j["losses"] = losses;
  j["reinitializations"] = reinits;
  j["recoveries"] = recoveries;
  j["lost_s"] = lost_s;
  return j;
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

}  // namespace vifault::app
