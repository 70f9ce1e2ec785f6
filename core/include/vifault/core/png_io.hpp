#pragma once
// PNG encoding and decoding of single-channel images (8-bit grey camera images, 16-bit depth
// maps) through libspng. Files are standard PNG (any reader, OpenCV and PIL included, gives the
// same pixels) and the same image always encodes to the same bytes.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace vifault {

/// How hard the encoder compresses. Camera images carry sensor noise, which deflate shrinks
/// only to about 60 % of the raw size while its Huffman coding costs about 10x the rest of the
/// encode or decode, so they are stored: 0.3 % larger than raw and the cheapest PNG to read.
enum class PngCompression {
  stored,  ///< deflate "stored" blocks (level 0), no filter: fastest to write and to read
  small,   ///< "up" filter, zlib run-length strategy: ~64 % of stored on noisy images
};

/// PNG bytes of a CV_8UC1 or CV_16UC1 image (grey, 8 or 16 bits). Throws RuntimeFailure for any
/// other type or an empty image.
std::vector<std::uint8_t> encode_png(const cv::Mat& img,
                                     PngCompression c = PngCompression::stored);

/// Writes encode_png(img, c) to `file` (directly, not via a temporary). Throws RuntimeFailure
/// naming the file when it cannot be written.
void write_png_gray(const std::filesystem::path& file, const cv::Mat& img,
                    PngCompression c = PngCompression::stored);

/// Decodes PNG bytes as cv::imread(..., IMREAD_UNCHANGED) does for the common cases: grey of 1
/// to 8 bits -> CV_8UC1, 16-bit grey -> CV_16UC1, grey + alpha -> CV_8UC2 / CV_16UC2, colour
/// (palette included) -> CV_8UC3 / CV_16UC3 in BGR order, with alpha (or tRNS) -> 4 channels
/// BGRA. CRCs and the zlib checksum are verified. Throws InputError "<name>: <why>" for
/// anything that is not a complete, valid PNG.
cv::Mat decode_png(std::span<const std::uint8_t> bytes, const std::string& name);

/// decode_png of the file's bytes; InputError names the file ("missing or unreadable image"
/// when it cannot be opened or is not a valid PNG).
cv::Mat read_png(const std::filesystem::path& file);

/// read_png for a PNG file; a file in any other format OpenCV reads (JPEG, TIFF, ...) is
/// decoded by cv::imdecode(..., IMREAD_UNCHANGED). Same errors as read_png.
cv::Mat read_image(const std::filesystem::path& file);

}  // namespace vifault
