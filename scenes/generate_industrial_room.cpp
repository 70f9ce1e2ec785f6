// generate_industrial_room <out_dir>: writes the default industrial room (room.obj, room.mtl,
// textures/*.png, scene.json). Everything comes from procedural generators seeded by name,
// so the output is the same bytes on every run. The hall (12 x 14 x 5 m, world z up) holds
// the EuRoC Vicon Room 1 flight volume (x -2.5..2.5, y -2.8..3.7, z 0.5..2.3 m) with clearance;
// furniture stands outside x in [-3, 3] x y in [-3.4, 4.3].
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/rng.hpp"

namespace fs = std::filesystem;
using vifault::Rng;
using vifault::Vec3;

namespace {

constexpr std::uint64_t kSeed = 20240611;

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

// ---- geometry ----------------------------------------------------------------------------

class ObjWriter {
 public:
  /// Quad with centre c, half-extents a (texture right) and b (texture up); normal a x b.
  /// UVs span |2a| / tile by |2b| / tile, or 0..1 when tile <= 0. Large quads are split into
  /// cells of at most kCellM so that the renderer's per-vertex lighting stays smooth.
  void quad(const std::string& mat, const Vec3& c, const Vec3& a, const Vec3& b, double tile) {
    constexpr double kCellM = 0.5;
    const Vec3 n = a.cross(b).normalized();
    const double us = tile > 0 ? 2 * a.norm() / tile : 1.0;
    const double vs = tile > 0 ? 2 * b.norm() / tile : 1.0;
    const int na = std::max(1, static_cast<int>(std::ceil(2 * a.norm() / kCellM)));
    const int nb = std::max(1, static_cast<int>(std::ceil(2 * b.norm() / kCellM)));
    v_ << "vn " << n.x() << " " << n.y() << " " << n.z() << "\n";
    ++nn_;
    const long first = nv_ + 1;
    for (int j = 0; j <= nb; ++j) {
      for (int i = 0; i <= na; ++i) {
        const double fa = static_cast<double>(i) / na, fb = static_cast<double>(j) / nb;
        const Vec3 p = c - a - b + 2 * fa * a + 2 * fb * b;
        v_ << "v " << p.x() << " " << p.y() << " " << p.z() << "\n";
        v_ << "vt " << fa * us << " " << fb * vs << "\n";
        ++nv_;
      }
    }
    faces_ << "usemtl " << mat << "\n";
    for (int j = 0; j < nb; ++j) {
      for (int i = 0; i < na; ++i) {
        const long v00 = first + j * (na + 1) + i, v10 = v00 + 1, v01 = v00 + (na + 1), v11 = v01 + 1;
        faces_ << "f";
        for (long v : {v00, v10, v11, v01}) faces_ << " " << v << "/" << v << "/" << nn_;
        faces_ << "\n";
      }
    }
  }
  /// Axis-aligned box lo..hi; `front` (if set) textures the face whose outward normal is
  /// front_dir (+-x or +-y) with 0..1 UVs; the rest tiles `mat` at `tile` metres.
  void box(const std::string& name, const std::string& mat, const Vec3& lo, const Vec3& hi,
           double tile, const std::string& front = "", const Vec3& front_dir = Vec3::Zero()) {
    faces_ << "o " << name << "\n";
    const Vec3 c = 0.5 * (lo + hi);
    const Vec3 h = 0.5 * (hi - lo);
    const Vec3 X(h.x(), 0, 0), Y(0, h.y(), 0), Z(0, 0, h.z());
    auto side = [&](const Vec3& n, const Vec3& a, const Vec3& b) {
      const bool is_front = !front.empty() && n.normalized().isApprox(front_dir);
      quad(is_front ? front : mat, c + n, a, b, is_front ? 0.0 : tile);
    };
    side(X, Y, Z);
    side(-X, -Y, Z);
    side(Y, -X, Z);
    side(-Y, X, Z);
    side(Z, X, Y);
    side(-Z, X, -Y);
  }
  /// An n-sided prism (pipe) along axis 0 (x) or 1 (y) from s0 to s1, centre (c1, c2), radius.
  void pipe(const std::string& name, const std::string& mat, int axis, double s0, double s1,
            double c1, double c2, double radius, int sides) {
    faces_ << "o " << name << "\n";
    for (int k = 0; k < sides; ++k) {
      const double a0 = 2 * M_PI * k / sides;
      const double a1 = 2 * M_PI * (k + 1) / sides;
      const double am = 0.5 * (a0 + a1);
      const double w = radius * std::sin(M_PI / sides);   // half side width
      const double d = radius * std::cos(M_PI / sides);   // apothem
      auto at = [&](double s, double u, double v) {
        return axis == 0 ? Vec3(s, c1 + u, c2 + v) : Vec3(c1 + u, s, c2 + v);
      };
      const Vec3 centre = at(0.5 * (s0 + s1), d * std::cos(am), d * std::sin(am));
      const Vec3 along = at(0.5 * (s1 - s0), 0, 0) - at(0, 0, 0);
      const Vec3 across = (at(0, std::cos(a1), std::sin(a1)) - at(0, std::cos(a0), std::sin(a0)))
                              .normalized() * w;
      quad(mat, centre, along, across, 1.0);
    }
  }
  std::string text(const std::string& mtllib) const {
    return "# vifault industrial room (generated by scenes/generate_industrial_room)\nmtllib " +
           mtllib + "\n" + v_.str() + faces_.str();
  }

