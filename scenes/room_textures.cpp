// The industrial room's textures (room_textures.hpp).
#include "room_textures.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

namespace room {

namespace {

int ri(Rng& r, int lo, int hi) {  // uniform integer in [lo, hi]
  return lo + static_cast<int>(r.uniform_int(static_cast<std::uint64_t>(hi - lo + 1)));
}
cv::Scalar grey(int v) { return cv::Scalar(v, v, v); }

// ---- texture generators (BGR, 8 bit) -------------------------------------------------------

/// Smooth value noise in [-1, 1] at a given cell size [px].
cv::Mat value_noise(Rng& r, int size, int cell) {
  const int n = size / cell + 2;
  cv::Mat small(n, n, CV_32F);
  for (int i = 0; i < n * n; ++i) small.at<float>(i) = static_cast<float>(r.uniform(-1, 1));
  cv::Mat big;
  cv::resize(small, big, cv::Size(n * cell, n * cell), 0, 0, cv::INTER_CUBIC);
  return big(cv::Rect(0, 0, size, size)).clone();
}

void random_text(cv::Mat& img, Rng& r, cv::Rect area, int lines, double scale, int colour,
                 int thickness) {
  static const char* kWords[] = {"BAY", "LINE", "A7", "CNC", "ZONE", "12B", "QC", "PUMP", "VALVE",
                                 "AIR", "400V", "LOT", "STOCK", "TOOL", "M8", "XR", "DOCK", "PPE"};
  for (int l = 0; l < lines; ++l) {
    std::string s;
    const int words = ri(r, 1, 3);
    for (int w = 0; w < words; ++w) s += std::string(w ? " " : "") + kWords[r.uniform_int(18)];
    const int y = area.y + static_cast<int>((l + 1) * area.height / (lines + 0.5));
    cv::putText(img, s, cv::Point(area.x + ri(r, 0, std::max(1, area.width / 8)), y),
                cv::FONT_HERSHEY_SIMPLEX, scale, grey(colour), thickness, cv::LINE_AA);
  }
}

/// A label: light rectangle with a dark border, text and a barcode.
void label(cv::Mat& img, Rng& r, cv::Rect rc) {
  cv::rectangle(img, rc, grey(225), cv::FILLED);
  cv::rectangle(img, rc, grey(30), 2);
  random_text(img, r, cv::Rect(rc.x + 4, rc.y, rc.width - 8, rc.height * 2 / 3), 2,
              rc.height / 70.0, 25, std::max(1, rc.height / 40));
  int x = rc.x + 6;
  while (x < rc.x + rc.width - 8) {
    const int w = ri(r, 1, 4);
    cv::rectangle(img, cv::Rect(x, rc.y + rc.height * 2 / 3, w, rc.height / 4), grey(20),
                  cv::FILLED);
    x += w + ri(r, 1, 4);
  }
}

}  // namespace

cv::Mat concrete(Rng& r, int size) {
  cv::Mat n = value_noise(r, size, 64) * 0.6 + value_noise(r, size, 16) * 0.3 +
              value_noise(r, size, 4) * 0.15;
  cv::Mat g;
  n.convertTo(g, CV_8U, 45, 120);
  cv::Mat img;
  cv::cvtColor(g, img, cv::COLOR_GRAY2BGR);
  for (int i = 0; i < size / 10; ++i) {  // stains and patches with hard edges
    const int v = ri(r, 50, 200);
    const cv::Point c(ri(r, 0, size), ri(r, 0, size));
    if (i % 3 == 0) {
      cv::rectangle(img, cv::Rect(c.x, c.y, ri(r, 10, 60), ri(r, 10, 60)), grey(v), cv::FILLED);
    } else {
      cv::circle(img, c, ri(r, 4, 30), grey(v), cv::FILLED);
    }
  }
  for (int i = 0; i < 8; ++i) {  // cracks
    cv::Point p(ri(r, 0, size), ri(r, 0, size));
    for (int k = 0; k < 12; ++k) {
      const cv::Point q = p + cv::Point(ri(r, -30, 30), ri(r, -30, 30));
      cv::line(img, p, q, grey(40), 2);
      p = q;
    }
  }
  // Expansion joints on a 1 m grid (the texture spans 2 m).
  for (int k = 0; k <= 2; ++k) {
    const int x = k * size / 2;
    cv::line(img, cv::Point(x, 0), cv::Point(x, size), grey(35), 5);
    cv::line(img, cv::Point(0, x), cv::Point(size, x), grey(35), 5);
  }
  return img;
}

cv::Mat wall_panels(Rng& r, int size) {
  cv::Mat img(size, size, CV_8UC3);
  const int cols = 3;
  const int pw = size / cols;
  for (int c = 0; c < cols; ++c) {
    for (int row = 0; row < 2; ++row) {
      const cv::Rect rc(c * pw, row * size / 2, pw, size / 2);
      const int base = ri(r, 90, 190);
      cv::rectangle(img, rc, grey(base), cv::FILLED);
      cv::rectangle(img, rc, grey(base - 60), 4);
      for (int k = 1; k < 6; ++k) {  // ribs
        const int x = rc.x + k * pw / 6;
        cv::line(img, cv::Point(x, rc.y + 8), cv::Point(x, rc.y + rc.height - 8), grey(base - 35),
                 3);
      }
      for (int b = 0; b < 4; ++b) {  // bolts at the corners
        const cv::Point p(rc.x + (b % 2 ? pw - 12 : 12), rc.y + (b / 2 ? rc.height - 12 : 12));
        cv::circle(img, p, 5, grey(40), cv::FILLED);
      }
      if (r.bernoulli(0.6)) {
        label(img, r, cv::Rect(rc.x + ri(r, 15, pw / 2), rc.y + ri(r, 20, rc.height / 2),
                               ri(r, 60, 120), ri(r, 30, 60)));
      }
      for (int s = 0; s < 6; ++s) {  // grime spots
        cv::circle(img, cv::Point(rc.x + ri(r, 0, pw), rc.y + ri(r, 0, rc.height)), ri(r, 2, 9),
                   grey(base - ri(r, 30, 70)), cv::FILLED);
      }
    }
  }
  return img;
}

cv::Mat hazard(int size, int stripe) {
  cv::Mat img(size / 4, size, CV_8UC3, cv::Scalar(0, 200, 235));
  for (int x = -size; x < size * 2; x += 2 * stripe) {
    std::vector<cv::Point> poly = {{x, 0}, {x + stripe, 0}, {x + stripe + size / 4, size / 4},
                                   {x + size / 4, size / 4}};
    cv::fillConvexPoly(img, poly, cv::Scalar(25, 25, 25));
  }
  return img;
}

cv::Mat poster(Rng& r, int w, int h) {
  cv::Mat img(h, w, CV_8UC3, grey(ri(r, 180, 235)));
  cv::rectangle(img, cv::Rect(0, 0, w, h / 6), grey(ri(r, 20, 80)), cv::FILLED);
  random_text(img, r, cv::Rect(8, 0, w - 16, h / 6), 1, h / 300.0, 235, 3);
  for (int i = 0; i < 14; ++i) {  // shapes
    const int v = ri(r, 10, 160);
    const cv::Point c(ri(r, 20, w - 20), ri(r, h / 5, h * 3 / 4));
    switch (i % 3) {
      case 0: cv::circle(img, c, ri(r, 10, w / 8), grey(v), cv::FILLED); break;
      case 1:
        cv::rectangle(img, cv::Rect(c.x, c.y, ri(r, 15, w / 4), ri(r, 15, h / 6)), grey(v),
                      cv::FILLED);
        break;
      default: {
        std::vector<cv::Point> t = {c, c + cv::Point(ri(r, 20, 60), ri(r, -40, 40)),
                                    c + cv::Point(ri(r, -40, 40), ri(r, 20, 60))};
        cv::fillConvexPoly(img, t, grey(v));
      }
    }
  }
  random_text(img, r, cv::Rect(10, h * 3 / 4, w - 20, h / 4 - 10), 3, h / 500.0, 20, 2);
  cv::rectangle(img, cv::Rect(0, 0, w, h), grey(20), 6);
  return img;
}

cv::Mat sign(Rng& r, int w, int h, const std::string& text, bool dark) {
  cv::Mat img(h, w, CV_8UC3, dark ? grey(30) : grey(230));
  cv::rectangle(img, cv::Rect(6, 6, w - 12, h - 12), dark ? grey(230) : grey(30), 8);
  const double scale = h / 60.0;
  int base = 0;
  const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_DUPLEX, scale, 5, &base);
  cv::putText(img, text, cv::Point((w - ts.width) / 2, (h + ts.height) / 2),
              cv::FONT_HERSHEY_DUPLEX, scale, dark ? grey(235) : grey(20), 5, cv::LINE_AA);
  std::vector<cv::Point> tri = {{20, h - 20}, {60, h - 20}, {40, h - 55}};
  cv::fillConvexPoly(img, tri, dark ? grey(230) : grey(30));
  (void)r;
  return img;
}

