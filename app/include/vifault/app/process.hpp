#pragma once
// vifault's child processes, the one layer through which the campaign, the estimator runner
// and the report start other programs:
//   - the stop signal: while a StopSignals lives, SIGINT and SIGTERM only record the signal,
//     which the waiting code passes on to its children;
//   - spawn_child / run_child: a vifault command or a script, stdout and stderr into a log;
//   - run_supervised: an outside command (an estimator) such that nothing it starts outlives
//     it. A small supervisor process (a fork of vifault, a child subreaper) starts the command
//     in a process group of its own with its resource limits and timeout (SIGTERM, then
//     SIGKILL), and once the command has ended kills every process it left behind, also those
//     that left the group with setsid() or double-forked. If vifault itself dies, even of
//     SIGKILL, the kernel tells the supervisor (PR_SET_PDEATHSIG), which kills the command and
//     all it started.
// The exit statuses are named in core/error.hpp.
#include <sys/resource.h>
#include <sys/types.h>

#include <csignal>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace vifault::app {

/// While it lives, SIGINT and SIGTERM only record the signal (stop_signal(); cleared when it
/// is made); the previous handlers are restored when it goes.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

 private:
  struct sigaction old_int_ {}, old_term_ {};
};
/// The SIGINT or SIGTERM received (0 if none) since the last clear_stop_signal().
int stop_signal();
void clear_stop_signal();

/// A child's exit code from its wait status: its exit status, or 128 + the killing signal.
int exit_code(int wait_status);

struct ChildOptions {
  std::vector<std::string> argv;  ///< argv[0]: a path, or a name looked up on PATH
  /// Its stdout and stderr, stdin from /dev/null (empty: all three inherited).
  std::filesystem::path log;
  /// A vifault started by a campaign: ends with it (kParentTieEnv).
  bool tie_to_parent = false;
};
/// Starts the child; returns its pid. RuntimeFailure naming argv[0] if it cannot be started.
pid_t spawn_child(const ChildOptions& c);
/// spawn_child() and wait; a stop signal received meanwhile is passed on to the child
/// (SIGTERM). Returns its wait status; RuntimeFailure if it was lost.
int run_child(const ChildOptions& c);


/// The environment variable through which `vifault campaign` ties each vifault it starts to
/// itself: "VIFAULT_PARENT_TIE=PID". Such a vifault asks to be sent SIGTERM when PID dies
/// (PR_SET_PDEATHSIG) and removes the variable, so that the estimators it runs do not see it.
inline constexpr const char* kParentTieEnv = "VIFAULT_PARENT_TIE";
/// Called first by the vifault binary: applies the tie when the variable is set. False when
/// the parent it names is already gone (the caller should exit at once).
bool apply_parent_tie();

struct SupervisedCommand {
  std::vector<std::string> argv;  ///< argv[0] is looked up on PATH
  std::vector<std::string> env;   ///< "KEY=value", the whole environment
  std::filesystem::path cwd;
  int output_fd = -1;               ///< its stdout and stderr (stdin is /dev/null)
  std::uint64_t memory_bytes = 0;   ///< RLIMIT_AS of the command; 0: none
  double timeout_s = 0.0;           ///< > 0: SIGTERM to its group then, SIGKILL 2 s later
};

struct SupervisedResult {
  bool exec_failed = false;  ///< the command could not be started (exec_errno says why)
  int exec_errno = 0;
  int wait_status = 0;      ///< of the command, as waitpid gives it
  struct rusage usage {};   ///< of the command and of the children it waited for
  bool timed_out = false;
  int stop_signal = 0;      ///< the SIGINT / SIGTERM that stopped the run (0: none)
  int left_behind = 0;      ///< processes still running after the command ended, killed
  double wall_s = 0.0;
};

/// Runs `cmd` to its end (or its timeout, or a stop signal while a StopSignals lives) and
/// returns once it and every process it started are gone. Throws RuntimeFailure when the
/// supervisor cannot be started.
SupervisedResult run_supervised(const SupervisedCommand& cmd);

}  // namespace vifault::app
