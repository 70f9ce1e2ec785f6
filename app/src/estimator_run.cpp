// Running an external estimator: the child process, its status, and `vifault run --estimator`.
#include "vifault/app/estimator.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <set>

#include "vifault/app/command.hpp"
#include "vifault/app/kalibr.hpp"
#include "vifault/app/process.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/faults/faulted_sequence.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/metrics/fault_windows.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

// `v` as one single-quoted word of a POSIX shell.
std::string shell_quote(const std::string& v) {
  std::string q = "'";
  for (const char c : v) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Replaces every {key} of `vars` in `s` in one pass (a value is never expanded again); an
// unknown {word} is left as it is. With `quote`, each value goes in as a shell word.
std::string substitute(const std::string& s, const std::map<std::string, std::string>& vars,
                       bool quote) {
  std::string out;
  for (std::size_t p = 0; p < s.size();) {
    const std::size_t open = s.find('{', p);
    const std::size_t close = open == std::string::npos ? open : s.find('}', open);
    if (close == std::string::npos) {
      out += s.substr(p);
      break;
    }
    const auto it = vars.find(s.substr(open + 1, close - open - 1));
    if (it == vars.end()) {
      out += s.substr(p, open + 1 - p);
      p = open + 1;
      continue;
    }
    out += s.substr(p, open - p);
    out += quote ? shell_quote(it->second) : it->second;
    p = close + 1;
  }
  return out;
}

// The index of the script argument when `command` runs a POSIX shell with -c (`sh -c SCRIPT`,
// `bash -ec SCRIPT`): its placeholders become quoted words, so that a path holding `$(...)`,
// quotes or spaces stays one literal word. -1 if there is none.
int shell_script_index(const std::vector<std::string>& command) {
  static const std::set<std::string> shells = {"sh", "bash", "dash", "ksh", "zsh", "ash", "mksh"};
  if (command.empty() || !shells.count(fs::path(command[0]).filename().string())) return -1;
  for (std::size_t i = 1; i + 1 < command.size(); ++i) {
    const std::string& a = command[i];
    if (a.size() < 2 || a[0] != '-' || a[1] == '-') return -1;  // the options come first
    if (a.find('c') != std::string::npos) return static_cast<int>(i + 1);
  }
  return -1;
}

// The last `n` lines of what was written to `fd` (at most its last 64 KiB).
std::string tail_lines(int fd, int n) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return "";
  const off_t from = std::max<off_t>(0, st.st_size - 65536);
  std::string s(static_cast<std::size_t>(st.st_size - from), '\0');
  const ssize_t r = ::pread(fd, s.data(), s.size(), from);
  s.resize(r > 0 ? static_cast<std::size_t>(r) : 0);
  // Start after the n-th newline from the end (a final newline does not count).
  std::size_t end = s.size();
  if (end > 0 && s[end - 1] == '\n') --end;
  std::size_t start = 0;
  int lines = 0;
  for (std::size_t i = end; i-- > 0;) {
    if (s[i] == '\n' && ++lines == n) {
      start = i + 1;
      break;
    }
  }
  return s.substr(start);
}

// A temporary folder removed with everything in it when the object goes.
struct TempDir {
  fs::path path;
  explicit TempDir(fs::path p) : path(std::move(p)) {
    std::error_code ec;
    fs::remove_all(path, ec);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

// Removes everything in the output's temporary folder `dir` but the scratch folder `.work`
// (the estimator is gone by now): what it wrote outside {out}, a link it planted where an
// output will go, the log (rewritten from what vifault kept). Returns how many were the
// estimator's.
int remove_strays(const fs::path& dir) {
  std::vector<fs::path> strays;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const bool work = entry.path().filename() == ".work" &&
                      entry.symlink_status().type() == fs::file_type::directory;
    if (!work) strays.push_back(entry.path());
  }
  int n = 0;
  for (const fs::path& p : strays) {
    fs::remove_all(p);  // a link itself, never its target
    if (p.filename() != "estimator.log") ++n;
  }
  return n;
}

// What else the estimator wrote (its timing, its config, its own logs) is kept in `dst`,
// except files over 16 MiB or beyond 64 MiB in all, which are listed (the returned array).
// Only regular files are copied: a link (to a file or a folder) is never followed out of {out}.
Json copy_outputs(const fs::path& est_out, const fs::path& dst_dir) {
  Json skipped = Json::array();
  std::uintmax_t total = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(est_out, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->symlink_status().type() != fs::file_type::regular) continue;
    const fs::path rel = fs::relative(it->path(), est_out);
    const std::uintmax_t size = it->file_size();
    if (size > (16u << 20) || total + size > (64u << 20)) {
      skipped.push_back(rel.string());
      continue;
    }
    total += size;
    const fs::path dst = dst_dir / rel;
    fs::create_directories(dst.parent_path());
    write_text_file(dst, read_regular_file(it->path(), 16u << 20));
  }
  return skipped;
}

}  // namespace

