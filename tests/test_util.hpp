#pragma once
// Helpers shared by the test suites.
#include <filesystem>
#include <random>
#include <string>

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

/// ../shared beside the repository, or empty if absent (tests then skip).
inline std::filesystem::path shared_dir() {
  std::filesystem::path p = VIFAULT_SHARED_DIR;
  return std::filesystem::is_directory(p) ? p : std::filesystem::path();
}

}  // namespace vifault::test
