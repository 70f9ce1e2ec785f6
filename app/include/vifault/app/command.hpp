#pragma once
// Each subcommand lives in app/cmd_<name>.cpp and defines
//   void vifault::app::add_<name>_command(CLI::App& app, Action& action);
// which registers the subcommand on `app` and, in its callback, sets `action` to the work to
// run. CMake generates the list of commands from the cmd_*.cpp files (see app/CMakeLists.txt).
#include <cstdint>
#include <functional>
#include <limits>
#include <string>

#include <CLI/CLI.hpp>

namespace vifault::app {

/// The work of the selected subcommand; returns the process exit status.
using Action = std::function<int()>;

/// The check of every numeric command-line option, applied to its text before CLI11 converts
/// it: a decimal number (no NaN, no Inf, nothing beyond the range of double or of the target
/// integer, no octal or hexadecimal reading of the digits) within [lo, hi], or (lo, hi] with
/// `lo_open`. A refused value is CLI11's ValidationError naming the option, which main()
/// prints as one `vifault: error:` line with exit status 2: "--max-dt: 'nan' is not a finite
/// number". CLI11 alone takes "nan" and "1e999" (Inf) for a double and wraps "-1" into
/// 2^64-1 for an unsigned.
CLI::Validator real_in(double lo, double hi, bool lo_open = false);
/// Integers in [lo, hi]; the text is rewritten as plain decimal digits, so that CLI11 reads the
/// value that was checked ("010" is ten, not octal eight).
CLI::Validator integer_in(long long lo, long long hi);
CLI::Validator unsigned_in(std::uint64_t lo = 0,
                           std::uint64_t hi = std::numeric_limits<std::uint64_t>::max());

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
