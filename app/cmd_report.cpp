// vifault report DIR [--paper results.json]: figures and a self-contained HTML page for a
// campaign folder (drawn by scripts/report.py with matplotlib).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "vifault/app/command.hpp"
#include "vifault/core/error.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

/// The python interpreter that has matplotlib: $VIFAULT_PYTHON, else Debian's /usr/bin/python3.
std::string report_python() {
  if (const char* p = std::getenv("VIFAULT_PYTHON")) return p;
  if (fs::exists("/usr/bin/python3")) return "/usr/bin/python3";
  return "python3";
}

/// The folder holding the files vifault ships beside its binary (scripts/report.py, data/):
/// $VIFAULT_HOME if set; else <prefix>/share/vifault for an installed binary at <prefix>/bin;
/// else the source tree the binary was built from.
fs::path resource_root() {
  if (const char* h = std::getenv("VIFAULT_HOME")) return h;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path share = exe.parent_path().parent_path() / "share" / "vifault";
    if (fs::exists(share / "scripts" / "report.py", ec)) return share;
  }
  return VIFAULT_SOURCE_DIR;
}

int make_report(const fs::path& dir, const fs::path& paper) {
  if (!fs::exists(dir / "results.json"))
    throw InputError(dir.string() + ": no results.json (run `vifault campaign` into it first)");
  const fs::path script = resource_root() / "scripts" / "report.py";
  if (!fs::exists(script)) throw RuntimeFailure(script.string() + ": report script not found");
  std::string cmd = shell_quote(report_python()) + " " + shell_quote(script.string()) + " " +
                    shell_quote(dir.string());
  if (!paper.empty()) cmd += " --paper " + shell_quote(paper.string());
  const int rc = std::system(cmd.c_str());
  if (rc == -1 || !WIFEXITED(rc)) throw RuntimeFailure("report: cannot run " + cmd);
  return WEXITSTATUS(rc) == 0 ? 0 : (WEXITSTATUS(rc) == 2 ? 2 : 1);
}

fs::path default_paper_results() {
  const fs::path p = resource_root() / "data" / "paper" / "table1.json";
  return fs::exists(p) ? p.lexically_normal() : fs::path();
}

void add_report_command(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("report", "Write figures and DIR/report/index.html for a campaign");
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
