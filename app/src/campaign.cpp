#include "vifault/app/campaign.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "vifault/app/command.hpp"
#include "vifault/app/version.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/frame_store.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/rng.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

// Set by SIGINT/SIGTERM. A signal handler can only talk to the program through a variable of
// static storage; this is the one global of the runner, and only the runner reads it.
volatile sig_atomic_t g_stop_signal = 0;
void on_signal(int sig) { g_stop_signal = sig; }

double now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// Runs a command with stdout+stderr into `log`; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw RuntimeFailure("cannot start " + args[0] + ": " + std::strerror(rc));
  return pid;
}

int run_and_wait(const std::vector<std::string>& args, const fs::path& log) {
  const pid_t pid = spawn(args, log);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
    if (g_stop_signal) kill(pid, SIGTERM);
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Removes temporary folders left by an interrupted run (AtomicOutputDir's ".<name>.partial*"),
// only for the given run folder names (other shards may be writing theirs right now).
void remove_partials(const fs::path& dir, const std::set<std::string>& names) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    const auto pos = n.find(".partial");
    if (n.size() > 1 && n[0] == '.' && pos != std::string::npos && names.count(n.substr(1, pos - 1)))
      stale.push_back(e.path());
  }
  for (const auto& p : stale) fs::remove_all(p, ec);
}

// An exclusive lock on a file for the lifetime of the object (flock; local file systems).
struct FileLock {
  int fd = -1;
  explicit FileLock(const fs::path& p) {
    fd = ::open(p.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd >= 0) ::flock(fd, LOCK_EX);
  }
  ~FileLock() {
    if (fd >= 0) {
      ::flock(fd, LOCK_UN);
      ::close(fd);
    }
  }
};

const Json* pointer(const Json& j, const std::string& ptr) {
  try {
    const Json::json_pointer p(ptr);
    if (!j.contains(p)) return nullptr;
    return &j.at(p);
  } catch (const std::exception&) {
    return nullptr;
  }
}

double number_at(const Json& j, const std::string& ptr) {
  const Json* v = pointer(j, ptr);
  if (v && v->is_number()) return v->get<double>();
  return std::nan("");
}

