// xr_walk: a person wearing a headset walking between work spots in a room.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "motion_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/sim/generators.hpp"

namespace vifault::sim {
namespace {

using detail::D2;
constexpr double kDeg = std::numbers::pi / 180.0;

/// One straight walk from `start` along unit `dir` (horizontal): speed ramps up over T_ramp
/// (v = vc (3u^2 - 2u^3), C2 position), cruises, ramps down; the bob envelope w rises and falls
/// with a quintic smoothstep over the ramps.
struct Walk {
  double t0 = 0.0, T_ramp = 1.0, T_cruise = 0.0, vc = 1.0;
  Vec3 start = Vec3::Zero();
  Vec3 dir = Vec3::UnitX();
  double bob_phase = 0.0;
  double T() const { return 2.0 * T_ramp + T_cruise; }
  double length() const { return vc * (T_ramp + T_cruise); }

  /// Distance along the path with derivatives at local time tau in [0, T()].
  D2 distance(double tau) const {
    auto ramp = [&](double u) -> D2 {  // distance covered after u of the ramp-up
      const double u2 = u * u, u3 = u2 * u;
      return {vc * T_ramp * (u3 - 0.5 * u2 * u2), vc * (3.0 * u2 - 2.0 * u3),
              vc / T_ramp * 6.0 * u * (1.0 - u)};
    };
    if (tau <= 0.0) return {};
    if (tau < T_ramp) return ramp(tau / T_ramp);
    if (tau < T_ramp + T_cruise) return {vc * (0.5 * T_ramp + (tau - T_ramp)), vc, 0.0};
    if (tau < T()) {
      const D2 r = ramp((T() - tau) / T_ramp);
      return {length() - r.f, r.d1, -r.d2};
    }
    return {length(), 0.0, 0.0};
  }
  /// Gait envelope in [0, 1]: 0 at rest, 1 while cruising, C2.
  D2 envelope(double tau) const {
    if (tau <= 0.0 || tau >= T()) return {};
    if (tau < T_ramp) return detail::min_jerk(tau / T_ramp, T_ramp);
    if (tau < T_ramp + T_cruise) return {1.0, 0.0, 0.0};
    const D2 s = detail::min_jerk((T() - tau) / T_ramp, T_ramp);
    return {s.f, -s.d1, s.d2};
  }
};

class XrWalk final : public Trajectory {
 public:
  explicit XrWalk(const XrWalkParams& p) : p_(p) { build(); }

  Kinematics at(TimeNs t_ns) const override {
    const double t = ns_to_s(t_ns);
    Kinematics k;
    // Position: the current (or last finished) walk, plus bob and sway.
    Vec3 p = start_, v = Vec3::Zero(), a = Vec3::Zero();
    D2 roll_gait;
    auto it = std::upper_bound(walks_.begin(), walks_.end(), t,
                               [](double x, const Walk& w) { return x < w.t0; });
    if (it != walks_.begin()) {
      const Walk& w = *(it - 1);
      const double tau = t - w.t0;
      const D2 s = w.distance(tau);
      p = w.start + s.f * w.dir;
      v = s.d1 * w.dir;
      a = s.d2 * w.dir;
      const D2 env = w.envelope(tau);
      if (env.f != 0.0 || env.d1 != 0.0 || env.d2 != 0.0) {
        const double om = 2.0 * std::numbers::pi * p_.step_frequency_hz;
        const D2 bob = env * detail::sinusoid(p_.bob_amplitude_m, om, w.bob_phase, tau);
        const D2 sway = env * detail::sinusoid(p_.sway_amplitude_m, 0.5 * om, w.bob_phase, tau);
        const Vec3 lateral(-w.dir.y(), w.dir.x(), 0.0);
        p += bob.f * Vec3::UnitZ() + sway.f * lateral;
        v += bob.d1 * Vec3::UnitZ() + sway.d1 * lateral;
        a += bob.d2 * Vec3::UnitZ() + sway.d2 * lateral;
        roll_gait = env * detail::sinusoid(1.5 * kDeg, 0.5 * om, w.bob_phase, tau);
      }
    }
    const D2 h = heading_.eval(t);
    const D2 ly = look_yaw_.eval(t);
    const D2 yaw = h + ly;
    const D2 pitch = look_pitch_.eval(t);
    const D2 roll = look_roll_.eval(t) + roll_gait;
    Mat3 R;
    detail::head_orientation(yaw, pitch, roll, R, k.omega_B, k.alpha_B);
    k.T_W_B = Pose(R, p);
    k.v_W = v;
    k.a_W = a;
    return k;
  }
  TimeNs t_begin_ns() const override { return 0; }
  TimeNs t_end_ns() const override { return s_to_ns(p_.duration_s); }
  std::string name() const override { return "xr_walk"; }

 private:
  Vec3 random_spot(Rng& rng, double z) const {
    Vec3 s;
    for (int i = 0; i < 2; ++i)
      s[i] = rng.uniform(p_.box_min_m[i] + p_.margin_m, p_.box_max_m[i] - p_.margin_m);
    s.z() = z;
    return s;
  }

