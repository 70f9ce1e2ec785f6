#pragma once
// Running a command-line binary (vifault, a test tool) from the test suites.
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "test_util.hpp"

namespace vifault::test {

/// Single-quotes a shell word.
inline std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

/// How a command ran: its exit status (-1 when it did not exit normally), what it printed.
struct CliResult {
  int rc = -1;
  std::string out;  ///< stdout (with CliOptions::merge, stdout and stderr interleaved)
  std::string err;  ///< stderr (empty with CliOptions::merge)
};

struct CliOptions {
  /// Shell text before the binary, e.g. "cd DIR && exec timeout 60 " (a working directory,
  /// limits, environment, a wrapper command).
  std::string prefix;
  /// Folder of the captured output, `<tag>.stdout.txt` and `<tag>.stderr.txt`, left there for
  /// the test; empty: a temporary folder, removed afterwards.
  std::filesystem::path capture;
  std::string tag = "cli";
  bool merge = false;  ///< stderr into stdout (one file, `<tag>.stdout.txt`)
};

/// Runs `<exe> <args>` through /bin/sh (`exe` is quoted here, `args` already shell-quoted
/// where needed), stdout and stderr into files that are read back.
inline CliResult run_cli(const std::string& exe, const std::string& args,
                         const CliOptions& opt = {}) {
  std::optional<TempDir> tmp;
  if (opt.capture.empty()) tmp.emplace("cli");
  const std::filesystem::path dir = opt.capture.empty() ? tmp->path : opt.capture;
  const std::filesystem::path o = dir / (opt.tag + ".stdout.txt");
  const std::filesystem::path e = dir / (opt.tag + ".stderr.txt");
  std::string cmd = opt.prefix + shell_quote(exe) + " " + args + " >" + shell_quote(o.string());
  cmd += opt.merge ? std::string(" 2>&1") : " 2>" + shell_quote(e.string());
  CliResult r;
  r.rc = shell_status(cmd);
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
  };
  r.out = slurp(o);
  if (!opt.merge) r.err = slurp(e);
  return r;
}

}  // namespace vifault::test
