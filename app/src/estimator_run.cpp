// Running an external estimator: the child process, its status, and `vifault run --estimator`.
#include "vifault/app/estimator.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <optional>
#include <thread>

#include "vifault/app/command.hpp"
#include "vifault/app/kalibr.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/faults/faulted_sequence.hpp"
#include "vifault/metrics/evaluate.hpp"
#include "vifault/metrics/fault_windows.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

// Set by SIGINT / SIGTERM while an estimator runs (a handler can only set a flag).
volatile sig_atomic_t g_stop = 0;
void on_stop(int sig) { g_stop = sig; }

// Replaces every {key} of `vars` in `s`; an unknown {word} is left as it is.
std::string substitute(std::string s, const std::map<std::string, std::string>& vars) {
  for (const auto& [k, v] : vars) {
    const std::string pat = "{" + k + "}";
    for (std::size_t p = s.find(pat); p != std::string::npos; p = s.find(pat, p + v.size()))
      s.replace(p, pat.size(), v);
  }
  return s;
}

// The last `n` lines of a file (at most its last 64 KiB).
std::string tail_lines(const fs::path& file, int n) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "";
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 65536);
  in.seekg(from);
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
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

// Blocks SIGINT / SIGTERM into a flag for its lifetime (restoring the old handlers).
struct StopFlag {
  struct sigaction old_int {}, old_term {};
  StopFlag() {
    g_stop = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
  }
  ~StopFlag() {
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
  }
};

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

