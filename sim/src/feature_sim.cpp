#include "vifault/sim/feature_sim.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "vifault/core/config_keys.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"

namespace vifault::sim {

namespace {

/// Every key of FeatureSimConfig, in the order of to_json.
const ConfigKeys<FeatureSimConfig>& feature_sim_keys() {
  using C = FeatureSimConfig;
  static const ConfigKeys<C> keys = [] {
    ConfigKeys<C> k;
    k.number("sigma_px", &C::sigma_px, Bounds::at_least(0.0), "px")
        .integer("target_tracks", &C::target_tracks, Bounds::in(1, 5000))
        .number("room_x_m", &C::room_x_m, Bounds::positive(), "m")
        .number("room_y_m", &C::room_y_m, Bounds::positive(), "m")
        .number("room_z_m", &C::room_z_m, Bounds::positive(), "m")
        .number("wall_margin_m", &C::wall_margin_m, Bounds::at_least(0.0), "m")
        .number("landmark_density_per_m2", &C::landmark_density_per_m2,
                Bounds::above_to(0.0, 1000.0), "1/m^2")
        .number("track_loss_prob", &C::track_loss_prob, Bounds::from_below(0.0, 1.0))
        .number("stereo_miss_prob", &C::stereo_miss_prob, Bounds::in(0.0, 1.0))
        .number("max_range_m", &C::max_range_m, Bounds::any(), "m")
        .number("min_range_m", &C::min_range_m, Bounds::positive(), "m")
        .number("border_px", &C::border_px, Bounds::at_least(0.0), "px")
        .integer("grid_cols", &C::grid_cols, Bounds::at_least(1))
        .integer("grid_rows", &C::grid_rows, Bounds::at_least(1));
    return k;
  }();
  return keys;
}

}  // namespace

std::vector<std::string> FeatureSimConfig::validate() const {
  std::vector<std::string> e;
  feature_sim_keys().check(*this, e);
  if (!(max_range_m > min_range_m)) e.push_back("max_range_m must be > min_range_m");
  return e;
}

FeatureSimConfig parse_feature_sim_config(const Json& j, const std::string& source) {
  FeatureSimConfig c;
  JsonReader r(j, source);
  feature_sim_keys().read(r, c);
  r.finish();
  throw_if_invalid(c.validate(), source, "feature_sim config");
  return c;
}

Json to_json(const FeatureSimConfig& c) {
  Json j;
  feature_sim_keys().write(c, j);
  return j;
}

bool pose_at(const std::vector<GroundTruthState>& gt, TimeNs t_ns, Pose& T_W_B) {
  if (gt.empty() || t_ns < gt.front().t_ns || t_ns > gt.back().t_ns) return false;
  const auto it = std::lower_bound(gt.begin(), gt.end(), t_ns,
                                   [](const GroundTruthState& g, TimeNs t) { return g.t_ns < t; });
  if (it->t_ns == t_ns) {
    T_W_B = it->T_W_B;
    return true;
  }
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double u = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  T_W_B = interpolate(a.T_W_B, b.T_W_B, u);
  return true;
}

namespace {

struct Box {
  Vec3 lo, hi;
};

Box room_box(const std::vector<GroundTruthState>& gt, const FeatureSimConfig& c) {
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const auto& g : gt) {
    lo = lo.cwiseMin(g.T_W_B.p);
    hi = hi.cwiseMax(g.T_W_B.p);
  }
  if (gt.empty()) lo = hi = Vec3(0, 0, 1.5);
  const Vec3 mid = 0.5 * (lo + hi);
  const Vec3 room(c.room_x_m, c.room_y_m, c.room_z_m);
  Box b;
  for (int k = 0; k < 2; ++k) {
    const double half = std::max(0.5 * room[k], 0.5 * (hi[k] - lo[k]) + c.wall_margin_m);
    b.lo[k] = mid[k] - half;
    b.hi[k] = mid[k] + half;
  }
  // Floor below the lowest point, at least room_z high.
  b.lo.z() = std::min(0.0, lo.z() - c.wall_margin_m);
  b.hi.z() = std::max(b.lo.z() + c.room_z_m, hi.z() + c.wall_margin_m);
  return b;
}

std::vector<Vec3> make_landmarks(const Box& b, const FeatureSimConfig& c, Rng& rng) {
  std::vector<Vec3> L;
  const Vec3 d = b.hi - b.lo;
  // Six faces: (fixed axis, value).
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const double area = d[u] * d[v];
    const int n = static_cast<int>(std::lround(area * c.landmark_density_per_m2));
    for (int side = 0; side < 2; ++side) {
      for (int i = 0; i < n; ++i) {
        Vec3 p;
        p[axis] = side == 0 ? b.lo[axis] : b.hi[axis];
        p[u] = rng.uniform(b.lo[u], b.hi[u]);
        p[v] = rng.uniform(b.lo[v], b.hi[v]);
        L.push_back(p);
      }
    }
  }
  return L;
}

bool visible(const CameraModel& cam, const Pose& T_C_W, const Vec3& p_W, const FeatureSimConfig& c,
             Vec2& uv) {
  const Vec3 p_C = T_C_W * p_W;
  if (!(p_C.z() > c.min_range_m) || p_C.norm() > c.max_range_m) return false;
  // Reject far off-axis points before distortion (radtan folds back outside its domain).
  if (std::abs(p_C.x()) > 1.5 * p_C.z() || std::abs(p_C.y()) > 1.5 * p_C.z()) return false;
  if (!cam.project(p_C, uv)) return false;
  return cam.in_image(uv, c.border_px);
}

}  // namespace

