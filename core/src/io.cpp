#include "vifault/core/io.hpp"

#include <fcntl.h>
#include <sys/stat.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>
#include <unistd.h>

#include "vifault/core/error.hpp"

namespace fs = std::filesystem;

namespace vifault {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_fields(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t pos = line.find(sep, start);
    if (pos == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      break;
    }
    out.push_back(trim(line.substr(start, pos - start)));
    start = pos + 1;
  }
  return out;
}

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    std::size_t j = i;
    while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

double parse_double(std::string_view field, const std::string& where, bool allow_nonfinite) {
  double v = 0.0;
  const char* b = field.data();
  const char* e = field.data() + field.size();
  if (!field.empty() && *b == '+') ++b;
  const auto res = std::from_chars(b, e, v);
  if (field.empty() || res.ec != std::errc() || res.ptr != e)
    throw InputError(where + ": '" + std::string(field) + "' is not a number");
  if (!allow_nonfinite && !std::isfinite(v))
    throw InputError(where + ": '" + std::string(field) + "' is not a finite number");
  return v;
}

long long parse_int64(std::string_view field, const std::string& where) {
  long long v = 0;
  const char* b = field.data();
  const char* e = field.data() + field.size();
  const auto res = std::from_chars(b, e, v);
  if (field.empty() || res.ec != std::errc() || res.ptr != e)
    throw InputError(where + ": '" + std::string(field) + "' is not an integer");
  return v;
}

long long parse_seconds_to_ns(std::string_view field, const std::string& where) {
  const std::string_view f = trim(field);
  const auto bad = [&] {
    return InputError(where + ": '" + std::string(field) + "' is not a time in seconds");
  };
  const std::size_t dot = f.find('.');
  const std::string_view ip = f.substr(0, dot);
  const std::string_view fp = dot == std::string_view::npos ? std::string_view() : f.substr(dot + 1);
  if (fp.find_first_of("eE") != std::string_view::npos || ip.find_first_of("eE") != std::string_view::npos) {
    // Scientific notation: fall back to double precision (within the int64 ns range).
    const double t_s = parse_double(f, where);
    if (!(std::abs(t_s) < 9.2e9)) throw bad();
    return static_cast<long long>(std::llround(t_s * 1e9));
  }
  const bool neg = !ip.empty() && ip.front() == '-';
  const std::string_view digits = neg ? ip.substr(1) : ip;
  if ((digits.empty() && fp.empty()) || digits.size() > 10) throw bad();
  long long sec = 0;
  for (char c : digits) {
    if (c < '0' || c > '9') throw bad();
    sec = sec * 10 + (c - '0');
  }
  long long ns = 0;
  int n = 0;
  for (char c : fp) {
    if (c < '0' || c > '9') throw bad();
    if (n < 9) ns = ns * 10 + (c - '0');
    else if (n == 9 && c >= '5') ns += 1;  // round half up at the 10th digit
    ++n;
  }
  for (; n < 9; ++n) ns *= 10;
  // int64 nanoseconds hold -9223372036.854775808 .. 9223372036.854775807 s; the magnitude is
  // formed unsigned, so that the edges are exact.
  constexpr unsigned long long kMax = 9223372036854775807ULL;
  if (sec > 9223372036LL) throw bad();
  const unsigned long long mag =
      static_cast<unsigned long long>(sec) * 1000000000ULL + static_cast<unsigned long long>(ns);
  if (mag > kMax + (neg ? 1ULL : 0ULL)) throw bad();
  if (!neg) return static_cast<long long>(mag);
  return mag == kMax + 1ULL ? std::numeric_limits<long long>::min() : -static_cast<long long>(mag);
}

std::string format_double(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string format_seconds(long long t_ns) {
  // The magnitude as unsigned: -t of the most negative int64 does not fit an int64.
  const unsigned long long mag = t_ns < 0 ? 0ULL - static_cast<unsigned long long>(t_ns)
                                          : static_cast<unsigned long long>(t_ns);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu", t_ns < 0 ? "-" : "", mag / 1000000000ULL,
                mag % 1000000000ULL);
  return buf;
}

