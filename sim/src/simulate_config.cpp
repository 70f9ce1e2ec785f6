// SimulateConfig: strict JSON parsing, effective config, validation.
#include <cmath>
#include <cstdio>
#include <limits>

#include "vifault/core/config_keys.hpp"
#include "vifault/core/error.hpp"
#include "vifault/sim/simulate.hpp"

namespace vifault::sim {
namespace {

// Bounds that keep every simulated sample finite (what simulate writes, run and inject read
// back): far beyond any real sensor, far below overflow.
constexpr double kMaxBias = 1e3;        // |bias_init| [rad/s, m/s^2]
constexpr double kMaxScale = 1.0;       // |scale-factor error| (1: twice the true value)
constexpr double kMaxTurnOn = 1e3;      // turn-on bias sigma [rad/s, m/s^2]
constexpr double kMaxSaturation = 1e6;  // [rad/s, m/s^2]
constexpr double kMaxResolution = 1e3;  // quantization step [rad/s, m/s^2]
constexpr double kMaxVibAccel = 1e3;    // vibration RMS [m/s^2] (100 g)
constexpr double kMaxVibGyro = 1e2;     // vibration RMS [rad/s]
constexpr double kMaxPosition = 1e6;    // positions and box corners [m]
// The first IMU time: a Unix time up to 2^62 ns (year 2116), so that every later stamp of the
// longest sequence stays within int64 nanoseconds.
constexpr long long kMaxStartTimeNs = 4611686018427387904LL;

std::string fmt_g(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

void get_vec3(JsonReader& r, const std::string& key, Vec3& out, double max_abs = kMaxPosition) {
  if (!r.has(key)) return;
  std::vector<double> v;
  r.get(key, v);
  if (v.size() != 3) r.fail(key, "expected an array of 3 numbers, got " + std::to_string(v.size()));
  for (double x : v)
    if (!std::isfinite(x)) r.fail(key, "expected finite numbers");
  for (double x : v)
    if (!(std::abs(x) <= max_abs)) r.fail(key, "expected numbers with |x| <= " + fmt_g(max_abs));
  out = Vec3(v[0], v[1], v[2]);
}

Json vec3_json(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

void read_triad(JsonReader r, TriadModel& t) {
  get_vec3(r, "bias_init", t.bias_init, kMaxBias);
  r.get_in("turn_on_sigma", t.turn_on_sigma, 0.0, kMaxTurnOn);
  get_vec3(r, "scale", t.scale, kMaxScale);
  if (r.has("misalignment")) {
    std::vector<double> v;
    r.get("misalignment", v);
    if (v.size() != 6)
      r.fail("misalignment", "expected 6 numbers (xy, xz, yx, yz, zx, zy), got " +
                                 std::to_string(v.size()));
    for (std::size_t i = 0; i < 6; ++i) {
      if (!std::isfinite(v[i]) || std::abs(v[i]) > 0.1)
        r.fail("misalignment", "expected finite numbers with |x| <= 0.1 rad");
      t.misalignment[i] = v[i];
    }
  }
  r.get_in("saturation", t.saturation, 0.0, kMaxSaturation);
  r.get_in("resolution", t.resolution, 0.0, kMaxResolution);
  r.finish();
}

Json triad_json(const TriadModel& t) {
  Json j;
  j["bias_init"] = vec3_json(t.bias_init);
  j["turn_on_sigma"] = t.turn_on_sigma;
  j["scale"] = vec3_json(t.scale);
  j["misalignment"] = Json::array();
  for (double x : t.misalignment) j["misalignment"].push_back(x);
  j["saturation"] = t.saturation;
  j["resolution"] = t.resolution;
  return j;
}

// Key "rig": the Kalibr folder, relative to base_dir; its IMU rate and noise become the
// config's (check_rig_imu refuses an "imu" block that says otherwise).
void read_rig(JsonReader& r, const std::filesystem::path& base_dir, SimulateConfig& c) {
  r.get("rig", c.rig);
  if (c.rig.empty()) return;
  if (!base_dir.empty() && std::filesystem::path(c.rig).is_relative())
    c.rig = (base_dir / c.rig).string();
  c.rig_calib = read_kalibr_rig(c.rig);
  c.imu.rate_hz = c.rig_calib->imu.rate_hz;
  c.imu.noise = c.rig_calib->imu.noise;
}

void check_rig_imu(JsonReader& m, const SimulateConfig& c) {
  const ImuCalib& ri = c.rig_calib->imu;
  if (c.imu.rate_hz != ri.rate_hz)
    m.fail("rate_hz", "differs from the rig's imu.yaml update_rate " + fmt_g(ri.rate_hz));
  const ImuNoise& a = c.imu.noise;
  const ImuNoise& b = ri.noise;
  if (a.gyro_noise_density != b.gyro_noise_density || a.gyro_random_walk != b.gyro_random_walk ||
      a.accel_noise_density != b.accel_noise_density || a.accel_random_walk != b.accel_random_walk)
    m.fail("noise", "differs from the rig's imu.yaml noise densities and random walks");
}

}  // namespace

namespace {

void read_xr_walk(JsonReader x, XrWalkParams& w) {
  x.get_in("margin_m", w.margin_m, 0.0, 10.0);
  x.get_in("rest_s", w.rest_s, 2.0, 3600.0);
  x.get_in("eye_height_min_m", w.eye_height_min_m, 0.0, 10.0);
  x.get_in("eye_height_max_m", w.eye_height_max_m, 0.0, 10.0);
  x.get_in("speed_min_m_s", w.speed_min_m_s, 0.05, 3.0);
  x.get_in("speed_max_m_s", w.speed_max_m_s, 0.05, 3.0);
  x.get_in("pause_min_s", w.pause_min_s, 0.0, 600.0);
  x.get_in("pause_max_s", w.pause_max_s, 0.0, 600.0);
  x.get_in("yaw_max_deg", w.yaw_max_deg, 0.0, 90.0);
  x.get_in("pitch_max_deg", w.pitch_max_deg, 0.0, 60.0);
  x.get_in("roll_max_deg", w.roll_max_deg, 0.0, 30.0);
  x.get_in("bob_amplitude_m", w.bob_amplitude_m, 0.0, 0.2);
  x.get_in("step_frequency_hz", w.step_frequency_hz, 0.1, 5.0);
  x.get_in("sway_amplitude_m", w.sway_amplitude_m, 0.0, 0.2);
  x.finish();
}

void read_circle(JsonReader x, CircleParams& circle) {
  get_vec3(x, "center_m", circle.center_m);
  x.get_in("radius_m", circle.radius_m, 1e-3, 1e3);
  x.get_in("period_s", circle.period_s, 0.1, 1e5);
  x.get_in("pitch_amplitude_deg", circle.pitch_amplitude_deg, 0.0, 80.0);
  x.get_in("pitch_period_s", circle.pitch_period_s, 0.1, 1e5);
  x.finish();
}

void read_static(JsonReader x, TrajectoryConfig& tc) {
  get_vec3(x, "position_m", tc.static_position_m);
  x.get_in("yaw_deg", tc.static_yaw_deg, -360.0, 360.0);
  x.finish();
}

/// Key `trajectory`; a relative `file` is taken against base_dir.
void read_trajectory(JsonReader t, const std::filesystem::path& base_dir, TrajectoryConfig& tc) {
  t.get_enum("type", tc.type, {"xr_walk", "file", "circle", "static"});
  t.get("file", tc.file);
  if (!tc.file.empty() && !base_dir.empty() && std::filesystem::path(tc.file).is_relative())
    tc.file = (base_dir / tc.file).string();
  {
    JsonReader x = t.child("fit");
    x.get_enum("method", tc.fit.method, {"smooth", "interpolate"});
    x.get_in("position_noise_m", tc.fit.position_noise_m, 0.0, 1.0);
    x.get_in("rotation_noise_deg", tc.fit.rotation_noise_deg, 0.0, 10.0);
    x.get_in("knot_spacing_s", tc.fit.knot_spacing_s, 0.0, 60.0);
    x.finish();
  }
  unsigned long long s = tc.seed;
  t.get("seed", s);
  tc.seed = s;
  t.get_in("start_s", tc.start_s, 0.0, 86400.0);
  XrWalkParams& w = tc.xr_walk;
  get_vec3(t, "box_min_m", w.box_min_m);
  get_vec3(t, "box_max_m", w.box_max_m);
  read_xr_walk(t.child("xr_walk"), w);
  read_circle(t.child("circle"), tc.circle);
  read_static(t.child("static"), tc);
  t.finish();
}

/// Key `imu`, checked against the rig's imu.yaml where a rig is given.
void read_imu(JsonReader m, SimulateConfig& c) {
  m.get_in("rate_hz", c.imu.rate_hz, 1.0, 10000.0);
  {
    JsonReader n = m.child("noise");
    n.get_in("gyro_noise_density", c.imu.noise.gyro_noise_density, 0.0, 1.0);
    n.get_in("gyro_random_walk", c.imu.noise.gyro_random_walk, 0.0, 1.0);
    n.get_in("accel_noise_density", c.imu.noise.accel_noise_density, 0.0, 10.0);
    n.get_in("accel_random_walk", c.imu.noise.accel_random_walk, 0.0, 10.0);
    n.finish();
  }
  m.get("white_noise", c.imu.white_noise);
  m.get("bias_walk", c.imu.bias_walk);
  read_triad(m.child("gyro"), c.imu.gyro);
  read_triad(m.child("accel"), c.imu.accel);
  {
    JsonReader v = m.child("vibration");
    ImuModel::Vibration& vib = c.imu.vibration;
    v.get_in("accel_rms_m_s2", vib.accel_rms, 0.0, kMaxVibAccel);
    v.get_in("gyro_rms_rad_s", vib.gyro_rms, 0.0, kMaxVibGyro);
    v.get("frequency_hz", vib.frequency_hz);  // ranges in validate(): they depend on rate_hz
    v.get("bandwidth_hz", vib.bandwidth_hz);
    v.finish();
  }
  if (c.rig_calib) check_rig_imu(m, c);
  m.finish();
}

}  // namespace

SimulateConfig parse_simulate_config(const Json& j, const std::string& source,
                                     const std::filesystem::path& base_dir) {
  SimulateConfig c;
  JsonReader r(j, source);
  r.get_in("duration_s", c.duration_s, kMinDurationS, kMaxDurationS);
  {
    unsigned long long s = c.seed;
    r.get("seed", s);
    c.seed = s;
  }
  {
    long long t = c.start_time_ns;
    r.get("start_time_ns", t);
    if (t < 0 || t > kMaxStartTimeNs)
      r.fail("start_time_ns", "expected a time in ns from 0 to 2^62 (4611686018427387904)");
    c.start_time_ns = t;
  }
  read_rig(r, base_dir, c);
  read_trajectory(r.child("trajectory"), base_dir, c.trajectory);
  read_imu(r.child("imu"), c);
  {
    JsonReader cam = r.child("camera");
    cam.get_in("rate_hz", c.camera_rate_hz, 0.1, 1000.0);
    cam.finish();
  }
  if (const Json* rj = r.raw("render")) {
    if (!rj->is_object()) r.fail("render", "expected an object, got " + rj->dump());
    c.render = *rj;
  }
  r.finish();
  require_valid(c, source);
  return c;
}

SimulateConfig load_simulate_config(const std::filesystem::path& file) {
  return parse_simulate_config(load_json_file(file), file.string(), file.parent_path());
}

Json to_json(const SimulateConfig& c) {
  Json j;
  j["duration_s"] = c.duration_s;
  j["seed"] = c.seed;
  j["start_time_ns"] = c.start_time_ns;
  const TrajectoryConfig& tc = c.trajectory;
  const XrWalkParams& w = tc.xr_walk;
  Json t;
  t["type"] = tc.type;
  t["file"] = tc.file;
  t["fit"] = {{"method", tc.fit.method},
              {"position_noise_m", tc.fit.position_noise_m},
              {"rotation_noise_deg", tc.fit.rotation_noise_deg},
              {"knot_spacing_s", tc.fit.knot_spacing_s}};
  t["seed"] = tc.seed;
  t["start_s"] = tc.start_s;
  t["box_min_m"] = vec3_json(w.box_min_m);
  t["box_max_m"] = vec3_json(w.box_max_m);
  t["xr_walk"] = {{"margin_m", w.margin_m},
                  {"rest_s", w.rest_s},
                  {"eye_height_min_m", w.eye_height_min_m},
                  {"eye_height_max_m", w.eye_height_max_m},
                  {"speed_min_m_s", w.speed_min_m_s},
                  {"speed_max_m_s", w.speed_max_m_s},
                  {"pause_min_s", w.pause_min_s},
                  {"pause_max_s", w.pause_max_s},
                  {"yaw_max_deg", w.yaw_max_deg},
                  {"pitch_max_deg", w.pitch_max_deg},
                  {"roll_max_deg", w.roll_max_deg},
                  {"bob_amplitude_m", w.bob_amplitude_m},
                  {"step_frequency_hz", w.step_frequency_hz},
                  {"sway_amplitude_m", w.sway_amplitude_m}};
  t["circle"] = {{"center_m", vec3_json(tc.circle.center_m)},
                 {"radius_m", tc.circle.radius_m},
                 {"period_s", tc.circle.period_s},
                 {"pitch_amplitude_deg", tc.circle.pitch_amplitude_deg},
                 {"pitch_period_s", tc.circle.pitch_period_s}};
  t["static"] = {{"position_m", vec3_json(tc.static_position_m)}, {"yaw_deg", tc.static_yaw_deg}};
  j["trajectory"] = t;
  Json m;
  m["rate_hz"] = c.imu.rate_hz;
  m["noise"] = {{"gyro_noise_density", c.imu.noise.gyro_noise_density},
                {"gyro_random_walk", c.imu.noise.gyro_random_walk},
                {"accel_noise_density", c.imu.noise.accel_noise_density},
                {"accel_random_walk", c.imu.noise.accel_random_walk}};
  m["white_noise"] = c.imu.white_noise;
  m["bias_walk"] = c.imu.bias_walk;
  m["gyro"] = triad_json(c.imu.gyro);
  m["accel"] = triad_json(c.imu.accel);
  const ImuModel::Vibration& vib = c.imu.vibration;
  m["vibration"] = {{"accel_rms_m_s2", vib.accel_rms},
                    {"gyro_rms_rad_s", vib.gyro_rms},
                    {"frequency_hz", vib.frequency_hz},
                    {"bandwidth_hz", vib.bandwidth_hz}};
  j["imu"] = m;
  j["camera"] = {{"rate_hz", c.camera_rate_hz}};
  if (!c.rig.empty()) j["rig"] = c.rig;  // absent by default: the default config's bytes stay
  j["render"] = c.render;
  return j;
}

std::vector<std::string> SimulateConfig::validate() const {
  std::vector<std::string> problems;
  auto add = [&](const std::string& s) { problems.push_back(s); };
  const XrWalkParams& w = trajectory.xr_walk;
  for (int i = 0; i < 3; ++i)
    if (!(w.box_min_m[i] < w.box_max_m[i]))
      add("key 'trajectory.box_min_m' must be below 'trajectory.box_max_m' on every axis");
  if (w.eye_height_min_m > w.eye_height_max_m)
    add("key 'trajectory.xr_walk.eye_height_min_m' exceeds 'eye_height_max_m'");
  if (w.speed_min_m_s > w.speed_max_m_s)
    add("key 'trajectory.xr_walk.speed_min_m_s' exceeds 'speed_max_m_s'");
  if (w.pause_min_s > w.pause_max_s)
    add("key 'trajectory.xr_walk.pause_min_s' exceeds 'pause_max_s'");
  if (trajectory.type == "xr_walk" &&
      (w.eye_height_min_m - w.bob_amplitude_m < w.box_min_m.z() ||
       w.eye_height_max_m + w.bob_amplitude_m > w.box_max_m.z()))
    add("keys 'trajectory.xr_walk.eye_height_*_m' (plus bob) must lie inside the box's z range");
  if (trajectory.type == "file" && trajectory.file.empty())
    add("key 'trajectory.file' must name a TUM or EuRoC ground-truth file for type 'file'");
  if (!(imu.rate_hz > 0.0)) add("key 'imu.rate_hz' must be > 0");
  for (const auto& p : vibration_problems(imu)) add(p);
  if (!(camera_rate_hz > 0.0)) {
    add("key 'camera.rate_hz' must be > 0");
  } else if (imu.rate_hz > 0.0 && camera_rate_hz > imu.rate_hz) {
    add("key 'camera.rate_hz' must not exceed 'imu.rate_hz'");
  }
  if (!(duration_s > 0.0)) add("key 'duration_s' must be > 0");
  // The whole sequence is held in memory (~200 bytes per IMU sample with its ground truth):
  // beyond 2^27 samples (7 days at 200 Hz, ~27 GB) it cannot be, and would fail mid-way.
  if (duration_s > 0.0 && imu.rate_hz > 0.0 && !(duration_s * imu.rate_hz <= kMaxImuSamples))
    add("keys 'duration_s' and 'imu.rate_hz' give " + std::to_string(duration_s * imu.rate_hz) +
        " IMU samples, at most 134217728 (7 days at 200 Hz)");
  return problems;
}

void require_valid(const SimulateConfig& c, const std::string& source) {
  throw_if_invalid(c.validate(), source, "simulate config");
}

}  // namespace vifault::sim
