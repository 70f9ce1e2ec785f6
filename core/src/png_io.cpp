#include "vifault/core/png_io.hpp"

#include <spng.h>

#include <algorithm>

#include <cstdio>
#include <fstream>
#include <memory>
#include <utility>

#include <opencv2/imgcodecs.hpp>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace vifault {
namespace {

constexpr int kZlibRle = 3;  // Z_RLE of zlib.h: run-length matches only
constexpr std::size_t kMaxDecodedBytes = std::size_t{1} << 28;  // 256 MiB: 8192 x 8192, grey + alpha, 16 bits

struct CtxFree {
  void operator()(spng_ctx* c) const { spng_ctx_free(c); }
};
using Ctx = std::unique_ptr<spng_ctx, CtxFree>;

int append_to_vector(spng_ctx*, void* user, void* data, std::size_t n) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(user);
  const auto* b = static_cast<const std::uint8_t*>(data);
  out->insert(out->end(), b, b + n);
  return 0;
}

std::vector<std::uint8_t> read_bytes(const std::filesystem::path& file) {
  // A regular file of at most 256 MiB (a link to a FIFO or to /dev/zero is refused, not read).
  std::string bytes;
  try {
    bytes = read_regular_file(file, std::uintmax_t{256} << 20);
  } catch (const InputError& e) {
    std::string why = e.what();
    why = why.substr(std::min(why.size(), file.string().size() + 2));
    throw InputError(file.string() + ": missing or unreadable image (" + why + ")");
  }
  return std::vector<std::uint8_t>(bytes.begin(), bytes.end());
}

}  // namespace

std::vector<std::uint8_t> encode_png(const cv::Mat& img, PngCompression c) {
  if (img.empty() || (img.type() != CV_8UC1 && img.type() != CV_16UC1))
    throw RuntimeFailure("encode_png: expected a non-empty CV_8UC1 or CV_16UC1 image");
  const bool wide = img.type() == CV_16UC1;
  // SPNG_FMT_PNG takes the PNG's sample layout in host byte order.
  const cv::Mat data = img.isContinuous() ? img : img.clone();
  std::vector<std::uint8_t> out;
  out.reserve(data.total() * data.elemSize() + data.rows + 1024);
  const Ctx ctx(spng_ctx_new(SPNG_CTX_ENCODER));
  if (!ctx) throw RuntimeFailure("encode_png: out of memory");
  spng_ihdr ihdr{};
  ihdr.width = static_cast<std::uint32_t>(img.cols);
  ihdr.height = static_cast<std::uint32_t>(img.rows);
  ihdr.bit_depth = wide ? 16 : 8;
  ihdr.color_type = SPNG_COLOR_TYPE_GRAYSCALE;
  const bool stored = c == PngCompression::stored;
  int e = spng_set_png_stream(ctx.get(), append_to_vector, &out);
  if (!e) e = spng_set_ihdr(ctx.get(), &ihdr);
  if (!e) e = spng_set_option(ctx.get(), SPNG_IMG_COMPRESSION_LEVEL, stored ? 0 : 6);
  if (!e && !stored) e = spng_set_option(ctx.get(), SPNG_IMG_COMPRESSION_STRATEGY, kZlibRle);
  if (!e) {
    e = spng_set_option(ctx.get(), SPNG_FILTER_CHOICE,
                        stored ? SPNG_FILTER_CHOICE_NONE : SPNG_FILTER_CHOICE_UP);
  }
  if (!e) {
    e = spng_encode_image(ctx.get(), data.data, data.total() * data.elemSize(), SPNG_FMT_PNG,
                          SPNG_ENCODE_FINALIZE);
  }
  if (e) throw RuntimeFailure(std::string("encode_png: ") + spng_strerror(e));
  return out;
}

void write_png_gray(const std::filesystem::path& file, const cv::Mat& img, PngCompression c) {
  const std::vector<std::uint8_t> bytes = encode_png(img, c);
  std::FILE* f = std::fopen(file.c_str(), "wb");
  if (!f) throw RuntimeFailure(file.string() + ": cannot write PNG");
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (std::fclose(f) != 0 || !ok) {
    throw RuntimeFailure(file.string() + ": cannot write PNG (disk full?)");
  }
}