FeatureSimOutput simulate_features(const std::vector<GroundTruthState>& gt,
                                   const std::vector<TimeNs>& cam_t_ns, const CameraCalib& cam0,
                                   const CameraCalib& cam1, const FeatureSimConfig& cfg,
                                   std::uint64_t seed) {
  throw_if_invalid(cfg.validate(), "simulate_features", "feature_sim config");
  FeatureSimOutput out;
  Rng rng_lm = Rng::stream(seed, "features.landmarks");
  Rng rng_tr = Rng::stream(seed, "features.tracks");
  Rng rng_px = Rng::stream(seed, "features.noise");
  out.landmarks_W = make_landmarks(room_box(gt, cfg), cfg, rng_lm);
  const auto& L = out.landmarks_W;
  const int nl = static_cast<int>(L.size());

  std::map<int, std::uint64_t> active;  // landmark -> track id
  std::uint64_t next_id = 1;
  const int ncells = cfg.grid_cols * cfg.grid_rows;
  const CameraModel& m0 = cam0.model;
  const CameraModel& m1 = cam1.model;
  std::vector<Vec2> uv0(static_cast<std::size_t>(nl));
  std::vector<char> vis0(static_cast<std::size_t>(nl));
  for (std::size_t f = 0; f < cam_t_ns.size(); ++f) {
    FrameObservations fo;
    fo.t_ns = cam_t_ns[f];
    fo.index = static_cast<std::int64_t>(f);
    Pose T_W_B;
    if (!pose_at(gt, fo.t_ns, T_W_B)) {
      active.clear();
      out.frames.push_back(fo);
      continue;
    }
    const Pose T_C0_W = (T_W_B * cam0.T_B_C).inverse();
    const Pose T_C1_W = (T_W_B * cam1.T_B_C).inverse();
    for (int i = 0; i < nl; ++i)
      vis0[static_cast<std::size_t>(i)] = visible(m0, T_C0_W, L[static_cast<std::size_t>(i)], cfg,
                                                  uv0[static_cast<std::size_t>(i)]);
    auto cell_of = [&](const Vec2& uv) {
      const int cx = std::clamp(static_cast<int>(uv.x() / m0.width() * cfg.grid_cols), 0,
                                cfg.grid_cols - 1);
      const int cy = std::clamp(static_cast<int>(uv.y() / m0.height() * cfg.grid_rows), 0,
                                cfg.grid_rows - 1);
      return cy * cfg.grid_cols + cx;
    };
    // Losses: out of view or random.
    std::vector<int> count(static_cast<std::size_t>(ncells), 0);
    std::vector<int> just_lost;
    for (auto it = active.begin(); it != active.end();) {
      const bool keep = vis0[static_cast<std::size_t>(it->first)] && !rng_tr.bernoulli(cfg.track_loss_prob);
      if (!keep) {
        just_lost.push_back(it->first);
        it = active.erase(it);
      } else {
        ++count[static_cast<std::size_t>(cell_of(uv0[static_cast<std::size_t>(it->first)]))];
        ++it;
      }
    }
    // Births, spread over the detection grid.
    if (static_cast<int>(active.size()) < cfg.target_tracks) {
      std::vector<int> cand;
      for (int i = 0; i < nl; ++i)
        if (vis0[static_cast<std::size_t>(i)] && !active.count(i) &&
            !std::binary_search(just_lost.begin(), just_lost.end(), i))
          cand.push_back(i);
      for (std::size_t i = cand.size(); i > 1; --i)
        std::swap(cand[i - 1], cand[rng_tr.uniform_int(i)]);
      const int cap = (cfg.target_tracks + ncells - 1) / ncells;
      for (int pass = 0; pass < 2; ++pass) {
        for (int i : cand) {
          if (static_cast<int>(active.size()) >= cfg.target_tracks) break;
          if (active.count(i)) continue;
          int& c = count[static_cast<std::size_t>(cell_of(uv0[static_cast<std::size_t>(i)]))];
          if (pass == 0 && c >= cap) continue;
          ++c;
          active[i] = next_id++;
        }
      }
    }
    // Observations, ordered by track id.
    std::vector<std::pair<std::uint64_t, int>> by_id;
    for (const auto& [lm, id] : active) by_id.emplace_back(id, lm);
    std::sort(by_id.begin(), by_id.end());
    for (const auto& [id, lm] : by_id) {
      const Vec3& p = L[static_cast<std::size_t>(lm)];
      FeatureObservation o0;
      o0.id = id;
      o0.cam = 0;
      o0.uv = uv0[static_cast<std::size_t>(lm)] +
              Vec2(rng_px.gaussian(), rng_px.gaussian()) * cfg.sigma_px;
      fo.obs.push_back(o0);
      Vec2 uv1;
      const bool miss = rng_tr.bernoulli(cfg.stereo_miss_prob);
      if (visible(m1, T_C1_W, p, cfg, uv1) && !miss) {
        FeatureObservation o1;
        o1.id = id;
        o1.cam = 1;
        o1.uv = uv1 + Vec2(rng_px.gaussian(), rng_px.gaussian()) * cfg.sigma_px;
        fo.obs.push_back(o1);
      }
    }
    out.frames.push_back(std::move(fo));
  }
  return out;
}

}  // namespace vifault::sim
