// Estimator files: parsing, lookup of the shipped ones, and the pose coverage of a trajectory
// (the parts a campaign file needs; running one is estimator_run.cpp).
#include "vifault/app/estimator.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>

#include "vifault/core/error.hpp"
#include "vifault/core/resources.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

const char* to_string(FrontendMode m) {
  switch (m) {
    case FrontendMode::kSimulated: return "simulated";
    case FrontendMode::kAuto: return "auto";
    case FrontendMode::kImages: break;
  }
  return "images";
}

FrontendMode parse_frontend_mode(const std::string& s, const std::string& source) {
  for (FrontendMode m : {FrontendMode::kImages, FrontendMode::kSimulated, FrontendMode::kAuto})
    if (s == to_string(m)) return m;
  throw InputError(source + " '" + s + "': expected images, simulated or auto");
}

namespace {

bool valid_name(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

}  // namespace

EstimatorSpec parse_estimator(const Json& j, const std::string& source) {
  JsonReader r(j, source);
  EstimatorSpec e;
  r.get("name", e.name);
  if (!valid_name(e.name)) r.fail("name", "needs a non-empty name of [A-Za-z0-9._-]");
  if (e.name == kInternalEstimator) r.fail("name", "'internal' is the built-in estimator's name");
  const Json* cmd = r.raw("command");
  if (!cmd || !cmd->is_array() || cmd->empty())
    r.fail("command", "expected a non-empty array of strings (the program and its arguments)");
  for (const auto& a : *cmd) {
    if (!a.is_string()) r.fail("command", "every element must be a string, got " + a.dump());
    e.command.push_back(a.get<std::string>());
  }
  r.get("trajectory", e.trajectory);
  if (e.trajectory.empty()) r.fail("trajectory", "needs the file it writes, relative to {out}");
  if (fs::path(e.trajectory).is_absolute() ||
      fs::path(e.trajectory).lexically_normal().string().rfind("..", 0) == 0)
    r.fail("trajectory", "must be a path inside {out}");
  r.get_enum("format", e.format, {"tum", "euroc"});
  r.get_enum("frame", e.frame, {"body", "cam0"});
  if (r.has("timeout_s")) {
    r.get("timeout_s", e.timeout_s);
    if (!(e.timeout_s > 0.0) || !(e.timeout_s <= kMaxTimeoutS))
      r.fail("timeout_s", "expected a positive number of seconds, at most 1e7 (116 days)");
  }
  if (r.has("memory_mb")) {
    r.get("memory_mb", e.memory_mb);
    // The limit becomes an rlim_t of bytes (memory_mb * 2^20): bounded, it cannot overflow.
    if (!(e.memory_mb >= 0.0) || !(e.memory_mb <= kMaxMemoryMb))
      r.fail("memory_mb",
             "expected a number of MiB from 0 (no limit) to 2^40 (1099511627776, 1 EiB)");
  }
  if (const Json* env = r.raw("env")) {
    if (!env->is_object()) r.fail("env", "expected an object of strings");
    for (auto it = env->begin(); it != env->end(); ++it) {
      if (!it.value().is_string() || it.key().empty() || it.key().find('=') != std::string::npos)
        r.fail("env", "'" + it.key() + "': expected NAME: \"value\" (strings)");
      e.env[it.key()] = it.value().get<std::string>();
    }
  }
  r.finish();
  return e;
}

EstimatorSpec load_estimator(const std::string& file_or_name) {
  if (file_or_name == kInternalEstimator) {
    EstimatorSpec e;
    e.name = kInternalEstimator;
    e.internal = true;
    return e;
  }
  fs::path file = file_or_name;
  if (!fs::exists(file) && valid_name(file_or_name) && file.extension() != ".json") {
    const fs::path shipped = fs::path(VIFAULT_SOURCE_DIR) / "estimators";
    for (const fs::path& rel : {fs::path(file_or_name + ".json"),
                               fs::path(file_or_name) / (file_or_name + ".json")}) {
      const fs::path p = find_resource(fs::path("estimators") / rel, shipped / rel);
      if (fs::exists(p)) {
        file = p;
        break;
      }
    }
  }
  if (!fs::exists(file)) {
    if (file.extension() == ".json" || file_or_name.find('/') != std::string::npos)
      throw InputError(file_or_name + ": no such estimator file");
    throw InputError("estimator '" + file_or_name + "': neither 'internal' nor a shipped one (estimators/" +
                     file_or_name + ".json or estimators/" + file_or_name + "/" + file_or_name +
                     ".json), nor a file");
  }
  EstimatorSpec e = parse_estimator(load_json_file(file), file.string());
  e.file = fs::absolute(file).lexically_normal();
  return e;
}

Json to_json(const EstimatorSpec& e) {
  Json j;
  j["name"] = e.name;
  if (e.internal) {
    j["internal"] = true;
    return j;
  }
  j["command"] = e.command;
  j["trajectory"] = e.trajectory;
  j["format"] = e.format;
  j["frame"] = e.frame;
  j["timeout_s"] = e.timeout_s;
  j["memory_mb"] = e.memory_mb;
  j["env"] = e.env;
  j["file"] = e.file.string();
  return j;
}

PoseCoverage pose_coverage(const std::vector<StampedPose>& poses,
                           const std::vector<TimeNs>& cam_t_ns) {
  // One frame period: the mean spacing of the nominal camera times.
  const TimeNs period_ns = cam_t_ns.size() > 1 ? (cam_t_ns.back() - cam_t_ns.front()) /
                                                     static_cast<TimeNs>(cam_t_ns.size() - 1)
                                               : s_to_ns(0.05);
  PoseCoverage c;
  c.poses = poses.size();
  if (poses.empty() || cam_t_ns.empty()) {
    c.time_to_first_pose_s = std::nan("");
    return c;
  }
  std::size_t hit = 0, j = 0;
  for (TimeNs t : cam_t_ns) {
    while (j + 1 < poses.size() && poses[j + 1].t_ns <= t) ++j;
    TimeNs d = std::llabs(poses[j].t_ns - t);
    if (j + 1 < poses.size()) d = std::min<TimeNs>(d, std::llabs(poses[j + 1].t_ns - t));
    if (d < period_ns) ++hit;
  }
  c.coverage = static_cast<double>(hit) / static_cast<double>(cam_t_ns.size());
  c.time_to_first_pose_s = ns_to_s(poses.front().t_ns - cam_t_ns.front());
  return c;
}

}  // namespace vifault::app