cv::Mat door(Rng& r, int w, int h) {
  cv::Mat img(h, w, CV_8UC3, grey(ri(r, 110, 150)));
  cv::rectangle(img, cv::Rect(0, 0, w, h), grey(40), 10);
  cv::rectangle(img, cv::Rect(w / 4, h / 8, w / 2, h / 4), grey(35), cv::FILLED);  // window
  cv::rectangle(img, cv::Rect(w / 4, h / 8, w / 2, h / 4), grey(200), 4);
  cv::rectangle(img, cv::Rect(w * 3 / 4, h / 2, w / 10, h / 25), grey(220), cv::FILLED);
  cv::rectangle(img, cv::Rect(w / 8, h * 7 / 8, w * 3 / 4, h / 16), grey(70), cv::FILLED);
  label(img, r, cv::Rect(w / 3, h * 9 / 20, w / 3, h / 14));
  return img;
}

cv::Mat machine(Rng& r, int size) {
  cv::Mat img(size, size, CV_8UC3, grey(ri(r, 130, 170)));
  for (int i = 0; i < 6; ++i) {  // panels
    const cv::Rect rc(ri(r, 0, size * 2 / 3), ri(r, 0, size * 2 / 3), ri(r, 60, size / 3),
                      ri(r, 60, size / 3));
    cv::rectangle(img, rc, grey(ri(r, 60, 210)), cv::FILLED);
    cv::rectangle(img, rc, grey(30), 3);
  }
  const cv::Rect ctl(size / 10, size / 10, size / 3, size / 4);  // control panel
  cv::rectangle(img, ctl, grey(40), cv::FILLED);
  cv::rectangle(img, cv::Rect(ctl.x + 10, ctl.y + 10, ctl.width - 20, ctl.height / 3), grey(200),
                cv::FILLED);
  for (int b = 0; b < 8; ++b) {
    cv::circle(img, cv::Point(ctl.x + 20 + (b % 4) * (ctl.width - 40) / 3,
                              ctl.y + ctl.height / 2 + 15 + (b / 4) * 30),
               8, grey(b % 2 ? 230 : 120), cv::FILLED);
  }
  for (int k = 0; k < 10; ++k) {  // vents
    cv::rectangle(img, cv::Rect(size * 6 / 10, size * 6 / 10 + k * 18, size / 3, 8), grey(25),
                  cv::FILLED);
  }
  cv::Mat h = hazard(size, 24);
  h(cv::Rect(0, 0, size, size / 16)).copyTo(img(cv::Rect(0, size - size / 16, size, size / 16)));
  label(img, r, cv::Rect(size / 2, size / 8, size / 4, size / 10));
  return img;
}

