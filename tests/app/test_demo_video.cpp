// `vifault demo` on the shipped demo_video campaign, as `make demo` runs it: the video has the
// frames, the size and the panels it should (the faulted left camera with its tracks and the
// fault banner, the top view with the run, the baseline and the truth).
#include <doctest/doctest.h>

#include <opencv2/imgcodecs.hpp>
#include <string>

#include "test_util.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

const std::string kExe = VIFAULT_EXE;

int sh(const std::string& cmd) { return test::shell_status(cmd); }

// Pixel counts of a region of a BGR frame by colour class (H.264 shifts colours a little: the
// classes are wide).
struct Colours {
  int green = 0;  // the tracked features' circles (0, 220, 0)
  int red = 0;    // the fault banner and the faulted run's line (BGR 0, 0, 255)
  int blue = 0;   // the run's line outside the fault (BGR 200, 90, 30)
  int white = 0;  // the top view's background
  int dark = 0;   // the "NO FRAME" fill (BGR 40, 0, 0)
  int total = 0;
};

Colours count(const cv::Mat& img, const cv::Rect& roi) {
  Colours c;
  const cv::Mat r = img(roi);
  for (int y = 0; y < r.rows; ++y) {
    for (int x = 0; x < r.cols; ++x) {
      const cv::Vec3b p = r.at<cv::Vec3b>(y, x);
      const int b = p[0], g = p[1], rr = p[2];
      ++c.total;
      if (g > 160 && rr < 90 && b < 90) ++c.green;
      if (rr > 170 && g < 90 && b < 90) ++c.red;
      if (b > 150 && rr < 90 && g > 50 && g < 140) ++c.blue;
      if (b > 235 && g > 235 && rr > 235) ++c.white;
      if (b < 70 && g < 25 && rr < 25) ++c.dark;
    }
  }
  return c;
}

cv::Mat frame_at(const fs::path& mp4, double t_s, const fs::path& png) {
  REQUIRE(sh("ffmpeg -loglevel error -y -ss " + std::to_string(t_s) + " -i " + mp4.string() +
             " -frames:v 1 " + png.string()) == 0);
  const cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  REQUIRE(img.cols == 1232);
  REQUIRE(img.rows == 480);
  return img;
}

}  // namespace

TEST_CASE("slow: vifault demo on the demo_video campaign: 12 s at 20 Hz, 1232x480, camera panel "
          "with tracks and fault banner, top view with the run") {
  test::TempDir d("demo_video");
  const fs::path src = VIFAULT_SOURCE_DIR;
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";
  const fs::path camp = d.path / "video";
  REQUIRE(sh(env + kExe + " campaign " + (src / "campaigns/demo_video.json").string() +
             " --out " + camp.string() + " --jobs 2 >/dev/null 2>" + (d.path / "err").string()) ==
          0);
  // As scripts/demo.sh: the 2.5 s blackout from 8 s, shown from 3 s for 12 s (frames from 3 s
  // to 15 s, both ends included: 241 at 20 Hz).
  const fs::path mp4 = d.path / "demo.mp4";
  REQUIRE(sh(kExe + " demo --campaign " + camp.string() +
             " --run 'camera_drop/50 frames at 8 s' --start 3 --duration 12 --out " +
             mp4.string() + " > " + (d.path / "demo.out").string() + " 2>&1") == 0);
  CHECK(read_text_file(d.path / "demo.out").find("demo: 241 frames written") != std::string::npos);
  REQUIRE(sh("ffprobe -v error -select_streams v:0 -count_frames -show_entries "
             "stream=width,height,nb_read_frames,r_frame_rate -of default=nw=1 " +
             mp4.string() + " > " + (d.path / "probe.txt").string()) == 0);
  const std::string probe = read_text_file(d.path / "probe.txt");
  CAPTURE(probe);
  CHECK(probe.find("width=1232") != std::string::npos);
  CHECK(probe.find("height=480") != std::string::npos);
  CHECK(probe.find("r_frame_rate=20/1") != std::string::npos);
  CHECK(probe.find("nb_read_frames=241") != std::string::npos);

  const cv::Rect camera(0, 0, 752, 480), top(752, 0, 480, 480);
  // 2 s into the clip (t = 5 s, before the fault): the camera image with its tracked features,
  // no banner; the top view white with the run's line drawn in blue.
  const cv::Mat before = frame_at(mp4, 2.0, d.path / "before.png");
  const Colours cb = count(before, camera), tb = count(before, top);
  MESSAGE("before the fault: green " << cb.green << ", red " << cb.red << ", dark " << cb.dark
                                     << "; top view white " << tb.white << " of " << tb.total
                                     << ", blue " << tb.blue);
  CHECK(cb.green > 300);  // dozens of feature circles
  CHECK(cb.red < 50);
  CHECK(cb.dark < cb.total / 4);
  CHECK(tb.white > tb.total * 7 / 10);
  CHECK(tb.blue > 30);
  // 6 s into the clip (t = 9 s, inside the blackout 8-10.5 s): no frame (dark fill), no
  // features, the red banner; the faulted run's line red in the top view.
  const cv::Mat during = frame_at(mp4, 6.0, d.path / "during.png");
  const Colours cd = count(during, camera), td = count(during, top);
  MESSAGE("inside the fault: green " << cd.green << ", red " << cd.red << ", dark " << cd.dark
                                     << "; top view red " << td.red);
  CHECK(cd.dark > cd.total * 8 / 10);
  CHECK(cd.green < 50);
  CHECK(cd.red > 300);
  CHECK(td.red > 10);
  CHECK(td.red > tb.red);
}
