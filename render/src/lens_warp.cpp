#include "lens_warp.hpp"

#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "vifault/core/error.hpp"

namespace vifault::render::detail {
namespace {

// 8-bit bilinear sample as OpenCV's fixed-point remap computes it: weights (32 - fx, fx) x
// (32 - fy, fy) in units of 1/1024, rounded half up.
inline int bilinear(int p00, int p01, int p10, int p11, int fx, int fy) {
  const int r0 = p00 * (32 - fx) + p01 * fx;
  const int r1 = p10 * (32 - fx) + p11 * fx;
  return (r0 * (32 - fy) + r1 * fy + 512) >> 10;
}

// The six cube faces: z axis of face k in the camera frame, and the face's rotation.
constexpr int kFaces = 6;
Mat3 face_rotation(int k) {
  // Columns x_F, y_F, z_F (right-handed) in the camera frame.
  static const double cols[kFaces][9] = {
      {1, 0, 0, 0, 1, 0, 0, 0, 1},    // +z
      {0, 0, -1, 0, 1, 0, 1, 0, 0},   // +x
      {0, 0, 1, 0, 1, 0, -1, 0, 0},   // -x
      {1, 0, 0, 0, 0, -1, 0, 1, 0},   // +y
      {1, 0, 0, 0, 0, 1, 0, -1, 0},   // -y
      {-1, 0, 0, 0, 1, 0, 0, 0, -1},  // -z
  };
  Mat3 R;
  for (int c = 0; c < 3; ++c) R.col(c) = Vec3(cols[k][3 * c], cols[k][3 * c + 1], cols[k][3 * c + 2]);
  return R;
}

// Face of a ray: its largest component (ties to the earlier face in the order above).
int face_of(const Vec3& f) {
  const double ax = std::abs(f.x()), ay = std::abs(f.y()), az = std::abs(f.z());
  if (az >= ax && az >= ay) return f.z() >= 0 ? 0 : 5;
  if (ax >= ay) return f.x() >= 0 ? 1 : 2;
  return f.y() >= 0 ? 3 : 4;
}

// Calls fn(u2, v2, ray) for every sub-sample of the s x s grid of each pixel.
template <class Fn>
void for_each_ray(const CameraModel& model, int s, const std::string& camera, Fn&& fn) {
  for (int v2 = 0; v2 < model.height() * s; ++v2) {
    const double v = (v2 + 0.5) / s - 0.5;
    for (int u2 = 0; u2 < model.width() * s; ++u2) {
      const double u = (u2 + 0.5) / s - 0.5;
      Vec3 f;
      if (!model.ray(Vec2(u, v), f)) {
        throw InputError("render: camera '" + camera + "': pixel (" + std::to_string(u) + ", " +
                         std::to_string(v) + ") has no ray through the lens model");
      }
      fn(u2, v2, f);
    }
  }
}

}  // namespace

std::vector<ViewFace> plan_cube_faces(const CameraModel& model, double focal, int samples,
                                      const std::string& camera) {
  double lo[kFaces][2], hi[kFaces][2];
  for (int k = 0; k < kFaces; ++k) {
    lo[k][0] = lo[k][1] = 1e9;
    hi[k][0] = hi[k][1] = -1e9;
  }
  Mat3 Rt[kFaces];
  for (int k = 0; k < kFaces; ++k) Rt[k] = face_rotation(k).transpose();
  // The grids of the depth maps (s = 1) and of the warp (s = samples), each once.
  const std::vector<int> grids = samples == 1 ? std::vector<int>{1} : std::vector<int>{1, samples};
  for (const int s : grids) {
    for_each_ray(model, s, camera, [&](int, int, const Vec3& f) {
      const int k = face_of(f);
      const Vec3 q = Rt[k] * f;
      for (int a = 0; a < 2; ++a) {
        lo[k][a] = std::min(lo[k][a], q[a] / q.z());
        hi[k][a] = std::max(hi[k][a], q[a] / q.z());
      }
    });
  }
  std::vector<ViewFace> faces;
  int y0 = 0;
  for (int k = 0; k < kFaces; ++k) {
    if (hi[k][0] < lo[k][0]) continue;  // no ray on this face
    ViewFace face;
    face.R_C_F = face_rotation(k);
    face.axis = k;
    PinholeView& p = face.pin;
    p.fx = p.fy = focal;
    // One pixel of margin on each side for the bilinear neighbours, as the single pinhole has.
    p.cx = -lo[k][0] * focal + 1.0;
    p.cy = -lo[k][1] * focal + 1.0;
    p.width = static_cast<int>(std::ceil((hi[k][0] - lo[k][0]) * focal)) + 3;
    p.height = static_cast<int>(std::ceil((hi[k][1] - lo[k][1]) * focal)) + 3;
    face.y0 = y0;
    y0 += p.height;
    faces.push_back(face);
  }
  return faces;
}

void build_cube_warp_maps(const CameraModel& model, const std::vector<ViewFace>& faces, int s,
                          const std::string& camera, cv::Mat& map_x, cv::Mat& map_y) {
  const ViewFace* by_axis[kFaces] = {};
  for (const auto& face : faces) by_axis[face.axis] = &face;
  map_x.create(model.height() * s, model.width() * s, CV_32FC1);
  map_y.create(model.height() * s, model.width() * s, CV_32FC1);
  for_each_ray(model, s, camera, [&](int u2, int v2, const Vec3& f) {
    const ViewFace* face = by_axis[face_of(f)];
    if (!face) throw InputError("render: camera '" + camera + "': a ray falls on no cube face");
    const Vec3 q = face->R_C_F.transpose() * f;
    map_x.ptr<float>(v2)[u2] = static_cast<float>(face->pin.fx * q.x() / q.z() + face->pin.cx);
    map_y.ptr<float>(v2)[u2] =
        static_cast<float>(face->pin.fy * q.y() / q.z() + face->pin.cy + face->y0);
  });
}

void build_warp_maps(const CameraModel& model, const PinholeView& p, int s,
                     const std::string& camera, cv::Mat& map_x, cv::Mat& map_y) {
  const int W = model.width();
  const int H = model.height();
  map_x.create(H * s, W * s, CV_32FC1);
  map_y.create(H * s, W * s, CV_32FC1);
  for (int v2 = 0; v2 < H * s; ++v2) {
    auto* mx = map_x.ptr<float>(v2);
    auto* my = map_y.ptr<float>(v2);
    const double v = (v2 + 0.5) / s - 0.5;
    for (int u2 = 0; u2 < W * s; ++u2) {
      const double u = (u2 + 0.5) / s - 0.5;
      Vec2 m;
      if (!model.unproject(Vec2(u, v), m)) {
        throw InputError("render: camera '" + camera + "': pixel (" + std::to_string(u) + ", " +
                         std::to_string(v) + ") cannot be unprojected");
      }
      mx[u2] = static_cast<float>(p.fx * m.x() + p.cx);
      my[u2] = static_cast<float>(p.fy * m.y() + p.cy);
    }
  }
}

LensWarp::LensWarp(const cv::Mat& map_x, const cv::Mat& map_y, int s, cv::Size pinhole)
    : s_(s), out_(map_x.cols / s, map_x.rows / s), pin_(pinhole) {
  CV_Assert(s == 1 || s == 2);
  CV_Assert(map_x.type() == CV_32FC1 && map_y.type() == CV_32FC1 &&
            map_x.size() == map_y.size() && map_x.cols == out_.width * s &&
            map_x.rows == out_.height * s);
  // OpenCV's own quantization of the maps (round to 1/32 px), so positions match bit for bit.
  cv::Mat xy, frac;
  cv::convertMaps(map_x, map_y, xy, frac, CV_16SC2, false);
  const int n = s * s;
  px_.assign(static_cast<std::size_t>(out_.area()), Pixel{});
  for (int v = 0; v < out_.height; ++v) {
    for (int u = 0; u < out_.width; ++u) {
      BorderSample smp[4];
      bool inside = true;
      for (int k = 0; k < n; ++k) {
        const int i = k % s, j = k / s;
        const short* p = xy.ptr<short>(s * v + j) + 2 * (s * u + i);
        const std::uint16_t a = frac.ptr<std::uint16_t>(s * v + j)[s * u + i];
        smp[k] = {p[0], p[1], static_cast<std::uint8_t>(a & 31), static_cast<std::uint8_t>(a >> 5)};
        inside = inside && smp[k].x >= 0 && smp[k].y >= 0 && smp[k].x < pin_.width - 1 &&
                 smp[k].y < pin_.height - 1;
      }
      Pixel& px = px_[static_cast<std::size_t>(v) * out_.width + u];
      const std::int64_t base = static_cast<std::int64_t>(smp[0].y) * pin_.width + smp[0].x;
      for (int k = 1; k < n && inside; ++k) {
        const std::int64_t r = static_cast<std::int64_t>(smp[k].y) * pin_.width + smp[k].x - base;
        inside = r >= std::numeric_limits<std::int16_t>::min() &&
                 r <= std::numeric_limits<std::int16_t>::max();
        if (inside) px.rel[k - 1] = static_cast<std::int16_t>(r);
      }
      if (inside) {
        px.base = static_cast<std::int32_t>(base);
        for (int k = 0; k < n; ++k) {
          px.fx[k] = smp[k].fx;
          px.fy[k] = smp[k].fy;
        }
      } else {
        px = Pixel{};  // computed (harmlessly) at offset 0, then replaced from border_
        border_index_.push_back(v * out_.width + u);
        border_.insert(border_.end(), smp, smp + n);
      }
    }
  }
}

cv::Mat LensWarp::apply(const cv::Mat& pinhole_8u) const {
  CV_Assert(pinhole_8u.type() == CV_8UC1 && pinhole_8u.size() == pin_);
  const cv::Mat in = pinhole_8u.isContinuous() ? pinhole_8u : pinhole_8u.clone();
  const std::uint8_t* img = in.ptr<std::uint8_t>();
  const int w = pin_.width;
  cv::Mat out(out_, CV_8UC1);
  std::uint8_t* o = out.ptr<std::uint8_t>();
  const Pixel* px = px_.data();
  const std::size_t n = px_.size();
  auto at = [&](const std::uint8_t* q, int fx, int fy) {
    return bilinear(q[0], q[1], q[w], q[w + 1], fx, fy);
  };
  if (s_ == 1) {
    for (std::size_t i = 0; i < n; ++i) {
      o[i] = static_cast<std::uint8_t>(at(img + px[i].base, px[i].fx[0], px[i].fy[0]));
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) {
      const Pixel& e = px[i];
      const std::uint8_t* q = img + e.base;
      const int sum = at(q, e.fx[0], e.fy[0]) + at(q + e.rel[0], e.fx[1], e.fy[1]) +
                      at(q + e.rel[1], e.fx[2], e.fy[2]) + at(q + e.rel[2], e.fx[3], e.fy[3]);
      o[i] = static_cast<std::uint8_t>((sum + 2) >> 2);
    }
  }
  const int ns = s_ * s_;
  auto pix = [&](int x, int y) -> int {
    return x >= 0 && y >= 0 && x < pin_.width && y < pin_.height ? img[y * w + x] : 0;
  };
  for (std::size_t b = 0; b < border_index_.size(); ++b) {
    int sum = 0;
    for (int k = 0; k < ns; ++k) {
      const BorderSample& t = border_[b * ns + k];
      sum += bilinear(pix(t.x, t.y), pix(t.x + 1, t.y), pix(t.x, t.y + 1), pix(t.x + 1, t.y + 1),
                      t.fx, t.fy);
    }
    o[border_index_[b]] = static_cast<std::uint8_t>(ns == 1 ? sum : (sum + 2) >> 2);
  }
  return out;
}

}  // namespace vifault::render::detail