cv::Mat decode_png(std::span<const std::uint8_t> bytes, const std::string& name) {
  auto fail = [&](const std::string& why) {
    return InputError(name + ": missing or unreadable image (" + why + ")");
  };
  const Ctx ctx(spng_ctx_new(0));
  if (!ctx) throw RuntimeFailure("decode_png: out of memory");
  // libspng refuses a missing or damaged signature, IHDR or IEND, bad CRCs of critical chunks
  // and a bad zlib checksum of the image data.
  int e = spng_set_png_buffer(ctx.get(), bytes.data(), bytes.size());
  spng_ihdr h{};
  if (!e) e = spng_get_ihdr(ctx.get(), &h);
  if (e) throw fail(bytes.empty() ? "empty file" : spng_strerror(e));
  const bool wide = h.bit_depth == 16;
  int fmt = 0;
  int type = 0;
  bool bgr = false;
  switch (h.color_type) {
    case SPNG_COLOR_TYPE_GRAYSCALE:
      fmt = wide ? SPNG_FMT_PNG : SPNG_FMT_G8;
      type = wide ? CV_16UC1 : CV_8UC1;
      break;
    case SPNG_COLOR_TYPE_GRAYSCALE_ALPHA:
      fmt = wide ? SPNG_FMT_GA16 : SPNG_FMT_GA8;
      type = wide ? CV_16UC2 : CV_8UC2;
      break;
    case SPNG_COLOR_TYPE_TRUECOLOR:
      fmt = wide ? SPNG_FMT_PNG : SPNG_FMT_RGB8;
      type = wide ? CV_16UC3 : CV_8UC3;
      bgr = true;
      break;
    case SPNG_COLOR_TYPE_TRUECOLOR_ALPHA:
      fmt = wide ? SPNG_FMT_RGBA16 : SPNG_FMT_RGBA8;
      type = wide ? CV_16UC4 : CV_8UC4;
      bgr = true;
      break;
    case SPNG_COLOR_TYPE_INDEXED: {
      spng_trns trns{};
      const bool alpha = spng_get_trns(ctx.get(), &trns) == 0;
      fmt = alpha ? SPNG_FMT_RGBA8 : SPNG_FMT_RGB8;
      type = alpha ? CV_8UC4 : CV_8UC3;
      bgr = true;
      break;
    }
    default:
      throw fail("colour type " + std::to_string(h.color_type));
  }
  std::size_t size = 0;
  e = spng_decoded_image_size(ctx.get(), fmt, &size);
  if (e) throw fail(spng_strerror(e));
  const cv::Mat probe(1, 1, type);
  if (size > kMaxDecodedBytes ||
      size != std::size_t{h.width} * h.height * probe.elemSize()) {
    throw fail(std::to_string(h.width) + "x" + std::to_string(h.height) + " is too large");
  }
  cv::Mat img(static_cast<int>(h.height), static_cast<int>(h.width), type);
  e = spng_decode_image(ctx.get(), img.data, size, fmt, fmt == SPNG_FMT_RGBA8 ? SPNG_DECODE_TRNS : 0);
  if (e) throw fail(spng_strerror(e));
  if (bgr) {
    // OpenCV's channel order.
    const int cn = img.channels();
    for (int y = 0; y < img.rows; ++y) {
      if (wide) {
        auto* p = img.ptr<std::uint16_t>(y);
        for (int x = 0; x < img.cols; ++x) std::swap(p[x * cn], p[x * cn + 2]);
      } else {
        auto* p = img.ptr<std::uint8_t>(y);
        for (int x = 0; x < img.cols; ++x) std::swap(p[x * cn], p[x * cn + 2]);
      }
    }
  }
  return img;
}

cv::Mat read_png(const std::filesystem::path& file) {
  return decode_png(read_bytes(file), file.string());
}

cv::Mat read_image(const std::filesystem::path& file) {
  const std::vector<std::uint8_t> bytes = read_bytes(file);
  static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() < sizeof kSignature ||
      std::equal(kSignature, kSignature + sizeof kSignature, bytes.begin())) {
    return decode_png(bytes, file.string());
  }
  cv::Mat img = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw InputError(file.string() + ": missing or unreadable image");
  return img;
}

}  // namespace vifault