std::vector<StampedPose> read_poses(const EstimatorSpec& e, const fs::path& file,
                                    const Sequence& seq) {
  std::vector<StampedPose> poses;
  if (e.format == "tum") {
    poses = read_tum(file);
  } else {
    for (const auto& g : read_groundtruth_csv(file)) poses.push_back({g.t_ns, g.T_W_B});
  }
  if (e.frame == "cam0") {
    // T_W_B = T_W_C0 * T_C0_B.
    const Pose T_C_B = seq.cam0.calib.T_B_C.inverse();
    for (auto& p : poses) p.T = p.T * T_C_B;
  }
  return poses;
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
  std::vector<std::string> args;
  for (const auto& a : e.command) args.push_back(substitute(a, vars));
  std::vector<std::string> envs;
  for (char** p = environ; *p; ++p) {
    const std::string kv = *p;
    const std::string k = kv.substr(0, kv.find('='));
    if (!e.env.count(k)) envs.push_back(kv);
  }
  for (const auto& [k, v] : e.env) envs.push_back(k + "=" + substitute(v, vars));
  std::vector<char*> argv, envp;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (auto& s : envs) envp.push_back(s.data());
  envp.push_back(nullptr);

  const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd < 0) throw RuntimeFailure(log.string() + ": cannot write: " + std::strerror(errno));
  // The child reports a failed exec through this pipe (closed on a successful exec).
  int pfd[2];
  if (::pipe2(pfd, O_CLOEXEC) != 0) {
    ::close(log_fd);
    throw RuntimeFailure(std::string("cannot create a pipe: ") + std::strerror(errno));
  }
  StopFlag stop;
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    ::close(pfd[0]);
    ::close(pfd[1]);
    throw RuntimeFailure(std::string("cannot start ") + args[0] + ": " + std::strerror(errno));
  }
  if (pid == 0) {
    // Child: own process group (so that a timeout kills everything it started), output to the
    // log, no input, default signal handling, the memory limit, then exec.
    ::setpgid(0, 0);
    struct sigaction dfl {};
    dfl.sa_handler = SIG_DFL;
    sigaction(SIGINT, &dfl, nullptr);
    sigaction(SIGTERM, &dfl, nullptr);
    sigaction(SIGXFSZ, &dfl, nullptr);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    if (e.memory_mb > 0.0) {
      const rlim_t bytes = static_cast<rlim_t>(e.memory_mb * 1024.0 * 1024.0);
      struct rlimit rl {bytes, bytes};
      ::setrlimit(RLIMIT_AS, &rl);
    }
    if (::chdir(out.c_str()) != 0) _exit(127);
    ::execvpe(argv[0], argv.data(), envp.data());
    const int err = errno;
    if (::write(pfd[1], &err, sizeof err) < 0) {
    }
    _exit(127);
  }
  ::setpgid(pid, pid);  // also here, so that killpg works even before the child ran
  ::close(pfd[1]);
  ::close(log_fd);
  int exec_errno = 0;
  const bool exec_failed = ::read(pfd[0], &exec_errno, sizeof exec_errno) == sizeof exec_errno;
  ::close(pfd[0]);

  EstimatorOutcome o;
  int status = 0;
  struct rusage ru {};
  bool timed_out = false;
  std::optional<Clock::time_point> term_sent;
  for (;;) {
    const pid_t r = ::wait4(pid, &status, WNOHANG, &ru);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) break;
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    if ((g_stop || elapsed > e.timeout_s) && !term_sent) {
      timed_out = !g_stop;
      ::killpg(pid, SIGTERM);
      term_sent = Clock::now();
    }
    if (term_sent && Clock::now() - *term_sent > std::chrono::seconds(2)) ::killpg(pid, SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(elapsed < 1.0 ? 2 : 20));
  }
  // Whatever it left behind in its group (a background child) goes with it.
  ::killpg(pid, SIGKILL);
  o.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  o.cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
            1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
  o.log_tail = tail_lines(log, 20);
  if (g_stop) {
    throw RuntimeFailure("interrupted by signal " + std::to_string(g_stop) + " while " + e.name +
                         " ran; its process group was killed");
  }
  if (exec_failed) {
    o.status = "crashed";
    o.exit_code = 127;
    o.detail = "cannot start " + args[0] + ": " + std::strerror(exec_errno);
    return o;
  }
  if (WIFSIGNALED(status)) {
    o.signal = WTERMSIG(status);
  } else if (WIFEXITED(status)) {
    o.exit_code = WEXITSTATUS(status);
  }
  if (timed_out) {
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
  // Whatever it wrote is read, also after a crash or a timeout (what it had by then).
  const fs::path traj = out / e.trajectory;
  if (!fs::exists(traj)) {
    if (o.status == "ok") {
      o.status = "no_output";
      o.detail = "it wrote no " + e.trajectory;
    }
    return o;
  }
  try {
    o.poses = read_poses(e, traj, seq);
  } catch (const InputError& err) {
    o.poses.clear();
    if (o.status == "ok") o.status = "bad_output";
    // Named as the estimator knows it ({out}/...), not by the temporary folder.
    std::string what = err.what();
    const std::string prefix = traj.string();
    if (what.rfind(prefix, 0) == 0) what = e.trajectory + what.substr(prefix.size());
    o.detail += (o.detail.empty() ? "" : "; ") + what;
    return o;
  }
  if (o.poses.empty() && o.status == "ok") {
    o.status = "no_output";
    o.detail = e.trajectory + " holds no pose";
  }
  return o;
}

