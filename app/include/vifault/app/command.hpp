#pragma once
// Each subcommand lives in app/cmd_<name>.cpp and defines
//   void vifault::app::add_<name>_command(CLI::App& app, Action& action);
// which registers the subcommand on `app` and, in its callback, sets `action` to the work to
// run. CMake generates the list of commands from the cmd_*.cpp files (see app/CMakeLists.txt).
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace vifault::app {

/// The work of the selected subcommand; returns the process exit status.
using Action = std::function<int()>;

/// Quotes a string for /bin/sh ('...' with embedded quotes escaped).
std::string shell_quote(const std::string& s);
/// A file name from any text: characters other than [A-Za-z0-9._-] become '_'.
std::string safe_file_name(const std::string& s);

/// Prints a progress line ("\r<label> 42% eta 12 s") to stderr when stderr is a terminal or
/// VIFAULT_PROGRESS=1; otherwise prints at most one line per 10%.
class Progress {
 public:
  Progress(std::string label, std::size_t total);
  void update(std::size_t done);
  void finish();

 private:
  std::string label_;
  std::size_t total_;
  double t0_;
  int last_decile_ = -1;
  double last_print_ = -1.0;
  bool tty_;
};

}  // namespace vifault::app