 private:
  std::ostringstream v_;
  std::ostringstream faces_;
  int nv_ = 0;
  int nn_ = 0;
};

void build(const fs::path& dir) {
  fs::create_directories(dir / "textures");
  std::ostringstream mtl;
  auto tex = [&](const std::string& name, const cv::Mat& img) {
    if (!cv::imwrite((dir / "textures" / (name + ".png")).string(), img)) {
      throw vifault::RuntimeFailure("cannot write texture " + name);
    }
    mtl << "newmtl " << name << "\nKd 1 1 1\nmap_Kd textures/" << name << ".png\n\n";
  };
  auto R = [](const std::string& name) { return Rng::stream(kSeed, "scene." + name); };
  {
    Rng r = R("concrete");
    tex("concrete", concrete(r, 1024));
  }
  for (int i = 0; i < 3; ++i) {
    Rng r = R("wall" + std::to_string(i));
    tex("wall" + std::to_string(i), wall_panels(r, 1024));
  }
  tex("hazard", hazard(1024, 64));
  for (int i = 0; i < 8; ++i) {
    Rng r = R("poster" + std::to_string(i));
    tex("poster" + std::to_string(i), poster(r, 512, 720));
  }
  const char* signs[] = {"EXIT", "DANGER", "PPE AREA", "FORKLIFTS", "NO ENTRY", "BAY 3"};
  for (int i = 0; i < 6; ++i) {
    Rng r = R(std::string("sign") + std::to_string(i));
    tex("sign" + std::to_string(i), sign(r, 768, 256, signs[i], i % 2 == 1));
  }
  for (int i = 0; i < 2; ++i) {
    Rng r = R("door" + std::to_string(i));
    tex("door" + std::to_string(i), door(r, 512, 1024));
  }
  for (int i = 0; i < 3; ++i) {
    Rng r = R("machine" + std::to_string(i));
    tex("machine" + std::to_string(i), machine(r, 1024));
  }
  {
    Rng r = R("cabinet");
    tex("cabinet", cabinet(r, 512));
  }
  for (int i = 0; i < 3; ++i) {
    Rng r = R("box" + std::to_string(i));
    tex("box" + std::to_string(i), cardboard(r, 512));
  }
  tex("shelf", perforated(512, 90));
  {
    Rng r = R("pegboard");
    tex("pegboard", pegboard(r, 1024));
  }
  {
    Rng r = R("ceiling");
    tex("ceiling", ceiling_tiles(r, 1024));
  }
  {
    Rng r = R("metal");
    tex("metal", metal_bands(r, 512));
  }
  {
    Rng r = R("column");
    tex("column", column_tex(r, 512));
  }
  mtl << "newmtl lamp\nKd 0 0 0\nKe 1 1 1\n\n";

  ObjWriter o;
  const double X = 6.0, Y = 7.0, H = 5.0;
  // Hall: floor, ceiling and walls (normals inwards).
  o.box("floor_slab", "concrete", Vec3(-X, -Y, -0.2), Vec3(X, Y, 0.0), 2.0);
  o.quad("ceiling", Vec3(0, 0, H), Vec3(X, 0, 0), Vec3(0, -Y, 0), 2.4);
  o.quad("wall0", Vec3(0, Y, H / 2), Vec3(X, 0, 0), Vec3(0, 0, H / 2), 3.0);   // north (y = +7)
  o.quad("wall1", Vec3(0, -Y, H / 2), Vec3(-X, 0, 0), Vec3(0, 0, H / 2), 3.0);   // south
  o.quad("wall2", Vec3(X, 0, H / 2), Vec3(0, -Y, 0), Vec3(0, 0, H / 2), 3.0);    // east
  o.quad("wall2", Vec3(-X, 0, H / 2), Vec3(0, Y, 0), Vec3(0, 0, H / 2), 3.0);  // west
  // Floor markings: walkway borders around the flight volume and hazard bands.
  const double zm = 0.005;
  o.quad("hazard", Vec3(0, -3.4, zm), Vec3(3.2, 0, 0), Vec3(0, 0.08, 0), 0.5);
  o.quad("hazard", Vec3(0, 4.3, zm), Vec3(3.2, 0, 0), Vec3(0, 0.08, 0), 0.5);
  o.quad("hazard", Vec3(-3.2, 0.45, zm), Vec3(0, 3.85, 0), Vec3(-0.08, 0, 0), 0.5);
  o.quad("hazard", Vec3(3.2, 0.45, zm), Vec3(0, 3.85, 0), Vec3(-0.08, 0, 0), 0.5);
  for (int k = 0; k < 6; ++k) {  // crosswalk blocks and numbered bay squares
    o.quad("hazard", Vec3(-2.0 + 0.8 * k, -5.2, zm), Vec3(0.25, 0, 0), Vec3(0, 0.6, 0), 0.5);
    o.quad("sign" + std::to_string(k), Vec3(-2.5 + k, 0.5 + (k % 2 ? 1.5 : -1.5), zm),
           Vec3(0.45, 0, 0), Vec3(0, 0.15, 0), 0.0);
  }
  // Doors, posters and signs on the walls (1 cm proud). A wall quad's texture-right axis is
// view direction x up, so its normal a x b points into the hall and text reads correctly.
  o.box("door_n", "metal", Vec3(-1.0, Y - 0.06, 0), Vec3(0.2, Y, 2.3), 1.0, "door0", -Vec3::UnitY());
  o.box("door_s", "metal", Vec3(1.5, -Y, 0), Vec3(2.7, -Y + 0.06, 2.3), 1.0, "door1", Vec3::UnitY());
  o.box("door_e", "metal", Vec3(X - 0.06, -1.0, 0), Vec3(X, 1.4, 3.0), 1.0, "door1", -Vec3::UnitX());
  int pi = 0;
  auto poster_on = [&](int wall, double s, double z, double w, double h) {
    const std::string m = "poster" + std::to_string(pi++ % 8);
    const Vec3 up(0, 0, h / 2);
    if (wall == 0) o.quad(m, Vec3(s, Y - 0.01, z), Vec3(w / 2, 0, 0), up, 0.0);
    if (wall == 1) o.quad(m, Vec3(s, -Y + 0.01, z), Vec3(-w / 2, 0, 0), up, 0.0);
    if (wall == 2) o.quad(m, Vec3(X - 0.01, s, z), Vec3(0, -w / 2, 0), up, 0.0);
    if (wall == 3) o.quad(m, Vec3(-X + 0.01, s, z), Vec3(0, w / 2, 0), up, 0.0);
  };
  for (int wall = 0; wall < 4; ++wall) {
    const double extent = wall < 2 ? X : Y;
    for (double s = -extent + 1.2; s < extent - 1.0; s += 2.3) {
      poster_on(wall, s, 2.6 + 0.4 * std::sin(3 * s + wall), 0.8, 1.1);
    }
  }
  int si = 0;
  auto sign_on = [&](int wall, double s, double z) {
    const std::string m = "sign" + std::to_string(si++ % 6);
    const Vec3 up(0, 0, 0.2);
    if (wall == 0) o.quad(m, Vec3(s, Y - 0.02, z), Vec3(0.6, 0, 0), up, 0.0);
    if (wall == 1) o.quad(m, Vec3(s, -Y + 0.02, z), Vec3(-0.6, 0, 0), up, 0.0);
    if (wall == 2) o.quad(m, Vec3(X - 0.02, s, z), Vec3(0, -0.6, 0), up, 0.0);
    if (wall == 3) o.quad(m, Vec3(-X + 0.02, s, z), Vec3(0, 0.6, 0), up, 0.0);
  };
  for (int wall = 0; wall < 4; ++wall) {
    sign_on(wall, -2.0, 1.5);
    sign_on(wall, 2.5, 1.2);
    sign_on(wall, 0.3, 4.0);
  }
  // Columns (outside the flight volume).
  for (double cx : {-4.5, 4.5}) {
    for (double cy : {-5.0, 0.5, 5.5}) {
      o.box("column", "column", Vec3(cx - 0.2, cy - 0.2, 0), Vec3(cx + 0.2, cy + 0.2, H), 1.6);
    }
  }
  // Machine tools along the east side and the south wall.
  auto machine_at = [&](const std::string& n, int t, double x, double y, const Vec3& face) {
    const std::string m = "machine" + std::to_string(t);
    o.box(n + "_base", m, Vec3(x - 0.8, y - 0.6, 0), Vec3(x + 0.8, y + 0.6, 1.0), 1.6, m, face);
    o.box(n + "_column", m, Vec3(x - 0.3, y - 0.3, 1.0), Vec3(x + 0.3, y + 0.3, 2.2), 1.2);
    o.box(n + "_head", "metal", Vec3(x - 0.5, y - 0.4, 2.2), Vec3(x + 0.5, y + 0.4, 2.6), 1.0);
  };
  machine_at("lathe", 0, 4.6, -2.4, -Vec3::UnitX());
  machine_at("mill", 1, 4.6, 2.6, -Vec3::UnitX());
  machine_at("press", 2, -1.5, -6.0, Vec3::UnitY());
  // Cabinets along the west wall, shelving with boxes along the north wall.
  for (int k = 0; k < 4; ++k) {
    const double y = -2.5 + 1.1 * k;
    o.box("cabinet", "cabinet", Vec3(-X, y, 0), Vec3(-X + 0.6, y + 1.0, 1.8), 1.0, "cabinet",
          Vec3::UnitX());
  }
  Rng boxes = R("boxes");
  for (int bay = 0; bay < 3; ++bay) {
    const double x0 = -5.0 + 3.4 * bay;
    const double x1 = x0 + 3.0;
    for (double x : {x0, x1}) {
      o.box("shelf_upright", "shelf", Vec3(x, Y - 1.1, 0), Vec3(x + 0.08, Y - 0.1, 3.2), 0.5);
    }
    for (int level = 0; level < 4; ++level) {
      const double z = 0.15 + 0.95 * level;
      o.box("shelf_board", "metal", Vec3(x0, Y - 1.1, z), Vec3(x1 + 0.08, Y - 0.1, z + 0.05), 1.0);
      double x = x0 + 0.15;
      while (true) {
        const double w = boxes.uniform(0.3, 0.7);
        if (x + w > x1 - 0.1) break;
        const double h = boxes.uniform(0.25, 0.75);
        const double d = boxes.uniform(0.4, 0.9);
        const std::string m = "box" + std::to_string(boxes.uniform_int(3));
        o.box("carton", m, Vec3(x, Y - 0.15 - d, z + 0.05), Vec3(x + w, Y - 0.15, z + 0.05 + h),
              0.6, m, -Vec3::UnitY());
        x += w + boxes.uniform(0.05, 0.25);
      }
    }
  }
  // Workbench with a pegboard on the south wall, pallets with boxes in the south-west corner.
  o.box("bench_top", "metal", Vec3(-5.4, -Y + 0.1, 0.9), Vec3(-2.8, -Y + 0.9, 0.95), 1.0);
  for (double x : {-5.3, -2.95}) {
    o.box("bench_leg", "shelf", Vec3(x, -Y + 0.15, 0), Vec3(x + 0.08, -Y + 0.85, 0.9), 0.5);
  }
  o.box("toolbox", "cabinet", Vec3(-4.9, -Y + 0.2, 0.95), Vec3(-4.3, -Y + 0.6, 1.3), 0.5);
  o.quad("pegboard", Vec3(-4.1, -Y + 0.02, 1.6), Vec3(-1.3, 0, 0), Vec3(0, 0, 0.6), 0.0);
  for (int k = 0; k < 5; ++k) {
    const double x = 4.0 + (k % 2) * 0.9;
    const double y = -6.3 + (k / 2) * 0.0 + (k % 3) * 0.1;
    const double z = 0.15 + (k / 2) * 0.6;
    o.box("pallet_box", "box" + std::to_string(k % 3), Vec3(x - 0.4, y - 0.4, z),
          Vec3(x + 0.4, y + 0.4, z + 0.55), 0.6, "box" + std::to_string(k % 3), Vec3::UnitY());
  }
  o.box("pallet", "shelf", Vec3(3.4, -6.9, 0), Vec3(5.6, -5.7, 0.15), 0.5);
  // Ceiling: pipes, ducts, cable trays and lamps.
  for (int k = 0; k < 4; ++k) {
    o.pipe("pipe", "metal", 1, -Y, Y, -3.5 + 2.3 * k, 4.3 - 0.15 * (k % 2), 0.08 + 0.03 * k, 8);
  }
  o.pipe("pipe_x", "metal", 0, -X, X, -1.5, 4.45, 0.1, 8);
  o.box("duct", "metal", Vec3(-X, 2.6, 3.9), Vec3(X, 3.4, 4.4), 1.5);
  o.box("duct", "metal", Vec3(-0.5, -Y, 4.0), Vec3(0.3, Y, 4.5), 1.5);
  o.box("cable_tray", "shelf", Vec3(-X, -4.0, 3.6), Vec3(X, -3.6, 3.7), 0.5);
  std::ostringstream lights;
  bool first = true;
  for (double lx : {-3.0, 3.0}) {
    for (double ly : {-4.5, -1.5, 1.5, 4.5}) {
      o.box("lamp_housing", "metal", Vec3(lx - 0.7, ly - 0.2, 4.55), Vec3(lx + 0.7, ly + 0.2, 4.7),
            1.0);
      o.quad("lamp", Vec3(lx, ly, 4.545), Vec3(0.6, 0, 0), Vec3(0, -0.12, 0), 0.0);
      lights << (first ? "" : ",\n") << "    {\"position\": [" << lx << ", " << ly
             << ", 4.4], \"intensity\": 0.35, \"range_m\": 4.5}";
      first = false;
    }
  }

  vifault::write_text_file(dir / "room.mtl", mtl.str());
  vifault::write_text_file(dir / "room.obj", o.text("room.mtl"));
  vifault::write_text_file(
      dir / "scene.json",
      "{\n  \"model\": \"room.obj\",\n  \"scale\": 1.0,\n  \"up_axis\": \"z\",\n"
      "  \"ambient\": 0.42,\n  \"lights\": [\n" + lights.str() + "\n  ]\n}\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: generate_industrial_room <out_dir>\n");
    return 2;
  }
  try {
    vifault::AtomicOutputDir out(argv[1], /*force=*/true);
    build(out.path());
    out.commit();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "generate_industrial_room: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
