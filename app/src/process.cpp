// Child processes (process.hpp): the stop signal, spawn_child and run_child. run_supervised is
// in supervise.cpp.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "vifault/app/process.hpp"
#include "vifault/core/error.hpp"

extern char** environ;

namespace vifault::app {

namespace {

// Set by SIGINT/SIGTERM. A signal handler can only talk to the program through a variable of
// static storage; this is the one such global of vifault.
volatile sig_atomic_t g_stop_signal = 0;
void on_signal(int sig) { g_stop_signal = sig; }

}  // namespace

StopSignals::StopSignals() {
  g_stop_signal = 0;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &old_int_);
  sigaction(SIGTERM, &sa, &old_term_);
}

StopSignals::~StopSignals() {
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
}

int stop_signal() { return g_stop_signal; }

void clear_stop_signal() { g_stop_signal = 0; }

int exit_code(int wait_status) {
  return WIFEXITED(wait_status) ? WEXITSTATUS(wait_status) : 128 + WTERMSIG(wait_status);
}

pid_t spawn_child(const ChildOptions& c) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!c.log.empty()) {
    posix_spawn_file_actions_addopen(&fa, 1, c.log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  }
  std::vector<char*> argv;
  for (const auto& a : c.argv) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // A tied child ends with this process, even a SIGKILLed one (app/main.cpp reads this).
  std::string tie = std::string(kParentTieEnv) + "=" + std::to_string(::getpid());
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e)
    if (!c.tie_to_parent || std::strncmp(*e, kParentTieEnv, std::strlen(kParentTieEnv)) != 0 ||
        (*e)[std::strlen(kParentTieEnv)] != '=')
      envp.push_back(*e);
  if (c.tie_to_parent) envp.push_back(tie.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw RuntimeFailure("cannot start " + c.argv[0] + ": " + std::strerror(rc));
  return pid;
}

int run_child(const ChildOptions& c) {
  const pid_t pid = spawn_child(c);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw RuntimeFailure("lost the process of " + c.argv[0]);
    if (g_stop_signal) kill(pid, SIGTERM);
  }
  return status;
}

}  // namespace vifault::app
