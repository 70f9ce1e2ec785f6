#include "vifault/faults/plan.hpp"

#include <algorithm>
#include <cctype>
#include <set>
#include <utility>
#include <variant>

#include "fault_descriptor.hpp"
#include "vifault/core/error.hpp"

namespace vifault::faults {

namespace {

/// A fault type: its descriptor and its parameters with the defaults.
struct TypeEntry {
  const FaultDescriptor* descriptor;
  FaultParams (*make)();
};

template <std::size_t... I>
std::vector<TypeEntry> make_registry(std::index_sequence<I...>) {
  return {TypeEntry{&std::variant_alternative_t<I, FaultParams>::descriptor(),
                    [] { return FaultParams(std::in_place_index<I>); }}...};
}

/// Every fault type, in the order of FaultParams.
const std::vector<TypeEntry>& registry() {
  static const std::vector<TypeEntry> r =
      make_registry(std::make_index_sequence<std::variant_size_v<FaultParams>>{});
  return r;
}

const TypeEntry& type_named(const std::string& s, const std::string& where) {
  for (const auto& e : registry())
    if (s == e.descriptor->name) return e;
  throw InputError(where + ": unknown fault type '" + s + "', expected one of " +
                   join(all_fault_type_names(), ", "));
}

bool valid_id(const std::string& id) {
  if (id.empty()) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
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

}  // namespace

std::vector<std::string> all_fault_type_names() {
  std::vector<std::string> v;
  for (const auto& e : registry()) v.push_back(e.descriptor->name);
  return v;
}

const FaultDescriptor& FaultSpec::descriptor() const {
  return std::visit(
      [](const auto& p) -> const FaultDescriptor& {
        return std::decay_t<decltype(p)>::descriptor();
      },
      params);
}

const std::string& FaultSpec::type_name() const { return descriptor().name; }
bool FaultSpec::is_camera() const { return descriptor().stream == StreamKind::kCamera; }
bool FaultSpec::is_pixel() const { return descriptor().pixel; }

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
    const TypeEntry* type = nullptr;
    f.id = fj.contains("id") && fj["id"].is_string() ? fj["id"].get<std::string>() : "";
    const std::string label = f.id.empty() ? path : f.id;
    JsonReader r(fj, source + ": fault '" + label + "'", path);
    p.run([&] {
      if (!valid_id(f.id))
        r.fail("id", "missing or invalid; expected a non-empty name of letters, digits, '_', '-', '.'");
      if (!ids.insert(f.id).second) r.fail("id", "duplicate fault id '" + f.id + "'");
    });
    (void)r.raw("id");
    p.run([&] {
      std::string ts;
      require(r, "type", "expected one of " + join(all_fault_type_names(), ", "));
      r.get("type", ts);
      type = &type_named(ts, source + ": fault '" + label + "': key '" + path + ".type'");
      f.params = type->make();
    });
    if (!type) {
      plan.faults.push_back(f);
      continue;
    }
    const FaultDescriptor& d = *type->descriptor;
    const bool camera = d.stream == StreamKind::kCamera;
    // Unknown keys, listed with the keys that are valid for this type.
    std::vector<std::string> valid = {"id", "type", "start", "duration", "seed"};
    for (const auto& k : d.keys) valid.push_back(k);
    for (const auto& [k, v] : fj.items()) {
      (void)v;
      if (std::find(valid.begin(), valid.end(), k) == valid.end())
        p.list.push_back(r.source() + ": key '" + r.key_path(k) + "': unknown key for type " +
                         d.name + ", valid keys are " + join(valid, ", "));
      else
        (void)r.raw(k);  // marked used; read below
    }
    p.run([&] { r.get("seed", f.seed); });
    p.run([&] { parse_start(r, f, camera); });
    p.run([&] { parse_duration(r, f, camera); });
    p.run([&] { parse_streams(r, f, camera); });
    if (d.parse) d.parse(r, p, f, f.params);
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
  for (const auto& f : plan.faults) {
    const FaultDescriptor& d = f.descriptor();
    Json o;
    o["id"] = f.id;
    o["type"] = d.name;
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
    if (std::find(d.keys.begin(), d.keys.end(), "streams") != d.keys.end()) {
      Json s = Json::array();
      if (d.stream == StreamKind::kCamera) {
        if (f.cam0) s.push_back("cam0");
        if (f.cam1) s.push_back("cam1");
      } else {
        s.push_back("imu");
      }
      o["streams"] = s;
    }
    if (d.to_json) d.to_json(f.params, o);
    j["faults"].push_back(o);
  }
  return j;
}

}  // namespace vifault::faults