std::string read_regular_file(const fs::path& file, std::uintmax_t max_bytes) {
  // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer.
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw InputError(file.string() + ": cannot open for reading");
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputError(file.string() + ": cannot open for reading");
  if (!S_ISREG(st.st_mode))
    throw InputError(file.string() + ": not a regular file (a folder, FIFO, device or socket)");
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes)
    throw InputError(file.string() + ": file is " + std::to_string(st.st_size) +
                     " bytes, over the limit of " + std::to_string(max_bytes));
  std::string s(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  // A file that grows while it is read is read up to its size at open (and the limit).
  while (got < s.size()) {
    const ssize_t r = ::read(fd, s.data() + got, s.size() - got);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw InputError(file.string() + ": read failed: " + std::strerror(errno));
    if (r == 0) break;
    got += static_cast<std::size_t>(r);
  }
  s.resize(got);
  return s;
}

std::string read_text_file(const fs::path& file) { return read_regular_file(file, kMaxInputFileBytes); }

bool is_plain_file_name(std::string_view name) {
  if (name.empty() || name == "." || name == "..") return false;
  for (const char c : name) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '/' || u < 0x20 || u == 0x7f) return false;
  }
  return true;
}

std::string escape_control(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c == '\r') {
      out += "\\r";
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}

void write_text_file(const fs::path& file, std::string_view content) {
  const fs::path tmp = file.string() + ".tmp" + std::to_string(::getpid());
  // O_EXCL | O_NOFOLLOW: the temporary file is always a new one of ours, never a file or a
  // link someone left under that name (such a leftover is removed, not followed, first).
  const int flags = O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC;
  int fd = ::open(tmp.c_str(), flags, 0644);
  if (fd < 0 && errno == EEXIST && ::unlink(tmp.c_str()) == 0) fd = ::open(tmp.c_str(), flags, 0644);
  if (fd < 0) throw RuntimeFailure(file.string() + ": cannot open for writing");
  std::size_t done = 0;
  bool ok = true;
  while (done < content.size()) {
    const ssize_t w = ::write(fd, content.data() + done, content.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      ok = false;
      break;
    }
    done += static_cast<std::size_t>(w);
  }
  if (::close(fd) != 0) ok = false;
  std::error_code ec;
  if (!ok) {
    fs::remove(tmp, ec);
    throw RuntimeFailure(file.string() + ": write failed (disk full?)");
  }
  // rename replaces a link at `file` itself; it never writes through it.
  fs::rename(tmp, file, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw RuntimeFailure(file.string() + ": cannot rename into place");
  }
}

AtomicOutputDir::AtomicOutputDir(const fs::path& target, bool force)
    : target_(fs::absolute(target).lexically_normal()), force_(force) {
  if (target_.filename().empty()) target_ = target_.parent_path();
  std::error_code ec;
  if (fs::exists(target_, ec) && !force_)
    throw InputError(target.string() + ": output already exists (use --force to overwrite)");
  const fs::path parent = target_.parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw InputError(parent.string() + ": cannot create output folder: " + ec.message());
  tmp_ = parent / ("." + target_.filename().string() + ".partial" + std::to_string(::getpid()));
  fs::remove_all(tmp_, ec);
  fs::create_directory(tmp_, ec);
  if (ec) throw InputError(tmp_.string() + ": cannot create output folder: " + ec.message());
}

AtomicOutputDir::~AtomicOutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

void AtomicOutputDir::commit() {
  std::error_code ec;
  if (fs::exists(target_, ec)) {
    if (!force_) throw InputError(target_.string() + ": output already exists (use --force)");
    fs::remove_all(target_, ec);
    if (ec) throw RuntimeFailure(target_.string() + ": cannot replace: " + ec.message());
  }
  fs::rename(tmp_, target_, ec);
  if (ec) throw RuntimeFailure(target_.string() + ": cannot move output into place: " + ec.message());
  committed_ = true;
}

}  // namespace vifault