std::string csv_num(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "" : (v > 0 ? "inf" : "-inf");
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

std::string run_dir_name(const CampaignRun& r) { return safe_file_name(r.id); }

std::pair<int, int> parse_shard(const std::string& s) {
  const auto slash = s.find('/');
  if (slash == std::string::npos) throw InputError("--shard: '" + s + "' must be i/N");
  const long long i = parse_int64(s.substr(0, slash), "--shard");
  const long long n = parse_int64(s.substr(slash + 1), "--shard");
  if (n < 1 || i < 0 || i >= n) throw InputError("--shard: '" + s + "' needs 0 <= i < N");
  return {static_cast<int>(i), static_cast<int>(n)};
}

CampaignSpec parse_campaign(const Json& j, const std::string& source, const fs::path& base_dir) {
  const std::string& src = source;
  JsonReader r(j, src);
  CampaignSpec spec;
  r.get("name", spec.name);
  if (spec.name.empty()) r.fail("name", "a campaign needs a non-empty name");
  r.get("description", spec.description);
  if (const Json* s = r.raw("sequence")) {
    if (!s->is_object() || (s->contains("path") == s->contains("simulate")))
      r.fail("sequence", "expected {\"path\": DIR} or {\"simulate\": {...}}");
    JsonReader sr(*s, src, "sequence");
    std::string path;
    sr.get("path", path);
    sr.raw("simulate");
    sr.finish();
    spec.sequence = *s;
    if (s->contains("path") && !fs::path(path).is_absolute())
      spec.sequence["path"] = (base_dir / path).lexically_normal().string();
    // A trajectory file in a simulate config is relative to the campaign file.
    if (s->contains("simulate") && (*s)["simulate"].is_object() &&
        (*s)["simulate"].contains("trajectory") && (*s)["simulate"]["trajectory"].is_object() &&
        (*s)["simulate"]["trajectory"].contains("file") &&
        (*s)["simulate"]["trajectory"]["file"].is_string()) {
      const fs::path tf = (*s)["simulate"]["trajectory"]["file"].get<std::string>();
      if (!tf.empty() && !tf.is_absolute())
        spec.sequence["simulate"]["trajectory"]["file"] =
            fs::absolute(base_dir / tf).lexically_normal().string();
    }
  } else {
    spec.sequence = Json{{"simulate", Json::object()}};
  }
  r.get_enum("frontend", spec.frontend, {"images", "simulated"});
  r.get_enum("init", spec.init, {"static", "truth"});
  if (const Json* v = r.raw("vio")) {
    if (!v->is_object()) r.fail("vio", "expected an object (a VIO config)");
    spec.vio = *v;
  }
  if (const Json* m = r.raw("metrics")) {
    if (!m->is_object()) r.fail("metrics", "expected an object");
    JsonReader mr(*m, src, "metrics");
    // The results table reads the scores `vifault run --eval` writes (se3; RPE over 1 frame and
    // 1 s): other settings would leave its columns empty, so they are refused here; score a
    // campaign's runs with other settings through `vifault eval`.
    std::string align = "se3", rpe = "1s";
    mr.get_enum("align", align, {"se3"});
    mr.get_enum("rpe_delta", rpe, {"1f", "1s"});
    mr.finish();
    spec.metrics = *m;
  }
  if (!spec.metrics.contains("align")) spec.metrics["align"] = "se3";
  if (!spec.metrics.contains("rpe_delta")) spec.metrics["rpe_delta"] = "1s";
  if (const Json* s = r.raw("seeds")) {
    if (!s->is_array() || s->empty()) r.fail("seeds", "expected a non-empty array of seeds");
    spec.seeds.clear();
    for (const auto& e : *s) {
      if (!e.is_number_unsigned()) r.fail("seeds", "every seed must be a non-negative integer");
      spec.seeds.push_back(e.get<std::uint64_t>());
    }
  }
  if (const Json* e = r.raw("estimators")) {
    if (!e->is_array() || e->empty())
      r.fail("estimators", "expected a non-empty array of estimator names or files");
    std::set<std::string> names;
    for (const auto& v : *e) {
      if (!v.is_string()) r.fail("estimators", "every element must be a string, got " + v.dump());
      std::string ref = v.get<std::string>();
      // A file path is relative to the campaign file; a bare name is a shipped estimator.
      const bool is_file = ref.find('/') != std::string::npos || fs::path(ref).extension() == ".json";
      if (is_file && !fs::path(ref).is_absolute())
        ref = (base_dir / ref).lexically_normal().string();
      EstimatorSpec est;
      try {
        est = load_estimator(ref);
      } catch (const InputError& err) {
        r.fail("estimators", err.what());
      }
      if (!names.insert(est.name).second)
        r.fail("estimators", "estimator '" + est.name + "' is listed twice");
      spec.estimators.push_back(std::move(est));
    }
    spec.estimators_given = true;
  } else {
    spec.estimators.push_back(load_estimator(kInternalEstimator));
  }
  if (const Json* c = r.raw("choices")) spec.choices = *c;
  if (const Json* p = r.raw("paper")) spec.paper = *p;

  spec.runs.push_back({"baseline", "baseline", "fault-free", Json::object(),
                       Json{{"seed", 0}, {"faults", Json::array()}}, 0});
  std::set<std::string> ids{"baseline"};
  const Json* fams = r.raw("families");
  if (!fams || !fams->is_array()) r.fail("families", "expected an array of fault families");
  for (std::size_t fi = 0; fi < fams->size(); ++fi) {
    const std::string fpath = "families[" + std::to_string(fi) + "]";
    JsonReader fr((*fams)[fi], src, fpath);
    std::string family, paper_family, note;
    bool stochastic = false;
    fr.get("family", family);
    if (family.empty() || family == "baseline") fr.fail("family", "needs a name other than 'baseline'");
    fr.get("paper_family", paper_family);
    fr.get("note", note);
    fr.get("stochastic", stochastic);
    const Json* runs = fr.raw("runs");
    if (!runs || !runs->is_array() || runs->empty()) fr.fail("runs", "expected a non-empty array");
    for (std::size_t ri = 0; ri < runs->size(); ++ri) {
      JsonReader rr((*runs)[ri], src, fpath + ".runs[" + std::to_string(ri) + "]");
      std::string label;
      rr.get("label", label);
      if (label.empty()) rr.fail("label", "every run needs a label");
      Json params = Json::object();
      if (const Json* p = rr.raw("params")) params = *p;
      const Json* faults = rr.raw("faults");
      if (!faults || !faults->is_array()) rr.fail("faults", "expected an array of faults (a fault plan's faults)");
      rr.finish();
      const std::vector<std::uint64_t> seeds =
          stochastic ? spec.seeds : std::vector<std::uint64_t>{spec.seeds.front()};
      for (std::uint64_t seed : seeds) {
        CampaignRun run;
        run.family = family;
        run.label = label;
        run.params = params;
        run.seed = stochastic ? seed : 0;
        run.id = family + "/" + label + (stochastic ? "-s" + std::to_string(seed) : "");
        if (!ids.insert(run.id).second) rr.fail("label", "duplicate run '" + run.id + "'");
        run.plan = Json{{"seed", seed}, {"faults", *faults}};
        if (!paper_family.empty()) run.params["paper_family"] = paper_family;
        spec.runs.push_back(std::move(run));
      }
    }
    fr.finish();
  }
  r.finish();
  if (spec.estimators_given) {
    std::vector<CampaignRun> all;
    for (std::size_t ei = 0; ei < spec.estimators.size(); ++ei) {
      for (CampaignRun run : spec.runs) {
        run.estimator = ei;
        run.id = spec.estimators[ei].name + "/" + run.id;
        all.push_back(std::move(run));
      }
    }
    spec.runs = std::move(all);
  }
  return spec;
}

CampaignSpec load_campaign(const fs::path& file) {
  return parse_campaign(load_json_file(file), file.string(), file.parent_path());
}

std::string baseline_id(const CampaignSpec& spec, std::size_t estimator) {
  return spec.estimators_given ? spec.estimators[estimator].name + "/baseline" : "baseline";
}

namespace {

// Resolves the campaign's sequence: an existing folder, or a simulated one cached by the hash
// of its effective simulate config (and this binary's version).
fs::path prepare_sequence(const CampaignSpec& spec, const CampaignOptions& opt) {
  if (spec.sequence.contains("path")) {
    const fs::path p = spec.sequence["path"].get<std::string>();
    if (!fs::is_directory(p / "mav0")) throw InputError(p.string() + ": not a EuRoC ASL folder (no mav0/)");
    return p;
  }
  const Json cfg = spec.sequence["simulate"];
  // Simulated feature tracks need no images: skip rendering (part of the cache key).
  const bool images = spec.frontend != "simulated";
  // kSequenceCacheVersion changes whenever the defaults that shape a simulated sequence change
  // (trajectory, IMU, renderer), so that an older cached sequence is not reused for a new one.
  constexpr const char* kSequenceCacheVersion = "3";  // 2: MSAA 4 by default; 3: stored PNGs
  const std::string text = cfg.dump() + (images ? "" : "|no-images") + "|cache " + kSequenceCacheVersion;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx",
                static_cast<unsigned long long>(fnv1a64(text + "|" + kVersion)));
  const fs::path dir = opt.cache_dir / ("sequence-" + std::string(hex));
  if (fs::is_directory(dir / "mav0")) {
    if (!opt.quiet) std::fprintf(stderr, "campaign: reusing cached sequence %s\n", dir.c_str());
    return dir;
  }
  fs::create_directories(opt.cache_dir);
  // Several shards may start at once: the first simulates, the others wait and reuse.
  FileLock lock(opt.cache_dir / ("sequence-" + std::string(hex) + ".lock"));
  if (fs::is_directory(dir / "mav0")) return dir;
  remove_partials(opt.cache_dir, {"sequence-" + std::string(hex)});
  const fs::path cfg_file = opt.cache_dir / ("sequence-" + std::string(hex) + ".json");
  write_text_file(cfg_file, cfg.dump(2) + "\n");
  if (!opt.quiet) std::fprintf(stderr, "campaign: simulating the sequence into %s\n", dir.c_str());
  const fs::path log = opt.cache_dir / ("sequence-" + std::string(hex) + ".log");
  std::vector<std::string> args = {opt.vifault_exe.string(), "simulate", "--config",
                                   cfg_file.string(), "--out", dir.string()};
  if (!images) args.push_back("--no-images");
  const int rc = run_and_wait(args, log);
  if (rc != 0)
    throw RuntimeFailure("simulating the campaign's sequence failed (exit " + std::to_string(rc) +
                         "), see " + log.string());
  return dir;
}

// The decoded images every run of an image campaign reads (built once; shards wait on a lock).
fs::path prepare_frame_store(const fs::path& seq_dir, const CampaignOptions& opt) {
  const bool cached = fs::absolute(seq_dir).parent_path() == fs::absolute(opt.cache_dir);
  const fs::path file = cached ? fs::path(seq_dir.string() + ".frames") : opt.out / "frames.store";
  const Sequence seq = read_euroc(seq_dir);
  if (!seq.has_images) return {};
  auto valid = [&] {
    if (!fs::exists(file)) return false;
    try {
      FrameStore check(seq, file);
      return true;
    } catch (const InputError&) {
      return false;
    }
  };
  if (valid()) return file;
  FileLock lock(file.string() + ".lock");
  if (valid()) return file;
  if (!opt.quiet) std::fprintf(stderr, "campaign: decoding the images once into %s\n", file.c_str());
  FrameStore::build(seq, file);
  return file;
}

}  // namespace

