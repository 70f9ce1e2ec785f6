#include "vifault/vio/config.hpp"

#include <cmath>

#include "vifault/core/config_keys.hpp"

namespace vifault::vio {

const char* to_string(InitPolicy p) {
  switch (p) {
    case InitPolicy::kDynamic: return "dynamic";
    case InitPolicy::kAuto: return "auto";
    case InitPolicy::kStatic: break;
  }
  return "static";
}

InitOptions init_options(const MsckfConfig& c) {
  InitOptions o;
  o.policy = c.init_policy;
  o.static_window_s = c.static_window_s;
  o.static_rest_multiple = c.static_rest_multiple;
  o.static_still_max_px = c.static_still_max_px;
  o.static_still_min_features = c.static_still_min_features;
  o.static_init_timeout_s = c.static_init_timeout_s;
  o.dynamic_window_s = c.dynamic_window_s;
  o.dynamic_min_features = c.dynamic_min_features;
  o.dynamic_max_features = c.dynamic_max_features;
  o.dynamic_outlier_px = c.dynamic_outlier_px;
  o.dynamic_max_residual_px = c.dynamic_max_residual_px;
  o.dynamic_max_gravity_error = c.dynamic_max_gravity_error;
  o.dynamic_min_sigma_rollpitch = c.dynamic_min_sigma_rollpitch;
  o.dynamic_min_sigma_vel = c.dynamic_min_sigma_vel;
  o.init_sigma = c.init_sigma;
  o.imu_noise_scale = c.imu_noise_scale;
  o.imu_gap_max_s = c.imu_gap_max_s;
  o.min_depth_m = c.min_depth_m;
  o.max_depth_m = c.max_depth_m;
  return o;
}

LossOptions loss_options(const MsckfConfig& c) {
  LossOptions o;
  o.enabled = c.recover && c.init_policy != InitPolicy::kStatic;
  o.after_s = c.lost_after_s;
  o.gated_share = c.lost_gated_share;
  o.min_tested = c.lost_min_tested;
  o.max_speed_m_s = c.lost_max_speed_m_s;
  return o;
}

namespace {

/// Every key of MsckfConfig but `resilience`, in the order of to_json.
const ConfigKeys<MsckfConfig>& msckf_keys() {
  using C = MsckfConfig;
  const Bounds pos = Bounds::positive();
  // A duration that becomes int64 nanoseconds (s_to_ns) beside a time stamp: at most 1e9 s
  // (~31.7 years), so that neither the conversion nor the sum overflows.
  const Bounds duration = Bounds::above_to(0.0, 1e9);
  static const ConfigKeys<C> keys = [&] {
    ConfigKeys<C> k;
    k.integer("max_clones", &C::max_clones, Bounds::in(3, 40))
        .number("sigma_px", &C::sigma_px, pos, "px")
        .number("chi2_multiplier", &C::chi2_multiplier, pos)
        .integer("min_track_clones", &C::min_track_clones)
        .integer("max_features_per_update", &C::max_features_per_update, Bounds::at_least(1))
        .number("min_depth_m", &C::min_depth_m, pos, "m")
        .number("max_depth_m", &C::max_depth_m, Bounds::any(), "m")
        .number("max_triangulation_cond", &C::max_triangulation_cond, Bounds::above(1.0))
        .number("max_reprojection_px", &C::max_reprojection_px, pos, "px")
        .integer("triangulation_iterations", &C::triangulation_iterations, Bounds::at_least(1))
        .flag("fej", &C::fej)
        .integer("max_slam_landmarks", &C::max_slam_landmarks, Bounds::in(0, 200))
        .integer("slam_max_gate_failures", &C::slam_max_gate_failures, Bounds::at_least(1))
        .number("slam_max_relative_sigma", &C::slam_max_relative_sigma, pos)
        .number("imu_noise_scale", &C::imu_noise_scale, pos)
        .number("imu_gap_max_s", &C::imu_gap_max_s, duration, "s")
        .number("fallback_accel_sigma", &C::fallback_accel_sigma, pos, "m/s^2/sqrt(Hz)")
        .number("fallback_gyro_sigma", &C::fallback_gyro_sigma, pos, "rad/s/sqrt(Hz)")
        .number("max_imu_abs_gyro", &C::max_imu_abs_gyro, pos, "rad/s")
        .number("max_imu_abs_accel", &C::max_imu_abs_accel, pos, "m/s^2")
        .number("time_offset_s", &C::time_offset_s, Bounds::in(-1.0, 1.0), "s")
        .flag("estimate_time_offset", &C::estimate_time_offset)
        .number("time_offset_sigma_s", &C::time_offset_sigma_s, pos, "s")
        .number("max_time_offset_s", &C::max_time_offset_s, Bounds::above_to(0.0, 0.5), "s")
        .number("time_offset_min_rate_rad_s", &C::time_offset_min_rate_rad_s,
                Bounds::at_least(0.0), "rad/s")
        .number("time_offset_min_speed_m_s", &C::time_offset_min_speed_m_s,
                Bounds::at_least(0.0), "m/s")
        .number("static_window_s", &C::static_window_s, duration, "s")
        .number("static_init_timeout_s", &C::static_init_timeout_s,
                Bounds::in(0.0, 1e9).with_note("0: wait for rest forever"), "s")
        .choice("init_policy", &C::init_policy,
                {InitPolicy::kStatic, InitPolicy::kDynamic, InitPolicy::kAuto})
        .integer("dynamic_min_features", &C::dynamic_min_features, Bounds::at_least(3))
        .flag("recover", &C::recover)
        .number("lost_after_s", &C::lost_after_s, pos, "s")
        .number("lost_gated_share", &C::lost_gated_share, Bounds::above_to(0.0, 1.0))
        .integer("lost_min_tested", &C::lost_min_tested, Bounds::at_least(1))
        .number("lost_max_speed_m_s", &C::lost_max_speed_m_s, pos, "m/s")
        .integer("dynamic_max_features", &C::dynamic_max_features)
        .number("dynamic_window_s", &C::dynamic_window_s, duration, "s")
        .number("dynamic_outlier_px", &C::dynamic_outlier_px, pos, "px")
        .number("dynamic_max_residual_px", &C::dynamic_max_residual_px, pos, "px")
        .number("dynamic_max_gravity_error", &C::dynamic_max_gravity_error, pos)
        .number("dynamic_min_sigma_rollpitch", &C::dynamic_min_sigma_rollpitch, pos, "rad")
        .number("dynamic_min_sigma_vel", &C::dynamic_min_sigma_vel, pos, "m/s")
        .number("static_rest_multiple", &C::static_rest_multiple, pos)
        .number("static_still_max_px", &C::static_still_max_px,
                Bounds::at_least(0.0).finite_only().with_note("0: off"), "px")
        .integer("static_still_min_features", &C::static_still_min_features,
                 Bounds::at_least(3));
    // The initial sigmas (yaw about world z), keys <prefix>rollpitch, ..., <prefix>ba.
    for (auto [prefix, sig] : {std::pair{"init_sigma_", &C::init_sigma},
                               std::pair{"given_init_sigma_", &C::given_init_sigma}}) {
      const std::string p = prefix;
      const auto field = [sig = sig](double InitSigmas::*m) {
        return [sig, m](C& c) -> double& { return (c.*sig).*m; };
      };
      k.number(p + "rollpitch", field(&InitSigmas::rollpitch), pos, "rad")
          .number(p + "yaw", field(&InitSigmas::yaw), pos, "rad")
          .number(p + "pos", field(&InitSigmas::pos), pos, "m")
          .number(p + "vel", field(&InitSigmas::vel), pos, "m/s")
          .number(p + "bg", field(&InitSigmas::bg), pos, "rad/s")
          .number(p + "ba", field(&InitSigmas::ba), pos, "m/s^2");
    }
    k.number("max_position_sigma_m", &C::max_position_sigma_m, pos, "m");
    return k;
  }();
  return keys;
}

}  // namespace

std::vector<std::string> MsckfConfig::validate() const {
  std::vector<std::string> e;
  msckf_keys().check(*this, e);
  if (min_track_clones < 2 || min_track_clones > max_clones)
    e.push_back("min_track_clones must be in [2, max_clones]");
  if (!(max_depth_m > min_depth_m)) e.push_back("max_depth_m must be > min_depth_m");
  if (dynamic_max_features < dynamic_min_features)
    e.push_back("dynamic_max_features must be >= dynamic_min_features");
  if (!(dynamic_window_s < static_window_s + 2.0))
    e.push_back("dynamic_window_s must be below static_window_s + 2 s (the IMU kept)");
  for (const auto& p : resilience.validate()) e.push_back("resilience." + p);
  return e;
}

MsckfConfig parse_msckf_config(const Json& j, const std::string& source) {
  MsckfConfig c;
  JsonReader r(j, source);
  c.max_clones_given = j.is_object() && j.contains("max_clones");
  msckf_keys().read(r, c);
  if (const Json* res = r.raw("resilience")) {
    if (!res->is_object()) r.fail("resilience", "not an object, expected an object");
    c.resilience = parse_resilience_config(*res, source);
  }
  r.finish();
  throw_if_invalid(c.validate(), source, "msckf config");
  return c;
}

Json to_json(const MsckfConfig& c) {
  Json j;
  msckf_keys().write(c, j);
  j["resilience"] = to_json(c.resilience);
  return j;
}

}  // namespace vifault::vio
