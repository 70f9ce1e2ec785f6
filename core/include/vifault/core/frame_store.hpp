#pragma once
// A decoded copy of a sequence's images in one uncompressed file, read image by image, so
// that the many runs of a campaign over the same sequence decode its PNGs once instead of once
// per run (PNG decoding is about a third of a run's time on images). Pixels are the PNGs'.
//
// File layout: the line "vifault-frames 1\n", one line of JSON (frames, width and height per
// camera, and a key over the image file names and sizes), '\n', zero padding to a 4096-byte
// boundary, then every cam0 image (row-major, 8-bit) followed by every cam1 image.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

#include "vifault/core/sequence.hpp"

namespace vifault {

class FrameStore {
 public:
  /// Decodes every image of both cameras (Sequence::load_image: the same errors) and writes
  /// the store to `file` atomically (a temporary file renamed when complete).
  static void build(const Sequence& seq, const std::filesystem::path& file);

  /// Maps `file` and checks it against `seq` (frame count, sizes, file names and sizes);
  /// throws InputError naming the file when it is unreadable or belongs to another sequence.
  FrameStore(const Sequence& seq, const std::filesystem::path& file);
  ~FrameStore();
  FrameStore(const FrameStore&) = delete;
  FrameStore& operator=(const FrameStore&) = delete;

  /// Camera `cam`'s image `i`, a copy (CV_8UC1).
  cv::Mat image(int cam, std::size_t i) const;
  /// The same pixels copied into `out`, whose buffer is reused when it has the image's size
  /// and type (cv::Mat::create): whoever else holds a view of `out` sees the new image.
  void copy_image(int cam, std::size_t i, cv::Mat& out) const;

  /// The key of a sequence's images: FNV-1a 64 over "<name> <bytes>\n" of every image file.
  static std::string key(const Sequence& seq);

 private:
  std::string file_;
  int fd_ = -1;
  std::size_t size_ = 0;
  std::size_t offset_ = 0;
  std::size_t frames_ = 0;
  int w_[2] = {0, 0}, h_[2] = {0, 0};
};

}  // namespace vifault
