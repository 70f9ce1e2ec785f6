// The supervisor of an outside command (see process.hpp). After the fork the supervisor uses
// system calls only (no allocation, no stdio): vifault may have had other threads at the fork.
#include "vifault/app/process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <optional>

#include "vifault/core/error.hpp"

namespace vifault::app {

namespace {

// What the supervisor tells vifault, in this order, through a pipe.
struct Started {
  pid_t pid;
  int exec_errno;  // 0: the exec succeeded
};
struct Ended {
  int wait_status;
  struct rusage usage;
  int left_behind;
};

volatile sig_atomic_t g_parent_gone = 0;
void on_parent_gone(int) { g_parent_gone = 1; }

bool write_all(int fd, const void* p, std::size_t n) {
  const char* c = static_cast<const char*>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd, c, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    c += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

// Reads exactly n bytes (false on EOF or error).
bool read_all(int fd, void* p, std::size_t n) {
  char* c = static_cast<char*>(p);
  while (n > 0) {
    const ssize_t r = ::read(fd, c, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    c += r;
    n -= static_cast<std::size_t>(r);
  }
  return true;
}

// The parent pid and the state letter of /proc/PID/stat (the fields after the parenthesised
// command name, which may itself hold spaces and parentheses); false if it is gone.
bool read_stat(const char* pid_name, pid_t& ppid, char& state) {
  char path[64] = "/proc/";
  std::size_t n = std::strlen(path);
  for (const char* q = pid_name; *q && n + 6 < sizeof path; ++q) path[n++] = *q;
  std::memcpy(path + n, "/stat", 6);
  const int fd = ::open(path, O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  char buf[512];
  const ssize_t r = ::read(fd, buf, sizeof buf - 1);
  ::close(fd);
  if (r <= 0) return false;
  buf[r] = '\0';
  const char* q = std::strrchr(buf, ')');
  if (!q) return false;
  ++q;  // ") S PPID ..."
  while (*q == ' ') ++q;
  state = *q;
  while (*q && *q != ' ') ++q;
  while (*q == ' ') ++q;
  long p = 0;
  bool any = false;
  for (; *q >= '0' && *q <= '9'; ++q, any = true) p = p * 10 + (*q - '0');
  ppid = static_cast<pid_t>(p);
  return any;
}

// The processes killed so far (to count each once), without allocating.
struct KilledSet {
  pid_t pids[4096];
  int n = 0;
  bool insert(pid_t p) {
    for (int i = 0; i < n; ++i)
      if (pids[i] == p) return false;
    if (n < 4096) pids[n++] = p;
    return true;
  }
};

// SIGKILLs every running child of this process (as a subreaper, every orphaned descendant
// becomes one); newly killed ones go into `killed`.
void kill_children(KilledSet& killed) {
  const int dir = ::open("/proc", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir < 0) return;
  const pid_t self = ::getpid();
  alignas(8) char buf[8192];
  for (;;) {
    const long n = ::syscall(SYS_getdents64, dir, buf, sizeof buf);
    if (n <= 0) break;
    for (long off = 0; off < n;) {
      // struct linux_dirent64: ino (8), off (8), reclen (2), type (1), name.
      unsigned short reclen = 0;
      std::memcpy(&reclen, buf + off + 16, sizeof reclen);
      const char* name = buf + off + 19;
      off += reclen;
      if (name[0] < '1' || name[0] > '9') continue;
      pid_t ppid = 0;
      char state = 0;
      if (!read_stat(name, ppid, state) || ppid != self || state == 'Z') continue;
      long pid = 0;
      for (const char* q = name; *q >= '0' && *q <= '9'; ++q) pid = pid * 10 + (*q - '0');
      if (::kill(static_cast<pid_t>(pid), SIGKILL) == 0) killed.insert(static_cast<pid_t>(pid));
    }
  }
  ::close(dir);
}

// Kills and reaps everything below the supervisor, round after round: a killed process's own
// children are handed to the supervisor only as it dies. Returns how many were running.
int kill_all_descendants() {
  static KilledSet killed;  // static: 16 KiB is more than a stack should hold here
  killed.n = 0;
  for (int round = 0; round < 20000; ++round) {  // 20 s at most (a process stuck in the kernel)
    kill_children(killed);
    pid_t r = 0;
    while ((r = ::waitpid(-1, nullptr, WNOHANG)) > 0 || (r < 0 && errno == EINTR)) {
    }
    if (r < 0) break;  // ECHILD: nothing left
    const struct timespec ms {0, 1000000};
    ::nanosleep(&ms, nullptr);
  }
  return killed.n;
}

[[noreturn]] void exec_command(const SupervisedCommand& cmd, char* const* argv, char* const* envp,
                               int err_fd, pid_t supervisor) {
  ::setpgid(0, 0);
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // the supervisor gone means the run is over
  if (::getppid() != supervisor) _exit(127);
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  for (const int s : {SIGINT, SIGTERM, SIGXFSZ, SIGPIPE, SIGCHLD}) sigaction(s, &dfl, nullptr);
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  const int null_fd = ::open("/dev/null", O_RDONLY);
  if (null_fd >= 0) ::dup2(null_fd, 0);
  ::dup2(cmd.output_fd, 1);
  ::dup2(cmd.output_fd, 2);
  if (cmd.memory_bytes > 0) {
    struct rlimit rl {static_cast<rlim_t>(cmd.memory_bytes), static_cast<rlim_t>(cmd.memory_bytes)};
    ::setrlimit(RLIMIT_AS, &rl);
  }
  int err = 0;
  if (::chdir(cmd.cwd.c_str()) != 0) {
    err = errno;
  } else {
    ::execvpe(argv[0], argv, envp);
    err = errno;
  }
  if (!write_all(err_fd, &err, sizeof err)) _exit(127);
  _exit(127);
}

[[noreturn]] void supervise(const SupervisedCommand& cmd, char* const* argv, char* const* envp,
                            int report_fd, pid_t vifault) {
  ::prctl(PR_SET_CHILD_SUBREAPER, 1);
  struct sigaction sa {};
  sa.sa_handler = on_parent_gone;  // no SA_RESTART: a blocked wait returns EINTR
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigaction(SIGINT, &ign, nullptr);  // vifault decides what a Ctrl-C stops
  sigaction(SIGPIPE, &ign, nullptr);
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (::getppid() != vifault) _exit(1);  // vifault died before the prctl

  int err_pipe[2];
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) _exit(1);
  const pid_t self = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) _exit(1);
  if (pid == 0) exec_command(cmd, argv, envp, err_pipe[1], self);
  ::setpgid(pid, pid);  // also here, so that vifault's killpg works before the child ran
  ::close(err_pipe[1]);
  Started st{pid, 0};
  if (!read_all(err_pipe[0], &st.exec_errno, sizeof st.exec_errno)) st.exec_errno = 0;
  ::close(err_pipe[0]);
  write_all(report_fd, &st, sizeof st);

  Ended end{};
  for (;;) {
    const pid_t r = ::wait4(pid, &end.wait_status, 0, &end.usage);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) break;
    if (g_parent_gone) ::killpg(pid, SIGKILL);
  }
  // Whatever is left, in its group or not: every one is a descendant of the supervisor.
  end.left_behind = kill_all_descendants();
  write_all(report_fd, &end, sizeof end);
  _exit(0);
}

}  // namespace

bool apply_parent_tie() {
  const char* v = std::getenv(kParentTieEnv);
  if (v == nullptr) return true;
  char* end = nullptr;
  const long pid = std::strtol(v, &end, 10);
  const bool valid = end != v && *end == '\0' && pid > 1;
  ::unsetenv(kParentTieEnv);
  if (!valid) return true;
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  return ::getppid() == static_cast<pid_t>(pid);  // it may have died before the prctl
}

SupervisedResult run_supervised(const SupervisedCommand& cmd) {
  // Everything the forked processes need is made before the fork.
  std::vector<std::string> args = cmd.argv, envs = cmd.env;
  if (args.empty()) throw RuntimeFailure("run_supervised: no command");
  std::vector<char*> argv, envp;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (auto& e : envs) envp.push_back(e.data());
  envp.push_back(nullptr);

  int report[2];
  if (::pipe2(report, O_CLOEXEC) != 0)
    throw RuntimeFailure(std::string("cannot create a pipe: ") + std::strerror(errno));
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const pid_t vifault = ::getpid();
  const pid_t sup = ::fork();
  if (sup < 0) {
    ::close(report[0]);
    ::close(report[1]);
    throw RuntimeFailure(std::string("cannot start ") + args[0] + ": " + std::strerror(errno));
  }
  if (sup == 0) {
    ::close(report[0]);
    supervise(cmd, argv.data(), envp.data(), report[1], vifault);
  }
  ::close(report[1]);

  SupervisedResult res;
  Started st{};
  const bool started = read_all(report[0], &st, sizeof st);
  res.exec_failed = started && st.exec_errno != 0;
  res.exec_errno = st.exec_errno;
  // Waits for the supervisor's second report, sending the timeout's and a stop's signals to
  // the command's group meanwhile.
  Ended end{};
  bool ended = false;
  std::optional<Clock::time_point> term_sent;
  while (started && !ended) {
    struct pollfd p {report[0], POLLIN, 0};
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const int r = ::poll(&p, 1, elapsed < 1.0 ? 2 : 20);
    if (r > 0) {
      ended = read_all(report[0], &end, sizeof end);
      break;
    }
    if (r < 0 && errno != EINTR) break;
    if ((stop_signal() || (cmd.timeout_s > 0.0 && elapsed > cmd.timeout_s)) && !term_sent) {
      res.timed_out = !stop_signal();
      res.stop_signal = stop_signal();
      ::killpg(st.pid, SIGTERM);
      term_sent = Clock::now();
    }
    if (term_sent && Clock::now() - *term_sent > std::chrono::seconds(2)) ::killpg(st.pid, SIGKILL);
  }
  ::close(report[0]);
  int sup_status = 0;
  while (::waitpid(sup, &sup_status, 0) < 0 && errno == EINTR) {
  }
  if (!started || !ended)
    throw RuntimeFailure("the supervisor of " + args[0] + " ended without a report");
  if (stop_signal() && !res.stop_signal) res.stop_signal = stop_signal();
  res.wait_status = end.wait_status;
  res.usage = end.usage;
  res.left_behind = end.left_behind;
  res.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return res;
}

}  // namespace vifault::app
