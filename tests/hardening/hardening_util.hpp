#pragma once
// Helpers of the hardening suite: run the real vifault binary, capture its exit status and
// stderr, and check the error contract of docs/inputs.md (exit status, one `vifault: error:`
// line naming the file or key, nothing written: the scratch tree, the inputs and any cache
// folder are byte for byte what they were before the command).
#include <doctest/doctest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_util.hpp"
#include "test_util.hpp"
#include "vifault/core/io.hpp"

namespace vifault::hardening {

namespace fs = std::filesystem;

/// The binary under test: $VIFAULT_TEST_EXE (e.g. an installed vifault, or a copy kept apart
/// from a build in progress), else the one built with the tests.
inline std::string exe() {
  const char* e = std::getenv("VIFAULT_TEST_EXE");
  return e != nullptr && *e != '\0' ? std::string(e) : std::string(VIFAULT_EXE);
}

/// Single-quotes a shell word.
inline std::string q(const std::string& s) { return test::shell_quote(s); }

struct Result {
  int rc = -1;
  std::string err;
  std::string out;
};

/// How to start the binary beyond its arguments.
struct RunEnv {
  fs::path cwd;         ///< working directory (and HOME, TMPDIR) of the command; empty: inherited
  std::string shell;    ///< shell commands run first, e.g. "ulimit -f 4" (a file-size limit)
  std::string wrapper;  ///< a command the binary runs under, e.g. "setpriv --reuid=nobody ..."
};

/// Runs `vifault <args>` (args already shell-quoted as needed) with a time limit; stdout and
/// stderr go to `<capture>/<tag>.stdout.txt` and `.stderr.txt`.
inline Result run_vifault(const std::string& args, const fs::path& capture, int timeout_s,
                          const std::string& tag, const RunEnv& env) {
  std::string prefix;
  if (!env.cwd.empty()) prefix += "cd " + q(env.cwd.string()) + " && ";
  if (!env.shell.empty()) prefix += env.shell + " && ";
  prefix += "exec ";
  // A relative path, the default cache ($VIFAULT_CACHE or ~/.cache/vifault) and temporary
  // files all land inside the working directory, so that the snapshot sees them.
  if (!env.cwd.empty())
    prefix +=
        "env -u VIFAULT_CACHE HOME=" + q(env.cwd.string()) + " TMPDIR=" + q(env.cwd.string()) + " ";
  if (!env.wrapper.empty()) prefix += env.wrapper + " ";
  test::CliOptions opt;
  opt.prefix = prefix + "timeout " + std::to_string(timeout_s) + " ";
  opt.capture = capture;
  opt.tag = tag;
  const test::CliResult c = test::run_cli(exe(), args, opt);
  Result r;
  r.rc = c.rc;
  r.err = c.err;
  r.out = c.out;
  return r;
}

inline Result run_vifault(const std::string& args, const fs::path& scratch, int timeout_s = 60,
                          const std::string& tag = "r") {
  return run_vifault(args, scratch, timeout_s, tag, RunEnv{});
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

// ---- Snapshots: what a tree holds, to prove that a refused command wrote nothing. ----

/// One entry of a tree: a folder, a file (size and FNV-1a 64 hash of its bytes) or a link.
struct EntryState {
  char kind = '?';  // 'd' folder, 'f' file, 'l' symbolic link, 'o' other
  std::uintmax_t size = 0;
  std::uint64_t hash = 0;
  std::string link;
  bool operator==(const EntryState& o) const {
    return kind == o.kind && size == o.size && hash == o.hash && link == o.link;
  }
};
/// Absolute path -> state, for every entry under the watched roots (a root that does not
/// exist contributes nothing, so a root that appears shows up as new).
using Snapshot = std::map<std::string, EntryState>;

inline std::uint64_t fnv1a_file(const fs::path& p) {
  std::uint64_t h = 1469598103934665603ull;
  std::ifstream in(p, std::ios::binary);
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
  }
  return h;
}

/// Content hash of a file, re-read only when its inode, size, mtime or ctime changed (the
/// kernel updates ctime on every write, and no program can set it back).
inline std::uint64_t file_hash(const fs::path& p, const struct stat& st) {
  struct Key {
    dev_t dev;
    ino_t ino;
    off_t size;
    long long mtime_ns, ctime_ns;
    bool operator==(const Key& o) const {
      return dev == o.dev && ino == o.ino && size == o.size && mtime_ns == o.mtime_ns &&
             ctime_ns == o.ctime_ns;
    }
  };
  static std::mutex m;
  static std::map<std::string, std::pair<Key, std::uint64_t>> cache;
  const Key k{st.st_dev, st.st_ino, st.st_size,
              st.st_mtim.tv_sec * 1000000000LL + st.st_mtim.tv_nsec,
              st.st_ctim.tv_sec * 1000000000LL + st.st_ctim.tv_nsec};
  {
    std::lock_guard<std::mutex> lock(m);
    const auto it = cache.find(p.string());
    if (it != cache.end() && it->second.first == k) return it->second.second;
  }
  const std::uint64_t h = fnv1a_file(p);
  std::lock_guard<std::mutex> lock(m);
  cache[p.string()] = {k, h};
  return h;
}

inline void snapshot_entry(const fs::path& p, Snapshot& s) {
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) return;
  EntryState e;
  if (S_ISDIR(st.st_mode)) {
    e.kind = 'd';
  } else if (S_ISREG(st.st_mode)) {
    e.kind = 'f';
    e.size = static_cast<std::uintmax_t>(st.st_size);
    e.hash = file_hash(p, st);
  } else if (S_ISLNK(st.st_mode)) {
    e.kind = 'l';
    std::error_code ec;
    e.link = fs::read_symlink(p, ec).string();
  } else {
    e.kind = 'o';
  }
  s[p.string()] = e;
  if (e.kind == 'd') {
    std::error_code ec;
    for (fs::directory_iterator it(p, ec), end; !ec && it != end; it.increment(ec))
      snapshot_entry(it->path(), s);
  }
}

