#pragma once
// Where vifault finds the files it ships beside its binary: the report script, the default
// configs, campaigns, fault plans, data/ and the generated industrial room. One lookup for the
// whole program, so that an installed binary (<prefix>/bin/vifault with its files under
// <prefix>/share/vifault, see the install rules in CMakeLists.txt) works from any folder after
// its build folder is gone, and a binary in the build tree keeps using the trees it was built
// from. Header-only: every layer above core may use it without a dependency on app/.
#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace vifault {

/// <prefix>/share/vifault for a running binary at <prefix>/bin/ whose install put its files
/// there (found from /proc/self/exe); empty when there is no such folder (e.g. a build tree).
inline std::filesystem::path installed_resource_root() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const fs::path share = exe.parent_path().parent_path() / "share" / "vifault";
  return fs::is_directory(share, ec) ? share : fs::path();
}

/// A shipped file or folder, `relative` to the resource root (e.g. "scripts/report.py"). The
/// first that exists of: $VIFAULT_HOME/relative, installed_resource_root()/relative; else
/// `built`, the path the build gave it (the source or build tree, a compile-time path), which
/// is also what a caller reports when none exists.
inline std::filesystem::path find_resource(const std::filesystem::path& relative,
                                           const std::filesystem::path& built) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (const char* home = std::getenv("VIFAULT_HOME"); home && *home) {
    const fs::path p = fs::path(home) / relative;
    if (fs::exists(p, ec)) return p;
  }
  if (const fs::path share = installed_resource_root(); !share.empty()) {
    const fs::path p = share / relative;
    if (fs::exists(p, ec)) return p;
  }
  return built;
}

}  // namespace vifault