EstimatorOutcome run_estimator(const EstimatorSpec& e, const fs::path& sequence,
                               const fs::path& out, const fs::path& calib, const fs::path& log,
                               const Sequence& seq) {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  const std::map<std::string, std::string> vars = {
      {"sequence", fs::absolute(sequence).string()},
      {"out", fs::absolute(out).string()},
      {"calib", fs::absolute(calib).string()},
      {"vifault", self.string()},
      {"dir", e.file.empty() ? std::string() : e.file.parent_path().string()}};
  SupervisedCommand cmd;
  const int script = shell_script_index(e.command);
  for (std::size_t i = 0; i < e.command.size(); ++i)
    cmd.argv.push_back(substitute(e.command[i], vars, static_cast<int>(i) == script));
  for (char** p = environ; *p; ++p) {
    const std::string kv = *p;
    const std::string k = kv.substr(0, kv.find('='));
    if (!e.env.count(k)) cmd.env.push_back(kv);
  }
  for (const auto& [k, v] : e.env) cmd.env.push_back(k + "=" + substitute(v, vars, false));
  cmd.cwd = out;
  cmd.timeout_s = e.timeout_s;
  cmd.memory_bytes = e.memory_mb > 0.0 ? static_cast<std::uint64_t>(e.memory_mb * 1048576.0) : 0;

  // O_EXCL | O_NOFOLLOW: a new file of ours; its tail is read back through this descriptor,
  // not through the name (which the command could replace).
  cmd.output_fd =
      ::open(log.c_str(), O_RDWR | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (cmd.output_fd < 0)
    throw RuntimeFailure(log.string() + ": cannot write: " + std::strerror(errno));
  const StopSignals stop;
  SupervisedResult r;
  try {
    r = run_supervised(cmd);
  } catch (...) {
    ::close(cmd.output_fd);
    throw;
  }
  EstimatorOutcome o;
  o.log_tail = tail_lines(cmd.output_fd, 20);
  o.log_kept = tail_lines(cmd.output_fd, 200);
  ::close(cmd.output_fd);
  o.wall_s = r.wall_s;
  o.cpu_s = static_cast<double>(r.usage.ru_utime.tv_sec + r.usage.ru_stime.tv_sec) +
            1e-6 * static_cast<double>(r.usage.ru_utime.tv_usec + r.usage.ru_stime.tv_usec);
  if (r.stop_signal) {
    throw RuntimeFailure("interrupted by signal " + std::to_string(r.stop_signal) + " while " +
                         e.name + " ran; it and every process it started were killed");
  }
  if (r.exec_failed) {
    o.status = "crashed";
    o.exit_code = 127;
    o.detail = "cannot start " + cmd.argv[0] + ": " + std::strerror(r.exec_errno);
    return o;
  }
  const int status = r.wait_status;
  if (WIFSIGNALED(status)) {
    o.signal = WTERMSIG(status);
  } else if (WIFEXITED(status)) {
    o.exit_code = WEXITSTATUS(status);
  }
  if (r.timed_out) {
    o.status = "timeout";
    char buf[64];
    std::snprintf(buf, sizeof buf, "killed after the timeout of %g s", e.timeout_s);
    o.detail = buf;
  } else if (o.signal != 0) {
    o.status = "crashed";
    o.detail = std::string("killed by signal ") + std::to_string(o.signal) + " (" +
               strsignal(o.signal) + ")";
  } else if (o.exit_code != 0) {
    o.status = "crashed";
    o.detail = "exit status " + std::to_string(o.exit_code);
  }
  o.left_behind = r.left_behind;
  if (o.left_behind > 0) {
    o.detail += std::string(o.detail.empty() ? "" : "; ") + "killed " +
                std::to_string(o.left_behind) + " process(es) it left running";
  }
  read_estimator_output(e, out, seq, o);
  return o;
}

namespace {

/// estimator.json: the estimator, its outcome and pose coverage, the inputs.
Json estimator_record(const EstimatorSpec& e, const EstimatorOutcome& o, const PoseCoverage& cov,
                      const Json& skipped, const fs::path& in, const ExternalRunOptions& opt) {
  Json ej;
  ej["estimator"] = to_json(e);
  ej["status"] = o.status;
  ej["detail"] = o.detail;
  ej["exit_code"] = o.exit_code;
  ej["signal"] = o.signal;
  ej["wall_s"] = o.wall_s;
  ej["cpu_s"] = o.cpu_s;
  ej["poses"] = cov.poses;
  ej["coverage"] = cov.coverage;
  ej["time_to_first_pose_s"] =
      std::isfinite(cov.time_to_first_pose_s) ? Json(cov.time_to_first_pose_s) : Json(nullptr);
  ej["log_tail"] = o.log_tail;
  ej["outputs_skipped"] = skipped;
  ej["input"] = in.string();
  ej["faults"] = opt.faults.empty() ? Json() : Json(opt.faults.string());
  return ej;
}

/// --eval: metrics.json (and errors.csv) of the poses as written to estimate.tum (what
/// `vifault eval` of that file sees), with the estimator's status and coverage.
void write_external_metrics(const fs::path& dir, const Sequence& nominal, const EstimatorSpec& e,
                            const EstimatorOutcome& o, const PoseCoverage& cov,
                            const Json& first_pose, const std::string* events) {
  std::vector<StampedPose> ref;
  for (const auto& g : nominal.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
  metrics::EvalOptions eo;
  if (events && !events->empty())
    eo.fault_windows = metrics::parse_fault_windows(*events, "fault_events.csv");
  const std::vector<StampedPose> poses = read_tum(dir / "estimate.tum");
  Json mj = Json::object();
  if (poses.size() >= 2 && !ref.empty()) {
    try {
      const metrics::Evaluation ev = metrics::evaluate(poses, ref, eo);
      mj = metrics::to_json(ev);
      write_text_file(dir / "errors.csv", metrics::error_series_csv(ev));
    } catch (const InputError& err) {
      mj["error"] = err.what();  // e.g. no pose matches the ground truth
    }
  }
  mj["estimator"] = {{"name", e.name},
                     {"status", o.status},
                     {"coverage", cov.coverage},
                     {"time_to_first_pose_s", first_pose}};
  write_text_file(dir / "metrics.json", mj.dump(2) + "\n");
}

}  // namespace

int run_external_command(const fs::path& in, const fs::path& out, const EstimatorSpec& e,
                         const ExternalRunOptions& opt) {
  if (e.internal) throw InputError("run_external_command: the internal estimator runs in process");
  std::optional<faults::FaultPlan> plan;
  if (!opt.faults.empty()) plan = faults::load_fault_plan(opt.faults);
  const Sequence nominal = read_euroc(in);
  AtomicOutputDir dir(out, opt.force);
  // Scratch space inside the output's temporary folder: on the output's file system (usually
  // that of a campaign's cached sequence, so hard links work), removed before the commit, and
  // with the temporary folder on every other way out.
  std::optional<TempDir> scratch_dir;
  scratch_dir.emplace(dir.path() / ".work");
  const TempDir& scratch = *scratch_dir;
  fs::path seq_dir = in;
  // The fault files, read before the estimator runs (it could change anything it can reach).
  std::vector<std::pair<std::string, std::string>> fault_files;
  if (plan) {
    seq_dir = scratch.path / "sequence";
    faults::write_faulted_sequence(nominal, *plan, seq_dir, false, opt.faults.string());
    for (const char* f : {"fault_events.csv", "fault_summary.json", "fault_plan.json"})
      fault_files.emplace_back(f, read_text_file(seq_dir / f));
  }
  const fs::path calib = scratch.path / "calib";
  const fs::path est_out = scratch.path / "out";
  fs::create_directories(est_out);
  write_kalibr(nominal, calib);
  // Faults leave the calibration as it is: the nominal sequence's extrinsic converts a cam0
  // trajectory.
  EstimatorOutcome o =
      run_estimator(e, seq_dir, est_out, calib, dir.path() / "estimator.log", nominal);
  // The estimator and all it started are gone. The output folder keeps only what vifault
  // writes now: whatever else is there (something written outside {out}, a link planted where
  // an output will go) is removed, not followed.
  const int stray = remove_strays(dir.path());
  if (stray > 0) {
    o.detail += std::string(o.detail.empty() ? "" : "; ") + "removed " + std::to_string(stray) +
                " file(s) it wrote outside {out}";
  }
  // The log keeps its last 200 lines (an estimator may print megabytes).
  write_text_file(dir.path() / "estimator.log", o.log_kept);
  for (const auto& [name, text] : fault_files) write_text_file(dir.path() / name, text);

  const PoseCoverage cov = pose_coverage(o.poses, nominal.cam0.t_ns);
  // A TUM trajectory of the body frame is kept as the estimator wrote it (read back, it gives
  // the same poses); anything else is written from the converted poses.
  const fs::path traj = est_out / e.trajectory;
  if (e.format == "tum" && e.frame == "body" && !o.poses.empty()) {
    write_text_file(dir.path() / "estimate.tum", read_text_file(traj));
  } else {
    write_tum(dir.path() / "estimate.tum", o.poses);
  }
  const Json skipped = copy_outputs(est_out, dir.path() / "estimator_out");
  const Json ej = estimator_record(e, o, cov, skipped, in, opt);
  write_text_file(dir.path() / "estimator.json", ej.dump(2) + "\n");
  if (opt.eval)
    write_external_metrics(dir.path(), nominal, e, o, cov, ej["time_to_first_pose_s"],
                           plan ? &fault_files.front().second : nullptr);  // fault_events.csv
  scratch_dir.reset();
  dir.commit();
  if (o.status != "ok") {
    // Escaped: the detail may quote what the estimator wrote.
    std::fprintf(stderr, "vifault: estimator %s: %s (%s); see %s\n", e.name.c_str(),
                 o.status.c_str(), escape_control(o.detail).c_str(),
                 escape_control((out / "estimator.log").string()).c_str());
    return kExitEstimatorFailed;
  }
  return 0;
}

}  // namespace vifault::app
