// vifault report DIR [--paper results.json]: figures and a self-contained HTML page for a
// campaign folder (drawn by scripts/report.py with matplotlib).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "vifault/app/command.hpp"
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
  if (!fs::exists(dir / "results.json"))
    throw InputError(dir.string() + ": no results.json (run `vifault campaign` into it first)");
  const fs::path script = shipped_file("scripts/report.py");
  if (!fs::exists(script)) throw RuntimeFailure(script.string() + ": report script not found");
  std::string cmd = shell_quote(report_python()) + " " + shell_quote(script.string()) + " " +
                    shell_quote(dir.string());
  if (!paper.empty()) cmd += " --paper " + shell_quote(paper.string());
  const int rc = std::system(cmd.c_str());
  if (rc == -1 || !WIFEXITED(rc)) throw RuntimeFailure("report: cannot run " + cmd);
  return WEXITSTATUS(rc) == 0 ? 0 : (WEXITSTATUS(rc) == 2 ? 2 : 1);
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