  void build() {
    const XrWalkParams& p = p_;
    for (int i = 0; i < 2; ++i)
      if (p.box_max_m[i] - p.box_min_m[i] < 2.0 * p.margin_m + 1.0)
        throw InputError("xr_walk: the box is smaller than 1 m plus twice the margin along " +
                         std::string(i == 0 ? "x" : "y"));
    if (p.eye_height_min_m > p.eye_height_max_m ||
        p.eye_height_min_m - p.bob_amplitude_m < p.box_min_m.z() ||
        p.eye_height_max_m + p.bob_amplitude_m > p.box_max_m.z())
      throw InputError("xr_walk: eye height range (plus bob) must lie inside the box's z range");
    Rng rng = Rng::stream(p.seed, "trajectory.xr_walk");
    const double eye = rng.uniform(p.eye_height_min_m, p.eye_height_max_m);
    start_ = random_spot(rng, eye);
    const double t_end = p.duration_s + 5.0;  // plan a little past the end
    const double ramp_s = 1.2;

    // Heading: faces its walking direction; turns (minimum jerk) before each walk.
    double heading = rng.uniform(-std::numbers::pi, std::numbers::pi);
    heading_.add(0.0, heading);
    double t = p.rest_s + rng.uniform(0.5, 2.0);
    Vec3 here = start_;
    while (t < t_end) {
      Vec3 next = here;
      for (int tries = 0; tries < 50; ++tries) {
        next = random_spot(rng, eye);
        if ((next - here).head<2>().norm() >= 1.2) break;
      }
      const Vec3 d = next - here;
      const double dist = d.head<2>().norm();
      if (dist < 1e-6) break;
      double dh = std::atan2(d.y(), d.x()) - heading;
      dh = std::remainder(dh, 2.0 * std::numbers::pi);
      const double T_turn = std::max(0.8, 1.875 * std::abs(dh) / 1.5);  // peak <= 1.5 rad/s
      heading_.add(t, heading);
      heading += dh;
      t += T_turn;
      heading_.add(t, heading);

      Walk w;
      w.t0 = t;
      w.start = here;
      w.dir = Vec3(d.x(), d.y(), 0.0) / dist;
      w.vc = rng.uniform(p.speed_min_m_s, p.speed_max_m_s);
      w.T_ramp = ramp_s;
      w.T_cruise = dist / w.vc - ramp_s;
      if (w.T_cruise < 0.0) {  // short hop: two ramps, slower
        w.T_cruise = 0.0;
        w.vc = dist / ramp_s;
      }
      w.bob_phase = rng.uniform(0.0, 2.0 * std::numbers::pi);
      walks_.push_back(w);
      t += w.T() + rng.uniform(p.pause_min_s, p.pause_max_s);
      here = w.start + w.length() * w.dir;
    }

    // Look-around: chains of minimum-jerk moves between random targets with holds; narrower
    // while walking (the gaze stays near the path).
    auto walking_at = [&](double tt) {
      for (const Walk& w : walks_)
        if (tt >= w.t0 && tt <= w.t0 + w.T()) return true;
      return false;
    };
    auto make_chain = [&](detail::MinJerkChain& c, double max_deg, double walk_deg,
                          double peak_rate_min, double peak_rate_max) {
      double x = 0.0, tc = p.rest_s;
      c.add(0.0, 0.0);
      c.add(tc, 0.0);
      while (tc < t_end) {
        tc += rng.uniform(0.2, 1.5);  // hold
        c.add(tc, x);
        const double lim = (walking_at(tc) ? walk_deg : max_deg) * kDeg;
        const double target = rng.uniform(-lim, lim);
        const double rate = rng.uniform(peak_rate_min, peak_rate_max);
        const double T = std::max(0.5, 1.875 * std::abs(target - x) / rate);
        tc += T;
        x = target;
        c.add(tc, x);
      }
    };
    make_chain(look_yaw_, p.yaw_max_deg, 0.4 * p.yaw_max_deg, 0.6, 2.0);
    make_chain(look_pitch_, p.pitch_max_deg, 0.4 * p.pitch_max_deg, 0.4, 1.2);
    make_chain(look_roll_, p.roll_max_deg, p.roll_max_deg, 0.1, 0.4);
  }

  XrWalkParams p_;
  Vec3 start_ = Vec3::Zero();
  std::vector<Walk> walks_;
  detail::MinJerkChain heading_, look_yaw_, look_pitch_, look_roll_;
};

}  // namespace

std::unique_ptr<Trajectory> make_xr_walk(const XrWalkParams& p) {
  if (!(p.rest_s >= 2.0)) throw InputError("xr_walk: rest_s must be >= 2 s");
  if (!(p.duration_s > 0.0)) throw InputError("xr_walk: duration_s must be > 0");
  return std::make_unique<XrWalk>(p);
}

}  // namespace vifault::sim
