// vifault report DIR [--paper results.json]: figures and a self-contained HTML page for a
// campaign folder (drawn by scripts/report.py with matplotlib).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "vifault/app/command.hpp"
#include "vifault/app/process.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/resources.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

/// The python interpreter that has matplotlib: $VIFAULT_PYTHON, else Debian's /usr/bin/python3.
std::string report_python() {
  if (const char* p = std::getenv("VIFAULT_PYTHON")) return p;
  if (fs::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

/// A file the project ships (report script, the paper's numbers): found beside an installed
/// binary, else in the source tree this binary was built from (vifault/core/resources.hpp).
static fs::path shipped_file(const fs::path& relative) {
  return find_resource(relative, fs::path(VIFAULT_SOURCE_DIR) / relative);
}

int make_report(const fs::path& dir, const fs::path& paper) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw InputError(dir.string() + ": no such campaign output folder");
  if (!fs::exists(dir / "results.json", ec))
    throw InputError((dir / "results.json").string() +
                     ": file not found (run `vifault campaign` into " + dir.string() + " first)");
  const fs::path script = shipped_file("scripts/report.py");
  if (!fs::exists(script)) throw RuntimeFailure(script.string() + ": report script not found");
  // Started directly (no shell): a python that cannot be started is one error line here, and
  // the script's own errors are its one `vifault: error:` line (exit 2 for the campaign
  // folder's files, 1 otherwise).
  const std::string python = report_python();
  std::vector<std::string> args = {python, script.string(), dir.string()};
  if (!paper.empty()) {
    args.push_back("--paper");
    args.push_back(paper.string());
  }
  int status = 0;
  try {
    status = run_child({args, {}, false});
  } catch (const RuntimeFailure& e) {
    throw RuntimeFailure("report: " + std::string(e.what()) +
                         " (set VIFAULT_PYTHON to a python with matplotlib)");
  }
  if (WIFSIGNALED(status))
    throw RuntimeFailure("report: the report script was killed by signal " +
                         std::to_string(WTERMSIG(status)));
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 1;
  return code == 0 ? 0 : (code == 2 ? 2 : 1);
}

fs::path default_paper_results() {
  const fs::path p = shipped_file("data/paper/table1.json");
  return fs::exists(p) ? p.lexically_normal() : fs::path();
}

void add_report_command(CLI::App& app, Action& action) {
  auto* cmd =
      app.add_subcommand("report", "Write figures and DIR/report/index.html for a campaign");
  auto dir = std::make_shared<std::string>();
  auto paper = std::make_shared<std::string>();
  cmd->add_option("dir", *dir, "Campaign output folder")->required();
  cmd->add_option("--paper", *paper,
                  "The paper's numbers to compare with (default data/paper/table1.json)");
  cmd->callback([dir, paper, &action] {
    action = [dir, paper] {
      const fs::path p = paper->empty() ? default_paper_results() : fs::path(*paper);
      if (!paper->empty() && !fs::exists(p)) throw InputError(*paper + ": file not found");
      return make_report(*dir, p);
    };
  });
}

}  // namespace vifault::app
