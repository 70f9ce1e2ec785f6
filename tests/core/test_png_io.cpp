#include <doctest/doctest.h>

#include <algorithm>
#include <fstream>

#include <opencv2/imgcodecs.hpp>

#include "test_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/png_io.hpp"
#include "vifault/core/rng.hpp"

using namespace vifault;
namespace fs = std::filesystem;

namespace {
// Sensor-like content: a gradient with noise over the whole range, and both extremes.
cv::Mat noisy_8u(int w, int h, std::uint64_t seed) {
  cv::Mat m(h, w, CV_8UC1);
  Rng r(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(
          std::clamp(static_cast<int>(x * 255 / w + 20 * r.gaussian()), 0, 255));
  m.at<std::uint8_t>(0, 0) = 0;
  m.at<std::uint8_t>(h - 1, w - 1) = 255;
  return m;
}
cv::Mat depth_16u(int w, int h, std::uint64_t seed) {
  cv::Mat m(h, w, CV_16UC1);
  Rng r(seed);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(r.uniform_int(65536));
  m.at<std::uint16_t>(1, 2) = 0x0102;  // byte order shows
  return m;
}
bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}
}  // namespace

TEST_CASE("png_io: 8-bit and 16-bit round trips are exact and OpenCV reads the same pixels") {
  test::TempDir d("png");
  const cv::Mat g = noisy_8u(752, 480, 1);
  const cv::Mat z = depth_16u(101, 37, 2);
  for (const PngCompression c : {PngCompression::stored, PngCompression::small}) {
    CAPTURE(static_cast<int>(c));
    write_png_gray(d.path / "g.png", g, c);
    write_png_gray(d.path / "z.png", z, c);
    CHECK(same(read_png(d.path / "g.png"), g));
    CHECK(same(read_png(d.path / "z.png"), z));
    CHECK(same(cv::imread((d.path / "g.png").string(), cv::IMREAD_UNCHANGED), g));
    CHECK(same(cv::imread((d.path / "z.png").string(), cv::IMREAD_UNCHANGED), z));
    // Deterministic bytes.
    CHECK(encode_png(g, c) == encode_png(g.clone(), c));
  }
  // A view into a larger image (not continuous) encodes its own pixels.
  const cv::Mat roi = g(cv::Rect(10, 20, 100, 50));
  CHECK(same(decode_png(encode_png(roi), "roi"), roi));
  // stored is the raw size plus framing; small compresses the noisy image.
  const auto stored = encode_png(g, PngCompression::stored).size();
  const auto small = encode_png(g, PngCompression::small).size();
  CHECK(stored > g.total());
  CHECK(stored < g.total() + 2000);
  CHECK(small < stored * 9 / 10);
  CHECK_THROWS_AS(encode_png(cv::Mat(4, 4, CV_32FC1)), RuntimeFailure);
}

TEST_CASE("png_io: files OpenCV writes decode to the pixels imread gives") {
  test::TempDir d("png_cv");
  cv::Mat bgr(30, 40, CV_8UC3), bgra(30, 40, CV_8UC4), rgb16(30, 40, CV_16UC3);
  cv::randu(bgr, 0, 256);
  cv::randu(bgra, 0, 256);
  cv::randu(rgb16, 0, 65536);
  const cv::Mat g = noisy_8u(64, 48, 3);
  const cv::Mat z = depth_16u(64, 48, 4);
  int k = 0;
  for (const cv::Mat* m : std::initializer_list<const cv::Mat*>{&g, &z, &bgr, &bgra, &rgb16}) {
    const fs::path p = d.path / ("cv" + std::to_string(k++) + ".png");
    REQUIRE(cv::imwrite(p.string(), *m));
    CAPTURE(p);
    CHECK(same(read_png(p), *m));
    CHECK(same(read_image(p), *m));
  }
  // A JPEG goes through OpenCV.
  REQUIRE(cv::imwrite((d.path / "g.jpg").string(), g));
  CHECK(same(read_image(d.path / "g.jpg"),
             cv::imread((d.path / "g.jpg").string(), cv::IMREAD_UNCHANGED)));
}

TEST_CASE("png_io: damaged files are an InputError naming the file") {
  test::TempDir d("png_bad");
  const std::vector<std::uint8_t> good = encode_png(noisy_8u(64, 48, 5), PngCompression::small);
  auto expect_error = [&](const std::string& what, const std::vector<std::uint8_t>& bytes) {
    CAPTURE(what);
    const fs::path p = d.path / (what + ".png");
    std::ofstream(p, std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    try {
      (void)read_png(p);
      FAIL("no error");
    } catch (const InputError& e) {
      const std::string msg = e.what();
      CHECK(msg.find(p.string()) != std::string::npos);
      CHECK(msg.find("unreadable") != std::string::npos);
      CHECK(msg.find('\n') == std::string::npos);
    }
  };
  expect_error("empty", {});
  expect_error("truncated", {good.begin(), good.begin() + static_cast<long>(good.size() / 2)});
  expect_error("signature only", {good.begin(), good.begin() + 8});
  std::vector<std::uint8_t> flipped = good;
  flipped[good.size() / 2] ^= 0x40;  // inside IDAT: CRC mismatch
  expect_error("bit flip", flipped);
  std::vector<std::uint8_t> garbage = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 'x', 'y'};
  expect_error("garbage", garbage);
  CHECK_THROWS_AS(read_png(d.path / "none.png"), InputError);
  CHECK_THROWS_WITH(read_png(d.path / "none.png"),
                    doctest::Contains((d.path / "none.png").string().c_str()));
}
