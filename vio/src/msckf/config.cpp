#include "vifault/vio/config.hpp"

#include <cmath>
#include <sstream>

#include "vifault/core/error.hpp"

namespace vifault::vio {

namespace {

/// Calls f(field, prefix + name) for the six sigmas, in the order of the JSON keys.
template <class S, class F>
void for_each_init_sigma(S& s, const std::string& prefix, F f) {
  f(s.rollpitch, prefix + "rollpitch");
  f(s.yaw, prefix + "yaw");
  f(s.pos, prefix + "pos");
  f(s.vel, prefix + "vel");
  f(s.bg, prefix + "bg");
  f(s.ba, prefix + "ba");
}

}  // namespace

std::vector<std::string> MsckfConfig::validate() const {
  std::vector<std::string> e;
  auto pos = [&](double v, const char* k) {
    if (!(v > 0.0)) e.push_back(std::string(k) + " must be > 0");
  };
  // A duration that becomes int64 nanoseconds (s_to_ns) beside a time stamp: at most 1e9 s
  // (~31.7 years), so that neither the conversion nor the sum overflows.
  auto seconds = [&](double v, const char* k) {
    if (!(v <= 1e9)) e.push_back(std::string(k) + " must be at most 1e9 s");
  };
  seconds(imu_gap_max_s, "imu_gap_max_s");
  seconds(static_window_s, "static_window_s");
  seconds(static_init_timeout_s, "static_init_timeout_s");
  seconds(dynamic_window_s, "dynamic_window_s");
  if (max_clones < 3 || max_clones > 40) e.push_back("max_clones must be in [3, 40]");
  if (min_track_clones < 2 || min_track_clones > max_clones)
    e.push_back("min_track_clones must be in [2, max_clones]");
  if (max_features_per_update < 1) e.push_back("max_features_per_update must be >= 1");
  if (max_slam_landmarks < 0 || max_slam_landmarks > 200)
    e.push_back("max_slam_landmarks must be in [0, 200]");
  if (slam_max_gate_failures < 1) e.push_back("slam_max_gate_failures must be >= 1");
  pos(slam_max_relative_sigma, "slam_max_relative_sigma");
  if (triangulation_iterations < 1) e.push_back("triangulation_iterations must be >= 1");
  pos(sigma_px, "sigma_px");
  pos(chi2_multiplier, "chi2_multiplier");
  pos(min_depth_m, "min_depth_m");
  if (!(max_depth_m > min_depth_m)) e.push_back("max_depth_m must be > min_depth_m");
  if (!(max_triangulation_cond > 1.0)) e.push_back("max_triangulation_cond must be > 1");
  pos(max_reprojection_px, "max_reprojection_px");
  pos(imu_noise_scale, "imu_noise_scale");
  pos(imu_gap_max_s, "imu_gap_max_s");
  pos(fallback_accel_sigma, "fallback_accel_sigma");
  pos(fallback_gyro_sigma, "fallback_gyro_sigma");
  pos(max_imu_abs_gyro, "max_imu_abs_gyro");
  pos(max_imu_abs_accel, "max_imu_abs_accel");
  if (!(std::abs(time_offset_s) <= 1.0)) e.push_back("time_offset_s must be in [-1, 1] s");
  pos(time_offset_sigma_s, "time_offset_sigma_s");
  if (!(max_time_offset_s > 0.0 && max_time_offset_s <= 0.5))
    e.push_back("max_time_offset_s must be in (0, 0.5] s");
  if (!(time_offset_min_rate_rad_s >= 0.0)) e.push_back("time_offset_min_rate_rad_s must be >= 0");
  if (!(time_offset_min_speed_m_s >= 0.0)) e.push_back("time_offset_min_speed_m_s must be >= 0");
  pos(static_window_s, "static_window_s");
  if (!(static_init_timeout_s >= 0.0 && std::isfinite(static_init_timeout_s)))
    e.push_back("static_init_timeout_s must be >= 0 (0: wait for rest forever)");
  pos(static_rest_multiple, "static_rest_multiple");
  if (!(static_still_max_px >= 0.0 && std::isfinite(static_still_max_px)))
    e.push_back("static_still_max_px must be >= 0 (0: off)");
  if (static_still_min_features < 3) e.push_back("static_still_min_features must be >= 3");
  if (init_policy != "static" && init_policy != "dynamic" && init_policy != "auto")
    e.push_back("init_policy must be \"static\", \"dynamic\" or \"auto\", got \"" + init_policy +
                "\"");
  if (dynamic_min_features < 3) e.push_back("dynamic_min_features must be >= 3");
  if (dynamic_max_features < dynamic_min_features)
    e.push_back("dynamic_max_features must be >= dynamic_min_features");
  pos(dynamic_window_s, "dynamic_window_s");
  if (!(dynamic_window_s < static_window_s + 2.0))
    e.push_back("dynamic_window_s must be below static_window_s + 2 s (the IMU kept)");
  pos(lost_after_s, "lost_after_s");
  pos(lost_max_speed_m_s, "lost_max_speed_m_s");
  if (lost_min_tested < 1) e.push_back("lost_min_tested must be >= 1");
  if (!(lost_gated_share > 0.0 && lost_gated_share <= 1.0))
    e.push_back("lost_gated_share must be in (0, 1]");
  pos(dynamic_outlier_px, "dynamic_outlier_px");
  pos(dynamic_max_residual_px, "dynamic_max_residual_px");
  pos(dynamic_max_gravity_error, "dynamic_max_gravity_error");
  pos(dynamic_min_sigma_rollpitch, "dynamic_min_sigma_rollpitch");
  pos(dynamic_min_sigma_vel, "dynamic_min_sigma_vel");
  for_each_init_sigma(init_sigma, "init_sigma_",
                      [&](double v, const std::string& k) { pos(v, k.c_str()); });
  for_each_init_sigma(given_init_sigma, "given_init_sigma_",
                      [&](double v, const std::string& k) { pos(v, k.c_str()); });
  pos(max_position_sigma_m, "max_position_sigma_m");
  for (const auto& p : resilience.validate()) e.push_back("resilience." + p);
  return e;
}

MsckfConfig parse_msckf_config(const Json& j, const std::string& source) {
  MsckfConfig c;
  JsonReader r(j, source);
  c.max_clones_given = j.is_object() && j.contains("max_clones");
  r.get_in("max_clones", c.max_clones, 3, 40);
  r.get("sigma_px", c.sigma_px);
  r.get("chi2_multiplier", c.chi2_multiplier);
  r.get("min_track_clones", c.min_track_clones);
  r.get("max_features_per_update", c.max_features_per_update);
  r.get("min_depth_m", c.min_depth_m);
  r.get("max_depth_m", c.max_depth_m);
  r.get("max_triangulation_cond", c.max_triangulation_cond);
  r.get("max_reprojection_px", c.max_reprojection_px);
  r.get("triangulation_iterations", c.triangulation_iterations);
  r.get("fej", c.fej);
  r.get("max_slam_landmarks", c.max_slam_landmarks);
  r.get("slam_max_gate_failures", c.slam_max_gate_failures);
  r.get("slam_max_relative_sigma", c.slam_max_relative_sigma);
  r.get("imu_noise_scale", c.imu_noise_scale);
  r.get("imu_gap_max_s", c.imu_gap_max_s);
  r.get("fallback_accel_sigma", c.fallback_accel_sigma);
  r.get("fallback_gyro_sigma", c.fallback_gyro_sigma);
  r.get("max_imu_abs_gyro", c.max_imu_abs_gyro);
  r.get("max_imu_abs_accel", c.max_imu_abs_accel);
  r.get("time_offset_s", c.time_offset_s);
  r.get("estimate_time_offset", c.estimate_time_offset);
  r.get("time_offset_sigma_s", c.time_offset_sigma_s);
  r.get("max_time_offset_s", c.max_time_offset_s);
  r.get("time_offset_min_rate_rad_s", c.time_offset_min_rate_rad_s);
  r.get("time_offset_min_speed_m_s", c.time_offset_min_speed_m_s);
  r.get("static_window_s", c.static_window_s);
  r.get("static_init_timeout_s", c.static_init_timeout_s);
  r.get("static_rest_multiple", c.static_rest_multiple);
  r.get("static_still_max_px", c.static_still_max_px);
  r.get("static_still_min_features", c.static_still_min_features);
  r.get_enum("init_policy", c.init_policy, {"static", "dynamic", "auto"});
  r.get("dynamic_min_features", c.dynamic_min_features);
  r.get("recover", c.recover);
  r.get("lost_after_s", c.lost_after_s);
  r.get("lost_gated_share", c.lost_gated_share);
  r.get("lost_min_tested", c.lost_min_tested);
  r.get("lost_max_speed_m_s", c.lost_max_speed_m_s);
  r.get("dynamic_max_features", c.dynamic_max_features);
  r.get("dynamic_window_s", c.dynamic_window_s);
  r.get("dynamic_outlier_px", c.dynamic_outlier_px);
  r.get("dynamic_max_residual_px", c.dynamic_max_residual_px);
  r.get("dynamic_max_gravity_error", c.dynamic_max_gravity_error);
  r.get("dynamic_min_sigma_rollpitch", c.dynamic_min_sigma_rollpitch);
  r.get("dynamic_min_sigma_vel", c.dynamic_min_sigma_vel);
  for_each_init_sigma(c.init_sigma, "init_sigma_",
                      [&](double& v, const std::string& k) { r.get(k.c_str(), v); });
  for_each_init_sigma(c.given_init_sigma, "given_init_sigma_",
                      [&](double& v, const std::string& k) { r.get(k.c_str(), v); });
  r.get("max_position_sigma_m", c.max_position_sigma_m);
  if (const Json* res = r.raw("resilience")) {
    if (!res->is_object()) r.fail("resilience", "not an object, expected an object");
    c.resilience = parse_resilience_config(*res, source);
  }
  r.finish();
  const auto errs = c.validate();
  if (!errs.empty()) {
    std::ostringstream os;
    os << source << ": invalid msckf config:";
    for (const auto& s : errs) os << " " << s << ";";
    throw InputError(os.str());
  }
  return c;
}

Json to_json(const MsckfConfig& c) {
  Json j;
  j["max_clones"] = c.max_clones;
  j["sigma_px"] = c.sigma_px;
  j["chi2_multiplier"] = c.chi2_multiplier;
  j["min_track_clones"] = c.min_track_clones;
  j["max_features_per_update"] = c.max_features_per_update;
  j["min_depth_m"] = c.min_depth_m;
  j["max_depth_m"] = c.max_depth_m;
  j["max_triangulation_cond"] = c.max_triangulation_cond;
  j["max_reprojection_px"] = c.max_reprojection_px;
  j["triangulation_iterations"] = c.triangulation_iterations;
  j["fej"] = c.fej;
  j["max_slam_landmarks"] = c.max_slam_landmarks;
  j["slam_max_gate_failures"] = c.slam_max_gate_failures;
  j["slam_max_relative_sigma"] = c.slam_max_relative_sigma;
  j["imu_noise_scale"] = c.imu_noise_scale;
  j["imu_gap_max_s"] = c.imu_gap_max_s;
  j["fallback_accel_sigma"] = c.fallback_accel_sigma;
  j["fallback_gyro_sigma"] = c.fallback_gyro_sigma;
  j["max_imu_abs_gyro"] = c.max_imu_abs_gyro;
  j["max_imu_abs_accel"] = c.max_imu_abs_accel;
  j["time_offset_s"] = c.time_offset_s;
  j["estimate_time_offset"] = c.estimate_time_offset;
  j["time_offset_sigma_s"] = c.time_offset_sigma_s;
  j["max_time_offset_s"] = c.max_time_offset_s;
  j["time_offset_min_rate_rad_s"] = c.time_offset_min_rate_rad_s;
  j["time_offset_min_speed_m_s"] = c.time_offset_min_speed_m_s;
  j["static_window_s"] = c.static_window_s;
  j["static_init_timeout_s"] = c.static_init_timeout_s;
  j["init_policy"] = c.init_policy;
  j["dynamic_min_features"] = c.dynamic_min_features;
  j["recover"] = c.recover;
  j["lost_after_s"] = c.lost_after_s;
  j["lost_gated_share"] = c.lost_gated_share;
  j["lost_min_tested"] = c.lost_min_tested;
  j["lost_max_speed_m_s"] = c.lost_max_speed_m_s;
  j["dynamic_max_features"] = c.dynamic_max_features;
  j["dynamic_window_s"] = c.dynamic_window_s;
  j["dynamic_outlier_px"] = c.dynamic_outlier_px;
  j["dynamic_max_residual_px"] = c.dynamic_max_residual_px;
  j["dynamic_max_gravity_error"] = c.dynamic_max_gravity_error;
  j["dynamic_min_sigma_rollpitch"] = c.dynamic_min_sigma_rollpitch;
  j["dynamic_min_sigma_vel"] = c.dynamic_min_sigma_vel;
  j["static_rest_multiple"] = c.static_rest_multiple;
  j["static_still_max_px"] = c.static_still_max_px;
  j["static_still_min_features"] = c.static_still_min_features;
  for_each_init_sigma(c.init_sigma, "init_sigma_",
                      [&](double v, const std::string& k) { j[k] = v; });
  for_each_init_sigma(c.given_init_sigma, "given_init_sigma_",
                      [&](double v, const std::string& k) { j[k] = v; });
  j["max_position_sigma_m"] = c.max_position_sigma_m;
  j["resilience"] = to_json(c.resilience);
  return j;
}

}  // namespace vifault::vio
