// libFuzzer harness: PNG files, through decode_png (libspng) and, for what decodes as grey,
// back through encode_png, which must reproduce the pixels.
#include <opencv2/core.hpp>

#include "fuzz_util.hpp"
#include "vifault/core/png_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  vifault::fuzz::expect_input_error_only([&] {
    const cv::Mat img = vifault::decode_png({data, size}, "fuzz.png");
    if (img.type() == CV_8UC1 || img.type() == CV_16UC1) {
      const cv::Mat again = vifault::decode_png(vifault::encode_png(img), "again.png");
      if (again.size() != img.size() || cv::norm(again, img, cv::NORM_INF) != 0) __builtin_trap();
    }
  });
  return 0;
}