/// Names, sizes and content hashes of everything under `roots` (links are not followed).
inline Snapshot snapshot(const std::vector<fs::path>& roots) {
  Snapshot s;
  for (const auto& r : roots) snapshot_entry(fs::absolute(r).lexically_normal(), s);
  return s;
}

inline bool is_under(const std::string& p, const fs::path& root) {
  const std::string r = fs::absolute(root).lexically_normal().string();
  return p == r || (p.size() > r.size() && p.compare(0, r.size(), r) == 0 && p[r.size()] == '/');
}

/// One difference between two snapshots.
struct Change {
  std::string kind;  // "new", "changed", "removed"
  std::string path;
  std::string detail;
  std::string str() const { return kind + ": " + path + detail; }
};

/// Every difference between two snapshots, except under the paths of `allowed` (an output
/// that is expected to appear, change or go).
inline std::vector<Change> snapshot_diff(const Snapshot& before, const Snapshot& after,
                                         const std::vector<fs::path>& allowed = {}) {
  std::vector<Change> d;
  auto ok = [&](const std::string& p) {
    for (const auto& a : allowed)
      if (is_under(p, a)) return true;
    return false;
  };
  for (const auto& [p, e] : after) {
    if (ok(p)) continue;
    const auto it = before.find(p);
    if (it == before.end())
      d.push_back({"new", p, e.kind == 'f' ? " (" + std::to_string(e.size) + " bytes)" : ""});
    else if (!(it->second == e))
      d.push_back(
          {"changed", p,
           " (" + std::to_string(it->second.size) + " -> " + std::to_string(e.size) + " bytes)"});
  }
  for (const auto& [p, e] : before)
    if (!ok(p) && after.find(p) == after.end()) d.push_back({"removed", p, ""});
  return d;
}

inline std::string join_lines(const std::vector<Change>& v) {
  std::string s;
  for (const auto& x : v) s += "\n    " + x.str();
  return s;
}

/// Folders every Batch watches besides its scratch folder (e.g. the shared base sequence).
inline std::vector<fs::path>& watched_roots() {
  static std::vector<fs::path> r;
  return r;
}

/// A 3 s sequence without images, simulated once per test process and shared by the suites;
/// every Batch watches its folder: no case may write into it.
inline const fs::path& shared_sequence() {
  static test::TempDir dir("hard_base");
  static bool made = false;
  if (!made) {
    const Result r = run_vifault(
        "simulate --no-images --duration 3 --out " + q((dir.path / "seq").string()), dir.path);
    REQUIRE_MESSAGE(r.rc == 0, r.err);
    fs::remove(dir.path / "r.stderr.txt");
    fs::remove(dir.path / "r.stdout.txt");
    watched_roots().push_back(dir.path);
    made = true;
  }
  static const fs::path p = dir.path / "seq";
  return p;
}

/// A private copy of shared_sequence() for one case: WHERE/NAME.
inline fs::path copy_sequence(const fs::path& where, const std::string& name = "seq") {
  const fs::path dst = where / name;
  fs::copy(shared_sequence(), dst, fs::copy_options::recursive);
  return dst;
}