int run_external_command(const fs::path& in, const fs::path& out, const EstimatorSpec& e,
                         const ExternalRunOptions& opt) {
  if (e.internal) throw InputError("run_external_command: the internal estimator runs in process");
  std::optional<faults::FaultPlan> plan;
  if (!opt.faults.empty()) plan = faults::load_fault_plan(opt.faults);
  const Sequence nominal = read_euroc(in);
  AtomicOutputDir dir(out, opt.force);
  // Scratch folders beside the output's temporary folder (same file system as the output, so
  // usually as a campaign's cached sequence: hard links work), removed on every way out.
  // Scratch space inside the output's temporary folder: on the output's file system (usually
  // that of a campaign's cached sequence, so hard links work), removed before the commit, and
  // with the temporary folder on every other way out.
  std::optional<TempDir> scratch_dir;
  scratch_dir.emplace(dir.path() / ".work");
  const TempDir& scratch = *scratch_dir;
  fs::path seq_dir = in;
  if (plan) {
    seq_dir = scratch.path / "sequence";
    faults::write_faulted_sequence(nominal, *plan, seq_dir, false, opt.faults.string());
  }
  const fs::path calib = scratch.path / "calib";
  const fs::path est_out = scratch.path / "out";
  fs::create_directories(est_out);
  write_kalibr(nominal, calib);
  // Faults leave the calibration as it is: the nominal sequence's extrinsic converts a cam0
  // trajectory.
  EstimatorOutcome o =
      run_estimator(e, seq_dir, est_out, calib, dir.path() / "estimator.log", nominal);
  // The log keeps its last 200 lines (an estimator may print megabytes).
  write_text_file(dir.path() / "estimator.log", tail_lines(dir.path() / "estimator.log", 200));

  const PoseCoverage cov = pose_coverage(o.poses, nominal.cam0.t_ns);
  // A TUM trajectory of the body frame is kept as the estimator wrote it (read back, it gives
  // the same poses); anything else is written from the converted poses.
  const fs::path traj = est_out / e.trajectory;
  if (e.format == "tum" && e.frame == "body" && !o.poses.empty()) {
    fs::copy_file(traj, dir.path() / "estimate.tum");
  } else {
    write_tum(dir.path() / "estimate.tum", o.poses);
  }
  // What else it wrote (its timing, its config, its own logs) is kept in DIR/estimator_out/,
  // except files over 16 MiB or beyond 64 MiB in all, which are listed instead.
  Json skipped = Json::array();
  {
    std::uintmax_t total = 0;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(est_out, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (!it->is_regular_file()) continue;
      const fs::path rel = fs::relative(it->path(), est_out);
      const std::uintmax_t size = it->file_size();
      if (size > (16u << 20) || total + size > (64u << 20)) {
        skipped.push_back(rel.string());
        continue;
      }
      total += size;
      const fs::path dst = dir.path() / "estimator_out" / rel;
      fs::create_directories(dst.parent_path());
      fs::copy_file(it->path(), dst);
    }
  }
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
  write_text_file(dir.path() / "estimator.json", ej.dump(2) + "\n");
  if (plan) {
    for (const char* f : {"fault_events.csv", "fault_summary.json", "fault_plan.json"})
      fs::copy_file(seq_dir / f, dir.path() / f);
  }
  if (opt.eval) {
    std::vector<StampedPose> ref;
    for (const auto& g : nominal.groundtruth) ref.push_back({g.t_ns, g.T_W_B});
    metrics::EvalOptions eo;
    if (plan) {
      const std::string events = read_text_file(seq_dir / "fault_events.csv");
      if (!events.empty()) eo.fault_windows = metrics::parse_fault_windows(events, "fault_events.csv");
    }
    // The poses as written to estimate.tum (what `vifault eval` of that file sees).
    const std::vector<StampedPose> poses = read_tum(dir.path() / "estimate.tum");
    Json mj = Json::object();
    if (poses.size() >= 2 && !ref.empty()) {
      try {
        const metrics::Evaluation ev = metrics::evaluate(poses, ref, eo);
        mj = metrics::to_json(ev);
        write_text_file(dir.path() / "errors.csv", metrics::error_series_csv(ev));
      } catch (const InputError& err) {
        mj["error"] = err.what();  // e.g. no pose matches the ground truth
      }
    }
    mj["estimator"] = {{"name", e.name},
                       {"status", o.status},
                       {"coverage", cov.coverage},
                       {"time_to_first_pose_s", ej["time_to_first_pose_s"]}};
    write_text_file(dir.path() / "metrics.json", mj.dump(2) + "\n");
  }
  scratch_dir.reset();
  dir.commit();
  if (o.status != "ok") {
    std::fprintf(stderr, "vifault: estimator %s: %s (%s); see %s\n", e.name.c_str(),
                 o.status.c_str(), o.detail.c_str(), (out / "estimator.log").c_str());
    return 3;
  }
  return 0;
}

}  // namespace vifault::app
