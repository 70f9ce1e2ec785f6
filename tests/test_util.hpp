#pragma once
// Helpers shared by the test suites.
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

namespace vifault::test {

/// A fresh temporary folder removed at scope exit.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& tag = "t") {
    path = std::filesystem::temp_directory_path() /
           ("vifault_" + tag + "_" + std::to_string(::getpid()) + "_" +
            std::to_string(counter()++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  static int& counter() {
    static int c = 0;
    return c;
  }
};

/// Runs `cmd` through /bin/sh: its exit status, or -1 when it did not exit normally.
inline int shell_status(const std::string& cmd) {
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/// Number of test cases of this executable that skipped (see VIFAULT_SKIP).
inline int& skipped_cases() {
  static int n = 0;
  return n;
}

/// Ends the running test case as skipped: prints the reason and counts it, so that the
/// executable exits with 77 when nothing failed, which CTest (SKIP_RETURN_CODE) reports as
/// skipped, not passed. With VIFAULT_TEST_NO_SKIP=1 in the environment (CI, where everything is
/// installed) a skip is a failure. A case that may skip gets its own CTest entry
/// (vifault_test's SEPARATE argument), so that a skip never hides the other cases' results.
#define VIFAULT_SKIP(reason)                                                  \
  do {                                                                        \
    std::cout << "vifault-test: skipped: " << reason << std::endl;            \
    ++::vifault::test::skipped_cases();                                       \
    return;                                                                   \
  } while (0)

}  // namespace vifault::test
