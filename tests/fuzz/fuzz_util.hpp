#pragma once
// Shared by the libFuzzer harnesses: the input as a temporary file (for readers that take a
// path) and the rule that vifault::InputError is the expected outcome of a malformed input;
// any other exception escapes the harness and is reported by libFuzzer as a crash.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "vifault/core/error.hpp"

namespace vifault::fuzz {

/// A per-process temporary file holding the current input; removed when the process ends.
class InputFile {
 public:
  explicit InputFile(const std::string& name)
      : path_(std::filesystem::temp_directory_path() /
              ("vifault_fuzz_" + std::to_string(::getpid()) + "_" + name)) {}
  ~InputFile() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
  const std::filesystem::path& write(const std::uint8_t* data, std::size_t size) {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    return path_;
  }

 private:
  std::filesystem::path path_;
};

/// Runs fn; InputError is the expected outcome of malformed input.
template <typename Fn>
void expect_input_error_only(Fn&& fn) {
  try {
    fn();
  } catch (const InputError&) {
  }
}

inline std::string as_text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

}  // namespace vifault::fuzz