int run_campaign(const CampaignSpec& spec, const fs::path& campaign_file, const CampaignOptions& opt) {
  fs::create_directories(opt.out / "runs");
  fs::create_directories(opt.out / "plans");
  fs::create_directories(opt.out / "logs");
  write_text_file(opt.out / "campaign.json", read_text_file(campaign_file));

  const fs::path seq = prepare_sequence(spec, opt);
  write_text_file(opt.out / "sequence.txt", fs::absolute(seq).string() + "\n");
  const fs::path frames =
      opt.frame_store && spec.frontend == "images" ? prepare_frame_store(seq, opt) : fs::path();

  std::vector<const CampaignRun*> todo;
  std::set<std::string> mine;
  std::size_t skipped = 0;
  for (std::size_t i = 0; i < spec.runs.size(); ++i) {
    if (static_cast<int>(i % static_cast<std::size_t>(opt.shard_count)) != opt.shard_index) continue;
    const CampaignRun& r = spec.runs[i];
    mine.insert(run_dir_name(r));
    if (fs::exists(opt.out / "runs" / run_dir_name(r) / "metrics.json")) {
      ++skipped;
      continue;
    }
    todo.push_back(&r);
  }
  remove_partials(opt.out / "runs", mine);
  if (!opt.quiet)
    std::fprintf(stderr, "campaign %s: %zu runs to do, %zu already complete, %d jobs\n",
                 spec.name.c_str(), todo.size(), skipped, opt.jobs);

  struct Sigs {
    struct sigaction old_int {}, old_term {};
    Sigs() {
      struct sigaction sa {};
      sa.sa_handler = on_signal;
      sigemptyset(&sa.sa_mask);
      sigaction(SIGINT, &sa, &old_int);
      sigaction(SIGTERM, &sa, &old_term);
    }
    ~Sigs() {
      sigaction(SIGINT, &old_int, nullptr);
      sigaction(SIGTERM, &old_term, nullptr);
    }
  } sigs;

  Progress progress("campaign " + spec.name, todo.size());
  std::map<pid_t, std::pair<const CampaignRun*, double>> running;
  std::size_t next = 0, done = 0;
  int failed = 0;
  Json timing = Json::object();
  const fs::path timing_file = opt.out / "logs" / ("timing-shard" + std::to_string(opt.shard_index) + ".json");
  if (fs::exists(timing_file)) timing = load_json_file(timing_file);

  while ((next < todo.size() || !running.empty())) {
    while (!g_stop_signal && next < todo.size() && static_cast<int>(running.size()) < opt.jobs) {
      const CampaignRun& r = *todo[next++];
      const std::string name = run_dir_name(r);
      const fs::path plan = opt.out / "plans" / (name + ".json");
      write_text_file(plan, r.plan.dump(2) + "\n");
      const EstimatorSpec& est = spec.estimators[r.estimator];
      std::vector<std::string> args = {opt.vifault_exe.string(), "run",
                                       "--in", seq.string(),
                                       "--out", (opt.out / "runs" / name).string(),
                                       "--eval", "--force"};
      if (est.internal) {
        for (const std::string& a : {std::string("--frontend"), spec.frontend,
                                     std::string("--init"), spec.init})
          args.push_back(a);
        if (!frames.empty()) {
          args.push_back("--frame-store");
          args.push_back(frames.string());
        }
        if (!spec.vio.is_null()) {
          const fs::path vio = opt.out / "plans" / "vio.json";
          if (!fs::exists(vio)) write_text_file(vio, spec.vio.dump(2) + "\n");
          args.push_back("--vio");
          args.push_back(vio.string());
        }
      } else {
        args.push_back("--estimator");
        args.push_back(est.file.string());
      }
      if (!r.plan["faults"].empty()) {
        args.push_back("--faults");
        args.push_back(plan.string());
      }
      const pid_t pid = spawn(args, opt.out / "logs" / (name + ".log"));
      running[pid] = {&r, now_s()};
    }
    if (g_stop_signal) {
      for (const auto& [pid, rr] : running) kill(pid, SIGTERM);
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const CampaignRun& r = *it->second.first;
    const double dt = now_s() - it->second.second;
    running.erase(it);
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    // Exit 3: the estimator failed (an external one crashed, hung, wrote nothing or garbage;
    // ours never initialized); the run is complete, with its status in metrics.json.
    const bool ok = (rc == 0 || rc == 3) &&
                    fs::exists(opt.out / "runs" / run_dir_name(r) / "metrics.json");
    if (!ok && !g_stop_signal) {
      ++failed;
      std::fprintf(stderr, "\ncampaign: run %s failed (exit %d), see %s\n", r.id.c_str(), rc,
                   (opt.out / "logs" / (run_dir_name(r) + ".log")).c_str());
    }
    if (ok) timing[r.id] = dt;
    ++done;
    progress.update(done);
  }
  write_text_file(timing_file, timing.dump(2) + "\n");
  remove_partials(opt.out / "runs", mine);
  if (g_stop_signal) {
    const int sig = g_stop_signal;
    g_stop_signal = 0;
    throw RuntimeFailure("campaign interrupted by signal " + std::to_string(sig) +
                         "; complete runs are kept, rerun the same command to resume");
  }
  progress.finish();
  return failed;
}

void collect_results(const CampaignSpec& spec, const fs::path& out, const fs::path& vifault_exe) {
  const fs::path runs = out / "runs";
  std::vector<std::string> missing;
  for (const auto& r : spec.runs)
    if (!fs::exists(runs / run_dir_name(r) / "metrics.json")) missing.push_back(r.id);
  if (!missing.empty()) {
    std::string list;
    for (std::size_t i = 0; i < missing.size() && i < 5; ++i) list += (i ? ", " : "") + missing[i];
    throw InputError(out.string() + ": " + std::to_string(missing.size()) +
                     " runs are not complete (" + list + (missing.size() > 5 ? ", ..." : "") +
                     "); run or merge all shards first");
  }
  fs::create_directories(out / "vs_baseline");
  const std::string align = spec.metrics.value("align", "se3");
  const std::string rpe = spec.metrics.value("rpe_delta", "1s");
  // The nominal camera times, for every run's pose coverage and time to its first pose.
  std::vector<TimeNs> cam_t;
  if (fs::exists(out / "sequence.txt")) {
    std::string p = read_text_file(out / "sequence.txt");
    while (!p.empty() && (p.back() == '\n' || p.back() == '\r')) p.pop_back();
    if (fs::is_directory(fs::path(p) / "mav0")) cam_t = read_euroc(p).cam0.t_ns;
  }
  // A run's poses are compared with its estimator's baseline at the same camera frame. Time
  // faults (camera_time_offset, camera_jitter) move a frame's stamp, so the association
  // tolerance is half the nominal frame spacing, not eval's default 10 ms (which the 20 ms
  // offset of camera_time_offset x2 exceeded: no pose matched).
  auto max_dt_for = [&](const std::vector<StampedPose>& b) {
    std::vector<TimeNs> d;
    for (std::size_t i = 1; i < b.size(); ++i) d.push_back(b[i].t_ns - b[i - 1].t_ns);
    std::string max_dt = "0.01";
    if (!d.empty()) {
      std::nth_element(d.begin(), d.begin() + static_cast<long>(d.size() / 2), d.end());
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.6f", std::max(0.01, 0.5 * ns_to_s(d[d.size() / 2])));
      max_dt = buf;
    }
    return max_dt;
  };

  Json timing = Json::object();
  for (const auto& e : fs::directory_iterator(out / "logs")) {
    const std::string n = e.path().filename().string();
    if (n.rfind("timing-shard", 0) == 0) {
      const Json t = load_json_file(e.path());
      for (auto it = t.begin(); it != t.end(); ++it) timing[it.key()] = it.value();
    }
  }

  Json rows = Json::array();
  std::string csv =
      "id,family,label,seed,params,ate_m,ate_rmse_m,ate_rot_deg,rpe_m,rpe_rot_deg,"
      "ate_vs_baseline_m,rpe_vs_baseline_m,growth_mean_m_s,growth_peak_m_s,final_error_m,"
      "recovery_s,diverged,coverage,estimator,status,pose_coverage,first_pose_s\n";
  for (const auto& r : spec.runs) {
    const std::string name = run_dir_name(r);
    const EstimatorSpec& est = spec.estimators[r.estimator];
    const Json m = load_json_file(runs / name / "metrics.json");
    const std::string status = m.value("/estimator/status"_json_pointer, std::string("ok"));
    const fs::path base_est = runs / safe_file_name(baseline_id(spec, r.estimator)) / "estimate.tum";
    const std::vector<StampedPose> poses = read_tum(runs / name / "estimate.tum");
    const std::vector<StampedPose> base_poses = read_tum(base_est);
    const fs::path vs = out / "vs_baseline" / (name + ".json");
    // An estimator without poses (in the run or its baseline) has nothing to compare.
    const bool comparable = poses.size() >= 2 && base_poses.size() >= 2;
    if (comparable && !fs::exists(vs)) {
      const fs::path tmp_log = out / "logs" / (name + ".vs_baseline.log");
      const int rc = run_and_wait({vifault_exe.string(), "eval", "--est",
                                   (runs / name / "estimate.tum").string(), "--ref",
                                   base_est.string(), "--align", align, "--rpe-delta", rpe,
                                   "--max-dt", max_dt_for(base_poses), "--out", vs.string(),
                                   "--force"},
                                  tmp_log);
      // An internal run is always comparable; an external one may share no time with its
      // baseline (e.g. it initialized after the baseline had stopped): then no numbers.
      if (rc != 0 && est.internal)
        throw RuntimeFailure("scoring " + r.id + " against the baseline failed, see " + tmp_log.string());
    }
    const Json b = fs::exists(vs) ? load_json_file(vs) : Json::object();
    const std::string a = "/ate/" + align;
    const std::string rp = "/rpe/" + rpe;
    Json row;
    row["id"] = r.id;
    row["family"] = r.family;
    row["label"] = r.label;
    row["seed"] = r.seed;
    row["params"] = r.params;
    auto put = [&](const char* key, double v) {
      row[key] = std::isfinite(v) ? Json(v) : Json(nullptr);
      return v;
    };
    std::vector<double> v = {
        put("ate_m", number_at(m, a + "/translation_m/mean")),
        put("ate_rmse_m", number_at(m, a + "/translation_m/rmse")),
        put("ate_rot_deg", number_at(m, a + "/rotation_deg/mean")),
        put("rpe_m", number_at(m, rp + "/translation_m/mean")),
        put("rpe_rot_deg", number_at(m, rp + "/rotation_deg/mean")),
        put("ate_vs_baseline_m", number_at(b, a + "/translation_m/mean")),
        put("rpe_vs_baseline_m", number_at(b, rp + "/translation_m/mean")),
        put("growth_mean_m_s", number_at(m, "/growth/rate_mean_m_per_s")),
        put("growth_peak_m_s", number_at(m, "/growth/rate_peak_m_per_s")),
        put("final_error_m", number_at(m, "/growth/final_error_m")),
        put("recovery_s", number_at(m, "/fault_windows/0/time_to_recover_s")),
    };
    const Json* div = pointer(m, "/divergence/diverged");
    const bool diverged = div && div->is_boolean() && div->get<bool>();
    row["diverged"] = diverged;
    const double cov = put("coverage", number_at(m, "/association/coverage"));
    const PoseCoverage pc = pose_coverage(poses, cam_t);
    row["estimator"] = est.name;
    row["status"] = status;
    const double pose_cov = put("pose_coverage", cam_t.empty() ? std::nan("") : pc.coverage);
    const double first = put("first_pose_s", cam_t.empty() ? std::nan("") : pc.time_to_first_pose_s);
    row["run_time_s"] = timing.contains(r.id) ? timing[r.id] : Json(nullptr);
    rows.push_back(row);
    csv += csv_field(r.id) + "," + csv_field(r.family) + "," + csv_field(r.label) + "," +
           std::to_string(r.seed) + "," + csv_field(r.params.dump());
    for (double x : v) csv += "," + csv_num(x);
    csv += std::string(",") + (diverged ? "true" : "false") + "," + csv_num(cov) + "," +
           csv_field(est.name) + "," + status + "," + csv_num(pose_cov) + "," + csv_num(first) + "\n";
  }
  // results.csv holds only what the runs determine, so a rerun reproduces it byte for byte;
  // run times (which vary) go to results.json only.
  write_text_file(out / "results.csv", csv);
  Json res;
  res["campaign"] = spec.name;
  res["description"] = spec.description;
  res["metrics"] = spec.metrics;
  res["choices"] = spec.choices;
  res["paper"] = spec.paper;
  res["init"] = spec.init;
  res["frontend"] = spec.frontend;
  res["estimators"] = Json::array();
  for (const auto& e : spec.estimators) res["estimators"].push_back(to_json(e));
  res["runs"] = rows;
  write_text_file(out / "results.json", res.dump(2) + "\n");
}

}  // namespace vifault::app
