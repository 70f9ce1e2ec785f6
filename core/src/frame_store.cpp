#include "vifault/core/frame_store.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"

namespace fs = std::filesystem;

namespace vifault {
namespace {

constexpr const char* kMagic = "vifault-frames 1\n";
constexpr std::size_t kAlign = 4096;

Json header_of(const Sequence& seq) {
  Json j;
  j["frames"] = seq.cam0.t_ns.size();
  j["width"] = {seq.cam0.calib.model.width(), seq.cam1.calib.model.width()};
  j["height"] = {seq.cam0.calib.model.height(), seq.cam1.calib.model.height()};
  j["key"] = FrameStore::key(seq);
  return j;
}

}  // namespace

std::string FrameStore::key(const Sequence& seq) {
  std::string s;
  for (int c = 0; c < 2; ++c) {
    const std::size_t n = (c == 0 ? seq.cam0 : seq.cam1).filenames.size();
    for (std::size_t i = 0; i < n; ++i) {
      const fs::path p = seq.image_path(c, i);
      std::error_code ec;
      const auto bytes = fs::file_size(p, ec);
      s += p.filename().string() + " " + (ec ? std::string("-") : std::to_string(bytes)) + "\n";
    }
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a64(s)));
  return hex;
}

void FrameStore::build(const Sequence& seq, const fs::path& file) {
  if (seq.cam0.t_ns.size() != seq.cam1.t_ns.size())
    throw InputError(seq.root.string() + ": cam0 and cam1 have different frame counts");
  std::string head = kMagic + header_of(seq).dump() + "\n";
  head.resize((head.size() + kAlign - 1) / kAlign * kAlign, '\0');
  const fs::path tmp = file.string() + ".partial";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw RuntimeFailure(tmp.string() + ": cannot write");
    out.write(head.data(), static_cast<std::streamsize>(head.size()));
    for (int c = 0; c < 2; ++c) {
      for (std::size_t i = 0; i < seq.cam0.t_ns.size(); ++i) {
        const cv::Mat img = seq.load_image(c, i);  // continuous, CV_8UC1, checked size
        out.write(reinterpret_cast<const char*>(img.data),
                  static_cast<std::streamsize>(img.total()));
      }
    }
    out.close();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw RuntimeFailure(tmp.string() + ": write failed (disk full?)");
    }
  }
  fs::rename(tmp, file);
}

FrameStore::FrameStore(const Sequence& seq, const fs::path& file) : file_(file.string()) {
  fd_ = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);  // a FIFO does not block
  if (fd_ < 0) throw InputError(file_ + ": cannot open frame store");
  auto fail = [&](const std::string& why) {
    ::close(fd_);
    fd_ = -1;
    throw InputError(file_ + ": " + why);
  };
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) fail("not a regular file");
  if (st.st_size < static_cast<off_t>(kAlign))
    fail("not a vifault frame store (too short)");
  size_ = static_cast<std::size_t>(st.st_size);
  char head[kAlign];
  if (::pread(fd_, head, kAlign, 0) != static_cast<ssize_t>(kAlign))
    fail("cannot read the frame store header");
  const std::size_t nm = std::strlen(kMagic);
  if (std::memcmp(head, kMagic, nm) != 0) fail("not a vifault frame store (bad magic line)");
  const auto* nl = static_cast<const char*>(std::memchr(head + nm, '\n', kAlign - nm));
  if (!nl) fail("frame store header is not terminated");
  Json j;
  try {
    j = Json::parse(std::string(head + nm, static_cast<std::size_t>(nl - (head + nm))));
  } catch (const std::exception&) {
    fail("frame store header is not JSON");
  }
  if (j != header_of(seq))
    fail("frame store belongs to another sequence or an older version of its images "
         "(rebuild it); header " + j.dump());
  offset_ = (static_cast<std::size_t>(nl - head) + 1 + kAlign - 1) / kAlign * kAlign;
  frames_ = seq.cam0.t_ns.size();
  for (int c = 0; c < 2; ++c) {
    w_[c] = (c == 0 ? seq.cam0 : seq.cam1).calib.model.width();
    h_[c] = (c == 0 ? seq.cam0 : seq.cam1).calib.model.height();
  }
  const std::size_t need = offset_ + frames_ * (static_cast<std::size_t>(w_[0]) * h_[0] +
                                                static_cast<std::size_t>(w_[1]) * h_[1]);
  if (size_ != need)
    fail("frame store is " + std::to_string(size_) + " bytes, expected " + std::to_string(need) +
         " (truncated?)");
}

FrameStore::~FrameStore() {
  if (fd_ >= 0) ::close(fd_);
}

cv::Mat FrameStore::image(int cam, std::size_t i) const {
  cv::Mat out;
  copy_image(cam, i, out);
  return out;
}

// pread, not a memory map: copying out of a mapping paid a page fault per 64 kB of every image
// (0.60 ms per stereo pair in a run, against 0.15 ms reading from the page cache).
void FrameStore::copy_image(int cam, std::size_t i, cv::Mat& out) const {
  if ((cam != 0 && cam != 1) || i >= frames_)
    throw RuntimeFailure("frame store: no image " + std::to_string(i) + " of camera " + std::to_string(cam));
  const std::size_t n0 = static_cast<std::size_t>(w_[0]) * h_[0];
  const std::size_t n = static_cast<std::size_t>(w_[cam]) * h_[cam];
  const std::size_t off = offset_ + (cam == 0 ? i * n0 : frames_ * n0 + i * n);
  out.create(h_[cam], w_[cam], CV_8UC1);  // continuous; kept when it has this size and type
  std::size_t done = 0;
  while (done < n) {
    const ssize_t r = ::pread(fd_, out.data + done, n - done, static_cast<off_t>(off + done));
    if (r <= 0)
      throw RuntimeFailure(file_ + ": cannot read image " + std::to_string(i) + " of camera " +
                           std::to_string(cam) + " (file changed while in use?)");
    done += static_cast<std::size_t>(r);
  }
}

}  // namespace vifault
