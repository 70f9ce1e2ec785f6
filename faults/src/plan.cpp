#include "vifault/faults/plan.hpp"

#include <algorithm>
#include <limits>
#include <cmath>
#include <functional>
#include <map>
#include <set>

#include "vifault/core/error.hpp"

namespace vifault::faults {

namespace {

struct TypeInfo {
  FaultType type;
  const char* name;
  std::vector<std::string> keys;  ///< severity keys allowed for this type (besides the common)
};

const std::vector<TypeInfo>& type_table() {
  static const std::vector<TypeInfo> t = {
      {FaultType::kCameraDrop, "camera_drop", {"streams"}},
      {FaultType::kCameraRandomDrop, "camera_random_drop", {"streams", "probability", "independent"}},
      {FaultType::kCameraNoise, "camera_noise", {"streams", "sigma"}},
      {FaultType::kCameraOcclusion,
       "camera_occlusion",
       {"streams", "fraction", "blobs", "mode", "value", "blur_sigma_px", "per_frame"}},
      {FaultType::kCameraExposure, "camera_exposure", {"streams", "gain", "offset"}},
      {FaultType::kCameraBlur,
       "camera_blur",
       {"streams", "kernel", "length_px", "angle_deg", "radius_px"}},
      {FaultType::kCameraFreeze, "camera_freeze", {"streams"}},
      {FaultType::kCameraDesync, "camera_desync", {"streams", "lag_frames"}},
      {FaultType::kCameraTimeOffset, "camera_time_offset", {"offset_s"}},
      {FaultType::kCameraJitter, "camera_jitter", {"sigma_s"}},
      {FaultType::kImuNoise, "imu_noise", {"streams", "factor", "sensors"}},
      {FaultType::kImuScale, "imu_scale", {"streams", "factor", "sensors"}},
      {FaultType::kImuDropout, "imu_dropout", {"streams"}},
      {FaultType::kImuBiasDrift, "imu_bias_drift", {"streams", "gyro_rate", "accel_rate"}},
      {FaultType::kImuSaturation, "imu_saturation", {"streams", "gyro_limit", "accel_limit"}},
      {FaultType::kImuSpike,
       "imu_spike",
       {"streams", "probability", "gyro_magnitude", "accel_magnitude"}},
      {FaultType::kImuFreeze, "imu_freeze", {"streams", "sensors"}},
      {FaultType::kImuBiasStep, "imu_bias_step", {"streams", "gyro_offset", "accel_offset"}},
      {FaultType::kImuTimeOffset, "imu_time_offset", {"streams", "offset_s"}},
      {FaultType::kImuJitter, "imu_jitter", {"streams", "sigma_s"}},
  };
  return t;
}

const TypeInfo& info(FaultType t) {
  for (const auto& i : type_table())
    if (i.type == t) return i;
  throw std::logic_error("unknown fault type");
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

/// Collects InputErrors so one exception can list every problem of a plan.
struct Problems {
  std::vector<std::string> list;
  void run(const std::function<void()>& f) {
    try {
      f();
    } catch (const InputError& e) {
      list.emplace_back(e.what());
    }
  }
  void throw_if_any(const std::string& source) const {
    if (list.empty()) return;
    std::string msg = list.size() == 1 ? list.front()
                                       : source + ": " + std::to_string(list.size()) +
                                             " problems in the fault plan:\n  " +
                                             join(list, "\n  ");
    throw InputError(msg);
  }
};

bool valid_id(const std::string& id) {
  if (id.empty()) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

// A number or an [x, y, z] array (a number applies to all three axes).
void get_vec3(JsonReader& r, const std::string& key, Vec3& out) {
  const Json* v = r.raw(key);
  if (!v) return;
  if (v->is_number()) {
    const double x = v->get<double>();
    if (!std::isfinite(x)) r.fail(key, "expected a finite number");
    out = Vec3::Constant(x);
  } else if (v->is_array() && v->size() == 3 &&
             std::all_of(v->begin(), v->end(), [](const Json& e) { return e.is_number(); })) {
    for (int i = 0; i < 3; ++i) out[i] = (*v)[static_cast<std::size_t>(i)].get<double>();
    if (!out.allFinite()) r.fail(key, "expected finite numbers");
  } else {
    r.fail(key, "expected a number or an array [x, y, z], got " + v->dump());
  }
}

void require(JsonReader& r, const std::string& key, const std::string& what) {
  if (!r.has(key)) r.fail(key, "missing; " + what);
}

void parse_start(JsonReader& r, FaultSpec& f, bool camera) {
  require(r, "start", "expected {\"frame\": N}, {\"sample\": N} or {\"time_s\": x}");
  JsonReader s = r.child("start");
  const int n = int(s.has("frame")) + int(s.has("sample")) + int(s.has("time_s"));
  if (n != 1 || s.json().size() != 1)
    r.fail("start", "expected exactly one of {\"frame\": N}, {\"sample\": N}, {\"time_s\": x}, got " +
                        s.json().dump());
  if (s.has("frame")) {
    if (!camera)
      s.fail("frame", "a camera frame index given for an IMU fault; use 'sample' or 'time_s'");
    f.start.kind = FaultStart::Kind::kFrame;
    s.get("frame", f.start.index);
    if (f.start.index < 0) s.fail("frame", "must be >= 0");
  } else if (s.has("sample")) {
    if (camera)
      s.fail("sample", "an IMU sample index given for a camera fault; use 'frame' or 'time_s'");
    f.start.kind = FaultStart::Kind::kSample;
    s.get("sample", f.start.index);
    if (f.start.index < 0) s.fail("sample", "must be >= 0");
  } else {
    f.start.kind = FaultStart::Kind::kTime;
    s.get("time_s", f.start.time_s);
    if (f.start.time_s < 0.0) s.fail("time_s", "must be >= 0 (seconds from the sequence start)");
  }
  s.finish();
}

void parse_duration(JsonReader& r, FaultSpec& f, bool camera) {
  require(r, "duration",
          "expected {\"frames\": N}, {\"samples\": N}, {\"time_s\": x} or \"end\"");
  const Json& d = *r.raw("duration");
  if (d.is_string()) {
    if (d.get<std::string>() != "end")
      r.fail("duration", "expected \"end\" or an object, got " + d.dump());
    f.duration.kind = FaultDuration::Kind::kEnd;
    return;
  }
  if (!d.is_object())
    r.fail("duration", "expected {\"frames\": N}, {\"samples\": N}, {\"time_s\": x} or \"end\"");
  JsonReader s(d, r.source(), r.key_path("duration"));
  if (d.size() != 1 || !(s.has("frames") || s.has("samples") || s.has("time_s")))
    r.fail("duration", "expected exactly one of frames, samples, time_s, got " + d.dump());
  if (s.has("frames")) {
    if (!camera)
      s.fail("frames", "a camera frame count given for an IMU fault; use 'samples' or 'time_s'");
    f.duration.kind = FaultDuration::Kind::kFrames;
    s.get("frames", f.duration.count);
    if (f.duration.count < 1) s.fail("frames", "must be >= 1");
  } else if (s.has("samples")) {
    if (camera)
      s.fail("samples", "an IMU sample count given for a camera fault; use 'frames' or 'time_s'");
    f.duration.kind = FaultDuration::Kind::kSamples;
    s.get("samples", f.duration.count);
    if (f.duration.count < 1) s.fail("samples", "must be >= 1");
  } else {
    f.duration.kind = FaultDuration::Kind::kTime;
    s.get("time_s", f.duration.time_s);
    if (!(f.duration.time_s > 0.0)) s.fail("time_s", "must be > 0");
  }
  s.finish();
}

void parse_streams(JsonReader& r, FaultSpec& f, bool camera) {
  const Json* v = r.raw("streams");
  if (!v) return;
  if (!v->is_array() || v->empty())
    r.fail("streams", std::string("expected a non-empty array of ") +
                          (camera ? "\"cam0\", \"cam1\"" : "\"imu\""));
  if (camera) f.cam0 = f.cam1 = false;
  for (const auto& e : *v) {
    const std::string s = e.is_string() ? e.get<std::string>() : e.dump();
    if (camera && s == "cam0") {
      f.cam0 = true;
    } else if (camera && s == "cam1") {
      f.cam1 = true;
    } else if (!camera && s == "imu") {
    } else {
      r.fail("streams", "'" + s + "' is not a stream of a " +
                            std::string(camera ? "camera" : "IMU") + " fault, expected " +
                            (camera ? "\"cam0\" and/or \"cam1\"" : "\"imu\""));
    }
  }
}

void parse_sensors(JsonReader& r, FaultSpec& f) {
  const Json* v = r.raw("sensors");
  if (!v) return;
  if (!v->is_array() || v->empty())
    r.fail("sensors", "expected a non-empty array of \"gyro\", \"accel\"");
  f.gyro = f.accel = false;
  for (const auto& e : *v) {
    const std::string s = e.is_string() ? e.get<std::string>() : e.dump();
    if (s == "gyro") {
      f.gyro = true;
    } else if (s == "accel") {
      f.accel = true;
    } else {
      r.fail("sensors", "'" + s + "' is not valid, expected \"gyro\" and/or \"accel\"");
    }
  }
}

void parse_severity(JsonReader& r, FaultSpec& f, Problems& p) {
  auto run = [&](const std::function<void()>& fn) { p.run(fn); };
  switch (f.type) {
    case FaultType::kCameraDrop:
    case FaultType::kCameraFreeze:
    case FaultType::kImuDropout:
      break;
    case FaultType::kCameraRandomDrop:
      run([&] {
        require(r, "probability", "the drop probability per frame in [0, 1]");
        r.get_in("probability", f.probability, 0.0, 1.0);
      });
      run([&] { r.get("independent", f.independent); });
      break;
    case FaultType::kCameraNoise:
      run([&] {
        require(r, "sigma", "the noise std in grey levels (>= 0)");
        r.get("sigma", f.sigma);
        if (f.sigma < 0.0) r.fail("sigma", "negative sigma " + std::to_string(f.sigma) + ", expected >= 0");
      });
      break;
    case FaultType::kCameraOcclusion:
      run([&] {
        r.get("fraction", f.fraction);
        if (!(f.fraction > 0.0 && f.fraction <= 1.0)) r.fail("fraction", "expected 0 < fraction <= 1");
      });
      run([&] { r.get_in("blobs", f.blobs, 1, 1000); });
      run([&] { r.get_enum("mode", f.mode, {"opaque", "blur"}); });
      run([&] { r.get_in("value", f.value, 0.0, 255.0); });
      run([&] {
        r.get("blur_sigma_px", f.blur_sigma_px);
        if (!(f.blur_sigma_px > 0.0)) r.fail("blur_sigma_px", "expected > 0");
      });
      run([&] { r.get("per_frame", f.per_frame); });
      break;
    case FaultType::kCameraExposure:
      run([&] {
        if (!r.has("gain") && !r.has("offset")) r.fail("gain", "give 'gain' and/or 'offset'");
        r.get("gain", f.gain);
        if (f.gain < 0.0) r.fail("gain", "expected >= 0");
      });
      run([&] { r.get_in("offset", f.offset, -255.0, 255.0); });
      break;
    case FaultType::kCameraBlur:
      run([&] { r.get_enum("kernel", f.kernel, {"motion", "defocus"}); });
      run([&] { r.get_in("length_px", f.length_px, 1.0, 201.0); });
      run([&] { r.get("angle_deg", f.angle_deg); });
      run([&] { r.get_in("radius_px", f.radius_px, 0.5, 100.0); });
      break;
    case FaultType::kCameraDesync:
      run([&] {
        if (f.cam0 == f.cam1)
          r.fail("streams", "camera_desync delays exactly one camera: give [\"cam0\"] or [\"cam1\"]");
      });
      run([&] { r.get_in("lag_frames", f.lag_frames, 1, 1000); });
      break;
    case FaultType::kCameraTimeOffset:
    case FaultType::kImuTimeOffset:
      run([&] {
        require(r, "offset_s", "the time stamp offset in seconds");
        r.get_in("offset_s", f.offset_s, -10.0, 10.0);
      });
      break;
    case FaultType::kCameraJitter:
    case FaultType::kImuJitter:
      run([&] {
        require(r, "sigma_s", "the time stamp jitter std in seconds (>= 0)");
        r.get("sigma_s", f.sigma_s);
        if (f.sigma_s < 0.0) r.fail("sigma_s", "negative sigma, expected >= 0");
      });
      break;
    case FaultType::kImuNoise:
      run([&] {
        require(r, "factor", "total noise std / nominal std (>= 1)");
        r.get("factor", f.factor);
        if (!(f.factor >= 1.0)) r.fail("factor", "expected >= 1 (total std = factor x nominal)");
      });
      run([&] { parse_sensors(r, f); });
      break;
    case FaultType::kImuScale:
      run([&] {
        require(r, "factor", "the gain applied to the measurements");
        r.get("factor", f.factor);
      });
      run([&] { parse_sensors(r, f); });
      break;
    case FaultType::kImuFreeze:
      run([&] { parse_sensors(r, f); });
      break;
    case FaultType::kImuBiasDrift:
      run([&] { get_vec3(r, "gyro_rate", f.gyro_rate); });
      run([&] { get_vec3(r, "accel_rate", f.accel_rate); });
      run([&] {
        if (!r.has("gyro_rate") && !r.has("accel_rate"))
          r.fail("gyro_rate", "give 'gyro_rate' [rad/s^2] and/or 'accel_rate' [m/s^3]");
      });
      break;
    case FaultType::kImuBiasStep:
      run([&] { get_vec3(r, "gyro_offset", f.gyro_offset); });
      run([&] { get_vec3(r, "accel_offset", f.accel_offset); });
      run([&] {
        if (!r.has("gyro_offset") && !r.has("accel_offset"))
          r.fail("gyro_offset", "give 'gyro_offset' [rad/s] and/or 'accel_offset' [m/s^2]");
      });
      break;
    case FaultType::kImuSaturation:
      run([&] {
        r.get("gyro_limit", f.gyro_limit);
        if (r.has("gyro_limit") && !(f.gyro_limit > 0.0)) r.fail("gyro_limit", "expected > 0 [rad/s]");
      });
      run([&] {
        r.get("accel_limit", f.accel_limit);
        if (r.has("accel_limit") && !(f.accel_limit > 0.0))
          r.fail("accel_limit", "expected > 0 [m/s^2]");
      });
      run([&] {
        if (!r.has("gyro_limit") && !r.has("accel_limit"))
          r.fail("gyro_limit", "give 'gyro_limit' [rad/s] and/or 'accel_limit' [m/s^2]");
      });
      break;
    case FaultType::kImuSpike:
      run([&] {
        require(r, "probability", "the spike probability per sample in [0, 1]");
        r.get_in("probability", f.probability, 0.0, 1.0);
      });
      run([&] {
        r.get("gyro_magnitude", f.gyro_magnitude);
        if (f.gyro_magnitude < 0.0) r.fail("gyro_magnitude", "expected >= 0 [rad/s]");
      });
      run([&] {
        r.get("accel_magnitude", f.accel_magnitude);
        if (f.accel_magnitude < 0.0) r.fail("accel_magnitude", "expected >= 0 [m/s^2]");
      });
      run([&] {
        if (!r.has("gyro_magnitude") && !r.has("accel_magnitude"))
          r.fail("gyro_magnitude", "give 'gyro_magnitude' [rad/s] and/or 'accel_magnitude' [m/s^2]");
      });
      break;
  }
}

}  // namespace

std::string to_string(FaultType t) { return info(t).name; }

std::vector<std::string> all_fault_type_names() {
  std::vector<std::string> v;
  for (const auto& i : type_table()) v.emplace_back(i.name);
  return v;
}

FaultType fault_type_from_string(const std::string& s, const std::string& where) {
  for (const auto& i : type_table())
    if (s == i.name) return i.type;
  throw InputError(where + ": unknown fault type '" + s + "', expected one of " +
                   join(all_fault_type_names(), ", "));
}

bool is_camera_fault(FaultType t) { return static_cast<int>(t) <= static_cast<int>(FaultType::kCameraJitter); }

bool is_pixel_fault(FaultType t) {
  switch (t) {
    case FaultType::kCameraNoise:
    case FaultType::kCameraOcclusion:
    case FaultType::kCameraExposure:
    case FaultType::kCameraBlur:
    case FaultType::kCameraFreeze:
    case FaultType::kCameraDesync:
      return true;
    default:
      return false;
  }
}

FaultPlan parse_fault_plan(const Json& j, const std::string& source) {
  FaultPlan plan;
  Problems p;
  JsonReader top(j, source);
  p.run([&] { top.get("seed", plan.seed); });
  const Json* faults = top.raw("faults");
  p.run([&] {
    if (!faults) top.fail("faults", "missing; expected an array of faults");
    if (!faults->is_array()) top.fail("faults", "expected an array of faults, got " + faults->dump());
  });
  p.run([&] { top.finish(); });
  if (!faults || !faults->is_array()) {
    p.throw_if_any(source);
    return plan;
  }
  std::set<std::string> ids;
  for (std::size_t i = 0; i < faults->size(); ++i) {
    const Json& fj = (*faults)[i];
    const std::string path = "faults[" + std::to_string(i) + "]";
    if (!fj.is_object()) {
      p.list.push_back(source + ": key '" + path + "': expected a fault object");
      continue;
    }
    FaultSpec f;
    f.id = fj.contains("id") && fj["id"].is_string() ? fj["id"].get<std::string>() : "";
    const std::string label = f.id.empty() ? path : f.id;
    JsonReader r(fj, source + ": fault '" + label + "'", path);
    p.run([&] {
      if (!valid_id(f.id))
        r.fail("id", "missing or invalid; expected a non-empty name of letters, digits, '_', '-', '.'");
      if (!ids.insert(f.id).second) r.fail("id", "duplicate fault id '" + f.id + "'");
    });
    (void)r.raw("id");
    bool type_ok = false;
    p.run([&] {
      std::string ts;
      require(r, "type", "expected one of " + join(all_fault_type_names(), ", "));
      r.get("type", ts);
      f.type = fault_type_from_string(ts, source + ": fault '" + label + "': key '" + path + ".type'");
      type_ok = true;
    });
    if (!type_ok) {
      plan.faults.push_back(f);
      continue;
    }
    const bool camera = is_camera_fault(f.type);
    // Unknown keys, listed with the keys that are valid for this type.
    std::vector<std::string> valid = {"id", "type", "start", "duration", "seed"};
    for (const auto& k : info(f.type).keys) valid.push_back(k);
    for (const auto& [k, v] : fj.items()) {
      (void)v;
      if (std::find(valid.begin(), valid.end(), k) == valid.end())
        p.list.push_back(r.source() + ": key '" + r.key_path(k) + "': unknown key for type " +
                         to_string(f.type) + ", valid keys are " + join(valid, ", "));
      else
        (void)r.raw(k);  // marked used; read below
    }
    p.run([&] { r.get("seed", f.seed); });
    p.run([&] { parse_start(r, f, camera); });
    p.run([&] { parse_duration(r, f, camera); });
    p.run([&] { parse_streams(r, f, camera); });
    parse_severity(r, f, p);
    plan.faults.push_back(f);
  }
  p.throw_if_any(source);
  return plan;
}

FaultPlan load_fault_plan(const std::filesystem::path& file) {
  return parse_fault_plan(load_json_file(file), file.string());
}

Json to_json(const FaultPlan& plan) {
  Json j;
  j["seed"] = plan.seed;
  j["faults"] = Json::array();
  auto vec = [](const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); };
  for (const auto& f : plan.faults) {
    Json o;
    o["id"] = f.id;
    o["type"] = to_string(f.type);
    switch (f.start.kind) {
      case FaultStart::Kind::kFrame: o["start"] = {{"frame", f.start.index}}; break;
      case FaultStart::Kind::kSample: o["start"] = {{"sample", f.start.index}}; break;
      case FaultStart::Kind::kTime: o["start"] = {{"time_s", f.start.time_s}}; break;
    }
    switch (f.duration.kind) {
      case FaultDuration::Kind::kFrames: o["duration"] = {{"frames", f.duration.count}}; break;
      case FaultDuration::Kind::kSamples: o["duration"] = {{"samples", f.duration.count}}; break;
      case FaultDuration::Kind::kTime: o["duration"] = {{"time_s", f.duration.time_s}}; break;
      case FaultDuration::Kind::kEnd: o["duration"] = "end"; break;
    }
    o["seed"] = f.seed;
    for (const auto& k : info(f.type).keys) {
      if (k == "streams") {
        Json s = Json::array();
        if (is_camera_fault(f.type)) {
          if (f.cam0) s.push_back("cam0");
          if (f.cam1) s.push_back("cam1");
        } else {
          s.push_back("imu");
        }
        o[k] = s;
      } else if (k == "sensors") {
        Json s = Json::array();
        if (f.gyro) s.push_back("gyro");
        if (f.accel) s.push_back("accel");
        o[k] = s;
      } else if (k == "probability") { o[k] = f.probability;
      } else if (k == "independent") { o[k] = f.independent;
      } else if (k == "sigma") { o[k] = f.sigma;
      } else if (k == "factor") { o[k] = f.factor;
      } else if (k == "fraction") { o[k] = f.fraction;
      } else if (k == "blobs") { o[k] = f.blobs;
      } else if (k == "mode") { o[k] = f.mode;
      } else if (k == "value") { o[k] = f.value;
      } else if (k == "blur_sigma_px") { o[k] = f.blur_sigma_px;
      } else if (k == "per_frame") { o[k] = f.per_frame;
      } else if (k == "gain") { o[k] = f.gain;
      } else if (k == "offset") { o[k] = f.offset;
      } else if (k == "kernel") { o[k] = f.kernel;
      } else if (k == "length_px") { o[k] = f.length_px;
      } else if (k == "angle_deg") { o[k] = f.angle_deg;
      } else if (k == "radius_px") { o[k] = f.radius_px;
      } else if (k == "lag_frames") { o[k] = f.lag_frames;
      } else if (k == "offset_s") { o[k] = f.offset_s;
      } else if (k == "sigma_s") { o[k] = f.sigma_s;
      } else if (k == "gyro_rate") { o[k] = vec(f.gyro_rate);
      } else if (k == "accel_rate") { o[k] = vec(f.accel_rate);
      } else if (k == "gyro_offset") { o[k] = vec(f.gyro_offset);
      } else if (k == "accel_offset") { o[k] = vec(f.accel_offset);
      } else if (k == "gyro_limit") { o[k] = f.gyro_limit;
      } else if (k == "accel_limit") { o[k] = f.accel_limit;
      } else if (k == "gyro_magnitude") { o[k] = f.gyro_magnitude;
      } else if (k == "accel_magnitude") { o[k] = f.accel_magnitude;
      }
    }
    j["faults"].push_back(o);
  }
  return j;
}

std::vector<ResolvedWindow> resolve_windows(const FaultPlan& plan,
                                            const std::vector<TimeNs>& cam_t_ns,
                                            const std::vector<TimeNs>& imu_t_ns,
                                            const std::string& source) {
  Problems p;
  std::vector<ResolvedWindow> out;
  TimeNs t0 = 0;
  if (!cam_t_ns.empty() && !imu_t_ns.empty()) {
    t0 = std::min(cam_t_ns.front(), imu_t_ns.front());
  } else if (!cam_t_ns.empty()) {
    t0 = cam_t_ns.front();
  } else if (!imu_t_ns.empty()) {
    t0 = imu_t_ns.front();
  }
  for (std::size_t k = 0; k < plan.faults.size(); ++k) {
    const FaultSpec& f = plan.faults[k];
    const bool camera = is_camera_fault(f.type);
    const std::vector<TimeNs>& t = camera ? cam_t_ns : imu_t_ns;
    const char* unit = camera ? "frame" : "sample";
    const std::string where = source + ": fault '" + f.id + "': key 'faults[" + std::to_string(k) + "].";
    const auto n = static_cast<std::int64_t>(t.size());
    ResolvedWindow w;
    p.run([&] {
      if (n == 0)
        throw InputError(where + "type': the sequence has no " + (camera ? "camera frames" : "IMU samples"));
      auto lower = [&](TimeNs x) {
        return static_cast<std::int64_t>(std::lower_bound(t.begin(), t.end(), x) - t.begin());
      };
      const TimeNs t_last = t.back();
      if (f.start.kind == FaultStart::Kind::kTime) {
        // A start beyond the int64 ns range is outside any sequence (checked before converting).
        const bool huge = !(f.start.time_s < 1e9);
        w.t_start_ns = huge ? t_last + 1 : t0 + s_to_ns(f.start.time_s);
        w.first = lower(w.t_start_ns);
        if (w.first >= n)
          throw InputError(where + "start.time_s': " + std::to_string(f.start.time_s) +
                           " s is after the last " + unit + " (at " +
                           std::to_string(ns_to_s(t_last - t0)) + " s), outside the sequence");
      } else {
        w.first = f.start.index;
        if (w.first >= n)
          throw InputError(where + "start." + unit + "': " + unit + " " + std::to_string(w.first) +
                           " is outside the sequence (" + unit + "s 0.." + std::to_string(n - 1) + ")");
        w.t_start_ns = t[static_cast<std::size_t>(w.first)];
      }
      switch (f.duration.kind) {
        case FaultDuration::Kind::kFrames:
        case FaultDuration::Kind::kSamples: {
          // A count near 2^63 would overflow first + count: it ends after any sequence.
          const bool overflow = f.duration.count > std::numeric_limits<std::int64_t>::max() - w.first;
          w.last = overflow ? n + 1 : w.first + f.duration.count;
          if (w.last > n)
            throw InputError(where + "duration." + unit + "s': the window ends at " + unit + " " +
                             (overflow ? std::to_string(w.first) + " + " + std::to_string(f.duration.count - 1)
                                       : std::to_string(w.last - 1)) +
                             ", after the last " + unit + " (" +
                             std::to_string(n - 1) + "); use \"end\" or a shorter duration");
          w.t_end_ns = w.last < n ? t[static_cast<std::size_t>(w.last)] : t_last + 1;
          break;
        }
        case FaultDuration::Kind::kTime:
          w.t_end_ns = f.duration.time_s < 1e9 ? w.t_start_ns + s_to_ns(f.duration.time_s)
                                                : t_last + 2;  // beyond any sequence
          if (w.t_end_ns - 1 > t_last)
            throw InputError(where + "duration.time_s': the window ends at " +
                             std::to_string(ns_to_s(w.t_end_ns - t0)) + " s, after the last " +
                             unit + " (at " + std::to_string(ns_to_s(t_last - t0)) +
                             " s); use \"end\" or a shorter duration");
          w.last = lower(w.t_end_ns);
          break;
        case FaultDuration::Kind::kEnd:
          w.last = n;
          w.t_end_ns = t_last + 1;
          break;
      }
    });
    out.push_back(w);
  }
  p.throw_if_any(source);
  return out;
}

}  // namespace vifault::faults
