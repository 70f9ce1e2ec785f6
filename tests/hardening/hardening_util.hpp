#pragma once
// Helpers of the hardening suite: run the real vifault binary, capture its exit status and
// stderr, and check the error contract of docs/inputs.md (exit status, one `vifault: error:`
// line naming the file or key, no output folder left behind).
#include <doctest/doctest.h>

#include <sys/wait.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_util.hpp"
#include "vifault/core/io.hpp"

namespace vifault::hardening {

namespace fs = std::filesystem;

inline std::string exe() { return VIFAULT_EXE; }

/// Single-quotes a shell word.
inline std::string q(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

struct Result {
  int rc = -1;
  std::string err;
  std::string out;
};

/// Runs `vifault <args>` (args already shell-quoted as needed) with a time limit.
inline Result run_vifault(const std::string& args, const fs::path& scratch, int timeout_s = 60,
                          const std::string& tag = "r") {
  const fs::path e = scratch / (tag + ".stderr.txt");
  const fs::path o = scratch / (tag + ".stdout.txt");
  const std::string cmd = "timeout " + std::to_string(timeout_s) + " " + q(exe()) + " " + args +
                          " >" + q(o.string()) + " 2>" + q(e.string());
  const int st = std::system(cmd.c_str());
  Result r;
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::error_code ec;
  if (fs::exists(e)) r.err = read_text_file(e);
  if (fs::exists(o)) r.out = read_text_file(o);
  return r;
}

inline int count_error_lines(const std::string& err) {
  int n = 0;
  std::istringstream s(err);
  std::string line;
  while (std::getline(s, line))
    if (line.rfind("vifault: error:", 0) == 0) ++n;
  return n;
}

/// True when `dir`'s parent holds a temporary sibling of `dir` (".<name>.partial<pid>").
inline bool has_partial_sibling(const fs::path& dir) {
  const fs::path parent = fs::absolute(dir).parent_path();
  if (!fs::is_directory(parent)) return false;
  const std::string prefix = "." + dir.filename().string() + ".partial";
  for (const auto& e : fs::directory_iterator(parent))
    if (e.path().filename().string().rfind(prefix, 0) == 0) return true;
  return false;
}

/// Counts the cases checked by Batch (reported at the end of the suite).
inline int& case_count() {
  static int n = 0;
  return n;
}

/// Malformed-input cases of one test, run in parallel (the binary takes ~0.3 s to start) and
/// then checked in order. In `args`, "@OUT@" stands for the case's own output path.
/// The contract for each: exit status `rc`, stderr has exactly one `vifault: error:` line, the
/// message contains every string of `expect`, and the output does not exist afterwards, nor
/// a partial sibling of it.
class Batch {
 public:
  explicit Batch(fs::path scratch) : scratch_(std::move(scratch)) {}
  ~Batch() { run(); }

  void expect_failure(const std::string& what, const std::string& args,
                      const std::vector<std::string>& expect, int rc = 2, fs::path out = {}) {
    Case c;
    c.what = what;
    c.out = out.empty() ? scratch_ / ("out" + std::to_string(cases_.size())) : std::move(out);
    c.args = args;
    for (auto p = c.args.find("@OUT@"); p != std::string::npos; p = c.args.find("@OUT@"))
      c.args.replace(p, 5, q(c.out.string()));
    c.expect = expect;
    c.rc = rc;
    cases_.push_back(std::move(c));
  }

  void run(int jobs = 4) {
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    for (int j = 0; j < jobs; ++j)
      pool.emplace_back([&, j] {
        for (std::size_t i = next++; i < cases_.size(); i = next++)
          cases_[i].result = run_vifault(cases_[i].args, scratch_, 60, "c" + std::to_string(i));
      });
    for (auto& t : pool) t.join();
    for (const auto& c : cases_) {
      ++case_count();
      const Result& r = c.result;
      INFO("case: " << c.what << "\n  vifault " << c.args << "\n  stderr: " << r.err);
      CHECK(r.rc == c.rc);
      CHECK(count_error_lines(r.err) == 1);
      for (const auto& x : c.expect)
        CHECK_MESSAGE(r.err.find(x) != std::string::npos, "missing '" << x << "'");
      CHECK_FALSE(fs::exists(c.out));
      CHECK_FALSE(has_partial_sibling(c.out));
    }
    cases_.clear();
  }

 private:
  struct Case {
    std::string what, args;
    std::vector<std::string> expect;
    fs::path out;
    int rc = 2;
    Result result;
  };
  fs::path scratch_;
  std::vector<Case> cases_;
};

/// Reads a text file, applies `edit` and writes it back.
template <typename Fn>
void edit_file(const fs::path& f, Fn&& edit) {
  std::string s = read_text_file(f);
  edit(s);
  write_text_file(f, s);
}

/// Replaces line `n` (1-based, counting every line) of a file.
inline void replace_line(const fs::path& f, int n, const std::string& text) {
  edit_file(f, [&](std::string& s) {
    std::istringstream in(s);
    std::string line, out;
    int i = 0;
    while (std::getline(in, line)) out += (++i == n ? text : line) + "\n";
    s = out;
  });
}

inline std::string line_of(const fs::path& f, int n) {
  std::istringstream in(read_text_file(f));
  std::string line;
  for (int i = 0; i < n && std::getline(in, line); ++i) {
  }
  return line;
}

/// Replaces the first occurrence of `from` by `to` (CHECKs that it occurs).
inline void replace_text(const fs::path& f, const std::string& from, const std::string& to) {
  edit_file(f, [&](std::string& s) {
    const auto p = s.find(from);
    REQUIRE_MESSAGE(p != std::string::npos, f.string() << " lacks '" << from << "'");
    s.replace(p, from.size(), to);
  });
}

}  // namespace vifault::hardening
