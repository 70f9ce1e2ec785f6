// The vifault command line: subcommands registered from app/cmd_*.cpp.
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "vifault/app/command.hpp"
#include "vifault/app/version.hpp"
#include "vifault/core/allocator.hpp"
#include "vifault/core/error.hpp"
#include "vifault_commands.inc"  // generated: VIFAULT_COMMAND(name) for every cmd_<name>.cpp

namespace vifault::app {
#define VIFAULT_COMMAND(name) void add_##name##_command(CLI::App& app, Action& action);
VIFAULT_COMMANDS
#undef VIFAULT_COMMAND
}  // namespace vifault::app

int main(int argc, char** argv) {
  using namespace vifault;
  tune_allocator_for_filtering();
  CLI::App cli("vifault: synthetic visual-inertial data, sensor faults and VIO for XR tracking studies",
               "vifault");
  cli.set_version_flag("--version", std::string("vifault ") + app::kVersion);
  cli.require_subcommand(1);
  app::Action action;
#define VIFAULT_COMMAND(name) app::add_##name##_command(cli, action);
  VIFAULT_COMMANDS
#undef VIFAULT_COMMAND
  try {
    cli.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return cli.exit(e);
  } catch (const CLI::ParseError& e) {
    cli.exit(e);
    return 2;
  }
  try {
    return action ? action() : 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "vifault: error: %s\n", e.what());
    return 2;
  } catch (const RuntimeFailure& e) {
    std::fprintf(stderr, "vifault: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vifault: error: %s\n", e.what());
    return 1;
  }
}