cv::Mat cabinet(Rng& r, int size) {
  cv::Mat img(size, size, CV_8UC3, grey(ri(r, 70, 110)));
  const int rows = 5;
  for (int k = 0; k < rows; ++k) {
    const cv::Rect d(12, 12 + k * (size - 24) / rows, size - 24, (size - 24) / rows - 12);
    cv::rectangle(img, d, grey(ri(r, 150, 200)), cv::FILLED);
    cv::rectangle(img, d, grey(30), 3);
    cv::rectangle(img, cv::Rect(d.x + d.width / 3, d.y + d.height / 3, d.width / 3, d.height / 6),
                  grey(35), cv::FILLED);
    label(img, r, cv::Rect(d.x + 15, d.y + 10, d.width / 5, d.height / 3));
  }
  return img;
}

cv::Mat cardboard(Rng& r, int size) {
  cv::Mat n = value_noise(r, size, 32) * 0.3;
  cv::Mat g;
  n.convertTo(g, CV_8U, 30, 150);
  cv::Mat img;
  cv::cvtColor(g, img, cv::COLOR_GRAY2BGR);
  cv::rectangle(img, cv::Rect(size / 2 - size / 16, 0, size / 8, size), grey(205), cv::FILLED);
  label(img, r, cv::Rect(size / 10, size / 5, size / 3, size / 5));
  for (int a = 0; a < 2; ++a) {  // "this side up" arrows
    const int x = size * 2 / 3 + a * size / 7;
    cv::arrowedLine(img, cv::Point(x, size * 3 / 4), cv::Point(x, size / 2), grey(30), 8,
                    cv::LINE_8, 0, 0.35);
  }
  random_text(img, r, cv::Rect(10, size * 3 / 5, size / 2, size / 3), 2, size / 300.0, 40, 3);
  return img;
}

