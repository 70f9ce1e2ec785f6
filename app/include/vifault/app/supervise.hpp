#pragma once
// Running an outside command so that nothing it starts outlives it: a small supervisor process
// (a fork of vifault, a child subreaper) starts the command in a process group of its own and,
// once the command has ended, kills every process it left behind, also those that left the
// group with setsid() or double-forked. If vifault itself dies, even of SIGKILL, the kernel
// tells the supervisor (PR_SET_PDEATHSIG), which kills the command and all it started.
#include <sys/resource.h>

#include <csignal>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace vifault::app {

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

/// Runs `cmd` to its end (or its timeout, or until `stop` is set by a signal handler) and
/// returns once it and every process it started are gone. Throws RuntimeFailure when the
/// supervisor cannot be started.
SupervisedResult run_supervised(const SupervisedCommand& cmd, const volatile sig_atomic_t& stop);

}  // namespace vifault::app
