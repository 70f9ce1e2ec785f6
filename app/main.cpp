// The vifault command line: subcommands registered from app/cmd_*.cpp.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "vifault/app/command.hpp"
#include "vifault/app/process.hpp"
#include "vifault/app/version.hpp"
#include "vifault/core/allocator.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault_commands.inc"  // generated: VIFAULT_COMMAND(name) for every cmd_<name>.cpp

namespace vifault::app {
#define VIFAULT_COMMAND(name) void add_##name##_command(CLI::App& app, Action& action);
VIFAULT_COMMANDS
#undef VIFAULT_COMMAND
}  // namespace vifault::app

namespace {

/// One line: newlines of a CLI11 message become spaces.
std::string one_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

/// Prints "vifault: error: MESSAGE" with the control bytes of MESSAGE escaped (a path or an
/// estimator's text cannot break the line or reach the terminal raw). The one exception: a
/// newline followed by two spaces, how a config's further problems are listed, is kept.
void print_error(const std::string& msg) {
  std::string out;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t nl = msg.find("\n  ", pos);
    out += vifault::escape_control(std::string_view(msg).substr(pos, nl - pos));
    if (nl == std::string::npos) break;
    out += "\n  ";
    pos = nl + 3;
  }
  std::fprintf(stderr, "vifault: error: %s\n", out.c_str());
}

/// The message after "vifault: error: " for a command line CLI11 refused: names the offending
/// word (unknown subcommand, unknown option, unexpected argument) and the subcommand it was
/// given to, and where the help is.
std::string describe_parse_error(CLI::App& cli, const CLI::ParseError& e) {
  // The subcommands parsed so far, outermost first ("campaign", "merge").
  std::vector<CLI::App*> chain{&cli};
  while (!chain.back()->get_subcommands().empty())
    chain.push_back(chain.back()->get_subcommands().front());
  // Words no parser took: CLI11 keeps them in the (sub)command that saw them, which is the one
  // the message names ("vifault --bogus run ..." is the top level's unknown option).
  std::string word;
  std::size_t scope = chain.size() - 1;
  for (std::size_t i = chain.size(); i-- > 0 && word.empty();) {
    const auto left = chain[i]->remaining(false);
    if (!left.empty()) {
      word = left.front();
      scope = i;
    }
  }
  std::string name;
  for (std::size_t i = 1; i <= scope; ++i) name += (i > 1 ? " " : "") + chain[i]->get_name();
  const std::string help = " (see vifault " + (name.empty() ? "" : name + " ") + "--help)";
  const std::string where = name.empty() ? "" : name + ": ";
  if (!word.empty()) {
    if (word.size() > 1 && word[0] == '-') return where + "unknown option '" + word + "'" + help;
    if (scope == 0) return "unknown subcommand '" + word + "'" + help;
    return where + "unexpected argument '" + word + "'" + help;
  }
  if (chain.size() == 1 && dynamic_cast<const CLI::RequiredError*>(&e) != nullptr) {
    std::string names;
    for (const CLI::App* sub : cli.get_subcommands([](CLI::App*) { return true; }))
      names += (names.empty() ? "" : ", ") + sub->get_name();
    return "no subcommand given; expected one of " + names + help;
  }
  return where + one_line(e.what()) + help;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace vifault;
  tune_allocator_for_filtering();
  // Past a file-size limit (RLIMIT_FSIZE) the kernel sends SIGXFSZ, whose default action kills
  // the process before any clean-up; ignored, the write fails with EFBIG instead, the output
  // writers report it and remove their temporary files.
  std::signal(SIGXFSZ, SIG_IGN);
  // A vifault started by `vifault campaign` ends with the campaign (app/process.hpp).
  if (!app::apply_parent_tie()) {
    std::fprintf(stderr, "vifault: error: the campaign that started this run is gone\n");
    return kExitRuntimeFailure;
  }
  CLI::App cli(
      "vifault: synthetic visual-inertial data, sensor faults and VIO for XR tracking studies",
      "vifault");
  cli.set_version_flag("--version", app::kVersionLine);
  cli.require_subcommand(1);
  app::Action action;
#define VIFAULT_COMMAND(name) app::add_##name##_command(cli, action);
  VIFAULT_COMMANDS
#undef VIFAULT_COMMAND
  try {
    cli.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return cli.exit(e);  // --help, --version
  } catch (const CLI::ParseError& e) {
    print_error(describe_parse_error(cli, e));
    return kExitInputError;
  }
  if (!action) {
    std::fprintf(stderr, "vifault: error: nothing to do (see vifault --help)\n");
    return kExitInputError;
  }
  try {
    return action();
  } catch (const InputError& e) {
    print_error(e.what());
    return kExitInputError;
  } catch (const std::exception& e) {  // RuntimeFailure and the rest
    print_error(e.what());
    return kExitRuntimeFailure;
  }
}