cv::Mat perforated(int size, int base) {
  cv::Mat img(size, size, CV_8UC3, grey(base));
  for (int y = 16; y < size; y += 32) {
    for (int x = 16; x < size; x += 32) {
      cv::rectangle(img, cv::Rect(x - 5, y - 9, 10, 18), grey(25), cv::FILLED);
    }
  }
  return img;
}

cv::Mat pegboard(Rng& r, int size) {
  cv::Mat img = perforated(size, 170);
  for (int t = 0; t < 12; ++t) {  // tool silhouettes
    const cv::Point c(ri(r, 30, size - 30), ri(r, 30, size - 30));
    const int v = ri(r, 20, 80);
    cv::rectangle(img, cv::Rect(c.x, c.y, ri(r, 8, 20), ri(r, 60, 160)), grey(v), cv::FILLED);
    cv::circle(img, c + cv::Point(8, 0), ri(r, 14, 26), grey(v), cv::FILLED);
  }
  return img;
}

cv::Mat ceiling_tiles(Rng& r, int size) {
  cv::Mat img(size, size, CV_8UC3, grey(200));
  const int n = 4;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const cv::Rect rc(i * size / n, j * size / n, size / n, size / n);
      cv::rectangle(img, rc, grey(ri(r, 150, 215)), cv::FILLED);
      cv::rectangle(img, rc, grey(60), 6);
      if (r.bernoulli(0.3)) {
        cv::circle(img, cv::Point(rc.x + rc.width / 2, rc.y + rc.height / 2), rc.width / 6,
                   grey(70), cv::FILLED);
      }
    }
  }
  return img;
}

cv::Mat metal_bands(Rng& r, int size) {
  cv::Mat n = value_noise(r, size, 64) * 0.25;
  cv::Mat g;
  n.convertTo(g, CV_8U, 40, ri(r, 110, 170));
  cv::Mat img;
  cv::cvtColor(g, img, cv::COLOR_GRAY2BGR);
  for (int k = 0; k < 4; ++k) {
    cv::rectangle(img, cv::Rect(k * size / 4, 0, size / 24, size), grey(40), cv::FILLED);
  }
  cv::rectangle(img, cv::Rect(size / 3, size / 3, size / 5, size / 3), grey(230), cv::FILLED);
  return img;
}

cv::Mat column_tex(Rng& r, int size) {
  cv::Mat img = concrete(r, size);
  cv::Mat h = hazard(size, 32);
  h.copyTo(img(cv::Rect(0, size - size / 4, size, size / 4)));
  label(img, r, cv::Rect(size / 4, size / 6, size / 2, size / 8));
  return img;
}

}  // namespace room
