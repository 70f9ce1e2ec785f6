#include "vifault/app/util.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstring>

#include "vifault/app/command.hpp"
#include "vifault/core/error.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string safe_file_name(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
    out += ok ? c : '_';
  }
  return out;
}

namespace {

/// Writes `content` to a new file `tmp`; on failure removes it and returns the errno.
int write_new_file(const fs::path& tmp, const std::string& content, bool& opened) {
  opened = false;
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return errno;
  opened = true;
  int err = 0;
  for (std::size_t done = 0; done < content.size() && err == 0;) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      err = n < 0 ? errno : EIO;
    else
      done += static_cast<std::size_t>(n);
  }
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) ::unlink(tmp.c_str());
  return err;
}

}  // namespace

void write_text_files(const std::vector<std::pair<fs::path, std::string>>& files) {
  const std::string suffix = ".tmp" + std::to_string(::getpid());
  std::vector<fs::path> tmps;
  auto remove_tmps = [&] {
    for (const auto& t : tmps) ::unlink(t.c_str());
  };
  for (const auto& [file, content] : files) {
    const fs::path tmp = file.string() + suffix;
    bool opened = false;
    const int err = write_new_file(tmp, content, opened);
    if (err != 0) {
      remove_tmps();
      throw RuntimeFailure(file.string() +
                           (opened ? ": write failed: " : ": cannot open for writing: ") +
                           std::strerror(err));
    }
    tmps.push_back(tmp);
  }
  // Renames within one folder do not allocate space; all files are complete by now.
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::error_code ec;
    fs::rename(tmps[i], files[i].first, ec);
    if (ec) {
      remove_tmps();
      throw RuntimeFailure(files[i].first.string() + ": cannot rename into place: " + ec.message());
    }
  }
}

}  // namespace vifault::app