/// The absolute paths among the single-quoted words of a shell command line.
inline std::vector<fs::path> quoted_paths(const std::string& args) {
  std::vector<fs::path> out;
  std::string word;
  bool in = false, any = false;
  for (std::size_t i = 0; i <= args.size(); ++i) {
    const char c = i < args.size() ? args[i] : ' ';
    if (in) {
      if (c == '\'')
        in = false;
      else
        word += c;
    } else if (c == '\'') {
      in = any = true;
    } else if (c == '\\' && i + 1 < args.size()) {
      word += args[++i];
    } else if (c == ' ') {
      if (any && !word.empty() && word[0] == '/') out.emplace_back(word);
      word.clear();
      any = false;
    } else {
      word += c;
    }
  }
  return out;
}

/// Counts the cases checked by Batch (reported at the end of the suite).
inline int& case_count() {
  static int n = 0;
  return n;
}

/// Malformed-input cases of one test, run in parallel (the binary takes ~0.3 s of CPU to start)
/// and then checked in order. In `args`, "@OUT@" stands for the case's own output path.
/// The contract for each: exit status `rc`, stderr has exactly one `vifault: error:` line, the
/// message contains every string of `expect`, the output does not exist afterwards, and
/// nothing was written: a snapshot of the scratch tree, of every watched root and of the
/// parent folder of every absolute path in the arguments (inputs, `--cache`), taken just
/// before and just after the case, is the same (no new, changed or removed file or folder).
/// Cases running at the same time see each other's temporary files come and go, so a
/// difference counts only if it is also a difference between the snapshots before and after
/// the whole batch (it stayed). A case that fails no check but leaves a file behind therefore
/// always fails, possibly together with a case that ran beside it.
/// The command runs inside the scratch folder (working directory, HOME, TMPDIR), so that a
/// relative write, a default cache or a temporary file is inside the snapshot too; stdout and
/// stderr are captured outside it.
class Batch {
 public:
  explicit Batch(fs::path scratch, RunEnv env = {}, int jobs = 4)
      : scratch_(fs::absolute(std::move(scratch)).lexically_normal()),
        env_(std::move(env)),
        jobs_(jobs) {
    if (env_.cwd.empty()) env_.cwd = scratch_;
  }
  ~Batch() { run(); }

  void expect_failure(const std::string& what, const std::string& args,
                      const std::vector<std::string>& expect, int rc = 2, fs::path out = {}) {
    Case c;
    c.what = what;
    c.out = out.empty() ? scratch_ / ("out" + std::to_string(n_++)) : std::move(out);
    c.args = args;
    for (auto p = c.args.find("@OUT@"); p != std::string::npos; p = c.args.find("@OUT@"))
      c.args.replace(p, 5, q(c.out.string()));
    c.expect = expect;
    c.rc = rc;
    c.roots = {scratch_};
    for (const auto& r : watched_roots()) c.roots.push_back(r);
    for (const auto& p : quoted_paths(c.args))
      if (!is_under(p.string(), scratch_)) c.roots.push_back(p.parent_path());
    cases_.push_back(std::move(c));
  }

  void run() {
    if (cases_.empty()) return;
    std::vector<fs::path> all;
    for (const auto& c : cases_) all.insert(all.end(), c.roots.begin(), c.roots.end());
    const Snapshot batch_before = snapshot(all);
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    for (int j = 0; j < jobs_; ++j)
      pool.emplace_back([&] {
        for (std::size_t i = next++; i < cases_.size(); i = next++) {
          Case& c = cases_[i];
          const Snapshot before = snapshot(c.roots);
          c.result = run_vifault(c.args, capture_.path, 60, "c" + std::to_string(i), env_);
          c.written = snapshot_diff(before, snapshot(c.roots));
        }
      });
    for (auto& t : pool) t.join();
    std::set<std::string> stayed;
    for (const auto& ch : snapshot_diff(batch_before, snapshot(all))) stayed.insert(ch.path);
    for (const auto& c : cases_) {
      ++case_count();
      const Result& r = c.result;
      std::vector<Change> written;
      for (const auto& ch : c.written)
        if (stayed.count(ch.path) != 0) written.push_back(ch);
      INFO("case: " << c.what << "\n  vifault " << c.args << "\n  stderr: " << r.err);
      CHECK(r.rc == c.rc);
      CHECK(count_error_lines(r.err) == 1);
      for (const auto& x : c.expect)
        CHECK_MESSAGE(r.err.find(x) != std::string::npos, "missing '" << x << "'");
      CHECK_FALSE(fs::exists(c.out));
      CHECK_MESSAGE(written.empty(), "written although refused:" << join_lines(written));
    }
    cases_.clear();
  }

 private:
  struct Case {
    std::string what, args;
    std::vector<std::string> expect;
    fs::path out;
    int rc = 2;
    std::vector<fs::path> roots;
    Result result;
    std::vector<Change> written;
  };
  fs::path scratch_;
  RunEnv env_;
  int jobs_;
  test::TempDir capture_{"hard_capture"};
  std::vector<Case> cases_;
  int n_ = 0;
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
