// Frontend tests on synthetic images with exact correspondences: a scene of textured planar
// rectangles rendered through core's camera model (EuRoC rig, with distortion) by cv::remap.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "vifault/core/camera.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/vio/frontend.hpp"

using namespace vifault;

namespace {

/// A textured rectangle: points P = T_W_P * (x, y, 0), |x|, |y| <= half_m.
struct Rect3 {
  Pose T_W_P;
  double half_m = 1.0;
  cv::Mat tex;  ///< CV_8UC1, square
};

cv::Mat make_texture(int S, std::uint64_t seed) {
  Rng rng(seed);
  cv::Mat low(S / 16, S / 16, CV_8UC1);
  for (int r = 0; r < low.rows; ++r)
    for (int c = 0; c < low.cols; ++c) low.at<std::uint8_t>(r, c) = std::uint8_t(rng.uniform_int(256));
  cv::Mat tex;
  cv::resize(low, tex, cv::Size(S, S), 0, 0, cv::INTER_CUBIC);
  // Sharp-cornered rectangles for corner detectors.
  for (int i = 0; i < S / 4; ++i) {
    const int x = int(rng.uniform_int(S)), y = int(rng.uniform_int(S));
    const int w = 6 + int(rng.uniform_int(S / 24)), h = 6 + int(rng.uniform_int(S / 24));
    cv::rectangle(tex, cv::Rect(x, y, w, h), cv::Scalar(double(rng.uniform_int(256))),
                  cv::FILLED);
  }
  cv::GaussianBlur(tex, tex, cv::Size(0, 0), 1.0);
  return tex;
}

/// Nearest hit of a camera ray (origin o_W, direction d_W) with the scene; returns the
/// rectangle index and texel, or -1.
int hit(const std::vector<Rect3>& scene, const Vec3& o_W, const Vec3& d_W, Vec3* p_W,
        cv::Point2f* texel) {
  int best = -1;
  double best_t = 1e30;
  for (int i = 0; i < int(scene.size()); ++i) {
    const Rect3& s = scene[i];
    const Mat3 R_P_W = s.T_W_P.R().transpose();
    const Vec3 o = R_P_W * (o_W - s.T_W_P.p), d = R_P_W * d_W;
    if (std::abs(d.z()) < 1e-12) continue;
    const double t = -o.z() / d.z();
    if (t <= 1e-6 || t >= best_t) continue;
    const Vec3 x = o + t * d;
    if (std::abs(x.x()) > s.half_m || std::abs(x.y()) > s.half_m) continue;
    best = i;
    best_t = t;
    if (texel) {
      const double S = s.tex.cols;
      *texel = cv::Point2f(float((x.x() + s.half_m) / (2 * s.half_m) * S - 0.5),
                           float((x.y() + s.half_m) / (2 * s.half_m) * S - 0.5));
    }
  }
  if (best >= 0 && p_W) *p_W = o_W + best_t * d_W;
  return best;
}

/// Renders the scene through `cam` at T_W_C (each pixel samples its ray's nearest hit).
cv::Mat render(const CameraModel& cam, const Pose& T_W_C, const std::vector<Rect3>& scene) {
  const int W = cam.width(), H = cam.height();
  std::vector<cv::Mat> mx(scene.size()), my(scene.size());
  for (std::size_t i = 0; i < scene.size(); ++i) {
    mx[i] = cv::Mat(H, W, CV_32FC1, cv::Scalar(-10.f));
    my[i] = cv::Mat(H, W, CV_32FC1, cv::Scalar(-10.f));
  }
  cv::Mat owner(H, W, CV_32SC1, cv::Scalar(-1));
  const Mat3 R = T_W_C.R();
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      Vec2 m;
      if (!cam.unproject(Vec2(u, v), m)) continue;
      cv::Point2f tx;
      const int k = hit(scene, T_W_C.p, R * Vec3(m.x(), m.y(), 1.0), nullptr, &tx);
      if (k < 0) continue;
      owner.at<int>(v, u) = k;
      mx[k].at<float>(v, u) = tx.x;
      my[k].at<float>(v, u) = tx.y;
    }
  cv::Mat out(H, W, CV_8UC1, cv::Scalar(0));
  for (std::size_t i = 0; i < scene.size(); ++i) {
    cv::Mat img;
    cv::remap(scene[i].tex, img, mx[i], my[i], cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    img.copyTo(out, owner == int(i));
  }
  return out;
}

/// Where pixel uv of camera a (at T_W_Ca) appears in camera b (at T_W_Cb); empty if the point
/// is not on the scene or is occluded in b.
std::optional<Vec2> correspond(const std::vector<Rect3>& scene, const CameraModel& a,
                               const Pose& T_W_Ca, const CameraModel& b, const Pose& T_W_Cb,
                               const Vec2& uv) {
  Vec2 m;
  if (!a.unproject(uv, m)) return {};
  Vec3 p_W;
  if (hit(scene, T_W_Ca.p, T_W_Ca.R() * Vec3(m.x(), m.y(), 1.0), &p_W, nullptr) < 0) return {};
  const Vec3 p_Cb = T_W_Cb.inverse() * p_W;
  Vec2 uv_b;
  if (!b.project(p_Cb, uv_b) || !b.in_image(uv_b)) return {};
  // Occlusion: the ray of b must hit the same point.
  Vec3 q_W;
  if (hit(scene, T_W_Cb.p, p_W - T_W_Cb.p, &q_W, nullptr) < 0 || (q_W - p_W).norm() > 1e-6)
    return {};
  return uv_b;
}

/// True if pixel uv of `cam` is within r px of a depth discontinuity (an occluding edge),
/// where a patch tracker locks onto a T-junction that no single 3D point explains.
bool near_edge(const std::vector<Rect3>& scene, const CameraModel& cam, const Pose& T_W_C,
               const Vec2& uv, double r) {
  auto owner = [&](const Vec2& p) {
    Vec2 m;
    if (!cam.unproject(p, m)) return -2;
    return hit(scene, T_W_C.p, T_W_C.R() * Vec3(m.x(), m.y(), 1.0), nullptr, nullptr);
  };
  const int o = owner(uv);
  for (int a = 0; a < 8; ++a) {
    const double t = a * M_PI / 4;
    if (owner(uv + r * Vec2(std::cos(t), std::sin(t))) != o) return true;
  }
  return false;
}

/// A room corner: back wall at z = 3 m, a floor, and a box face at 1.6 m (parallax).
std::vector<Rect3> make_scene() {
  std::vector<Rect3> s;
  s.push_back({Pose(Quat::Identity(), Vec3(0, 0, 3.0)), 3.0, make_texture(1536, 1)});
  s.push_back({Pose(Mat3(Eigen::AngleAxisd(-M_PI / 2 + 0.1, Vec3::UnitX())), Vec3(0, 1.2, 1.5)),
               3.0, make_texture(1536, 2)});
  s.push_back({Pose(Mat3(Eigen::AngleAxisd(0.3, Vec3::UnitY())), Vec3(-0.5, -0.3, 1.6)), 0.35,
               make_texture(512, 3)});
  return s;
}

struct Rig {
  CameraCalib c0 = euroc_cam0(), c1 = euroc_cam1();
  Pose T_C0_C1 = c0.T_B_C.inverse() * c1.T_B_C;
};

/// Left camera pose at frame k of a smooth sideways/forward motion with a slow yaw.
Pose pose_at(int k) {
  const double a = 0.006 * k;  // [rad] about the camera's y axis
  return Pose(Mat3(Eigen::AngleAxisd(a, Vec3::UnitY())), Vec3(0.015 * k, 0.004 * k, 0.01 * k));
}

struct Sequence {
  std::vector<Pose> T_W_C0;
  std::vector<StereoFrame> frames;
};

const Sequence& sequence() {
  static const Sequence seq = [] {
    Sequence s;
    const Rig rig;
    const auto scene = make_scene();
    for (int k = 0; k < 8; ++k) {
      StereoFrame f;
      f.t_ns = 50'000'000LL * k;
      f.index = k;
      s.T_W_C0.push_back(pose_at(k));
      f.left = render(rig.c0.model, s.T_W_C0.back(), scene);
      f.right = render(rig.c1.model, s.T_W_C0.back() * rig.T_C0_C1, scene);
      s.frames.push_back(f);
    }
    return s;
  }();
  return seq;
}

const std::vector<Rect3>& scene() {
  static const std::vector<Rect3> s = make_scene();
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return 1e9;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

std::map<std::uint64_t, Vec2> cam_obs(const FrameObservations& o, int cam) {
  std::map<std::uint64_t, Vec2> m;
  for (const auto& f : o.obs)
    if (f.cam == cam) m[f.id] = f.uv;
  return m;
}

}  // namespace

TEST_CASE("frontend: frame-to-frame and stereo accuracy against exact correspondences") {
  const Rig rig;
  const Sequence& seq = sequence();
  vio::StereoTracker tr(vio::FrontendConfig{}, rig.c0, rig.c1);
  std::vector<double> step_err, stereo_err, drift_err, edge_err;
  int step_outliers = 0, stereo_outliers = 0, step_unknown = 0;
  std::map<std::uint64_t, std::pair<int, Vec2>> first;  // id -> (frame, uv) first seen
  std::map<std::uint64_t, Vec2> prev;
  for (int k = 0; k < int(seq.frames.size()); ++k) {
    const FrameObservations o = tr.track(seq.frames[k]);
    const auto& st = tr.stats();
    REQUIRE(o.has_left);
    CHECK(st.features >= 150);  // textured everywhere: close to the 200 target
    const auto left = cam_obs(o, 0), right = cam_obs(o, 1);
    const Pose T_W_C1 = seq.T_W_C0[k] * rig.T_C0_C1;
    for (const auto& [id, uv1] : right) {
      REQUIRE(left.count(id));
      const auto t = correspond(scene(), rig.c0.model, seq.T_W_C0[k], rig.c1.model, T_W_C1,
                                left.at(id));
      if (!t) continue;
      const double e = (uv1 - *t).norm();
      stereo_err.push_back(e);
      stereo_outliers += e > 1.0;
    }
    for (const auto& [id, uv] : left) {
      if (!first.count(id)) first[id] = {k, uv};
      if (k == 0 || !prev.count(id)) continue;
      const auto t = correspond(scene(), rig.c0.model, seq.T_W_C0[k - 1], rig.c0.model,
                                seq.T_W_C0[k], prev.at(id));
      if (!t) {
        ++step_unknown;
        continue;
      }
      const double e = (uv - *t).norm();
      if (near_edge(scene(), rig.c0.model, seq.T_W_C0[k - 1], prev.at(id), 4.0)) {
        edge_err.push_back(e);
        continue;
      }
      step_err.push_back(e);
      step_outliers += e > 1.0;
      if (k == int(seq.frames.size()) - 1 && first[id].first == 0) {
        const auto t0 = correspond(scene(), rig.c0.model, seq.T_W_C0[0], rig.c0.model,
                                   seq.T_W_C0[k], first[id].second);
        if (t0) drift_err.push_back((uv - *t0).norm());
      }
    }
    prev = left;
  }
  const double step_med = median(step_err), stereo_med = median(stereo_err);
  MESSAGE("frame-to-frame: " << step_err.size() << " tracks, median " << step_med
                             << " px, outliers (>1 px) " << step_outliers << ", occluded "
                             << step_unknown);
  const auto edge_out = std::count_if(edge_err.begin(), edge_err.end(), [](double e) { return e > 1.0; });
  MESSAGE("frame-to-frame at occluding edges (within 4 px): " << edge_err.size() << " tracks, "
                                                              << edge_out << " beyond 1 px");
  MESSAGE("stereo: " << stereo_err.size() << " matches, median " << stereo_med
                     << " px, outliers (>1 px) " << stereo_outliers);
  MESSAGE("drift over 7 frames: " << drift_err.size() << " tracks, median " << median(drift_err)
                                  << " px");
  REQUIRE(step_err.size() > 800);
  REQUIRE(stereo_err.size() > 800);
  CHECK(step_med <= 0.3);
  CHECK(stereo_med <= 0.3);
  // Gross failures are rare once KLT, RANSAC and the stereo checks have filtered them.
  CHECK(double(step_outliers) / double(step_err.size()) <= 0.03);
  CHECK(double(stereo_outliers) / double(stereo_err.size()) <= 0.03);
  // A track drifts like a random walk of the per-step error: 7 steps of ~0.1 px.
  CHECK(drift_err.size() > 100);
  CHECK(median(drift_err) <= 0.5);
}

TEST_CASE("frontend: a stereo match that the right image contradicts is rejected by its residual") {
  // The right image of frame 0 with its left half brightened by 60 grey levels: KLT still
  // aligns the edges there, but its windows differ by about 60, far above pixel noise.
  const Rig rig;
  StereoFrame f = sequence().frames[0];
  f.right = f.right.clone();
  cv::Mat half = f.right(cv::Rect(0, 0, f.right.cols / 2, f.right.rows));
  half += cv::Scalar(60);
  auto matched = [&](double max_residual) {
    vio::FrontendConfig c;
    c.stereo_max_residual_dn = max_residual;
    vio::StereoTracker tr(c, rig.c0, rig.c1);
    int in_half = 0, elsewhere = 0;
    for (const auto& [id, uv] : cam_obs(tr.track(f), 1))
      ++(uv.x() < f.right.cols / 2 - 10 ? in_half : elsewhere);
    return std::pair{in_half, elsewhere};
  };
  const auto [off_half, off_rest] = matched(0.0);
  const auto [on_half, on_rest] = matched(20.0);
  MESSAGE("right matches in the brightened half / elsewhere: residual check off " << off_half << " / "
          << off_rest << ", on " << on_half << " / " << on_rest);
  CHECK(off_half >= 20);  // the control: without the check KLT matches there
  CHECK(on_half <= off_half / 10);
  CHECK(on_rest >= off_rest * 9 / 10);  // the untouched half keeps its matches
}

TEST_CASE("frontend: ids are unique, monotonic and stable along tracks") {
  const Rig rig;
  const Sequence& seq = sequence();
  vio::StereoTracker tr(vio::FrontendConfig{}, rig.c0, rig.c1);
  std::uint64_t max_id = 0;
  std::map<std::uint64_t, Vec2> prev;
  std::vector<std::uint64_t> first_ids;
  for (int k = 0; k < int(seq.frames.size()); ++k) {
    const FrameObservations o = tr.track(seq.frames[k]);
    const auto left = cam_obs(o, 0);
    CHECK(int(left.size()) == tr.stats().features);  // one left obs per id
    std::uint64_t frame_max = 0;
    for (const auto& [id, uv] : left) {
      CHECK(id >= 1);
      if (!prev.count(id)) CHECK(id > max_id);  // a new track gets a fresh id
      if (prev.count(id)) CHECK((uv - prev.at(id)).norm() < 20.0);  // motion is ~5-10 px/frame
      frame_max = std::max(frame_max, id);
    }
    CHECK(tr.stats().new_features + tr.stats().tracked == tr.stats().features);
    if (k == 0)
      for (const auto& kv : left) first_ids.push_back(kv.first);
    max_id = std::max(max_id, frame_max);
    prev = left;
  }
  int survived = 0;
  for (auto id : first_ids) survived += prev.count(id) ? 1 : 0;
  MESSAGE("tracks of frame 0 alive at frame 7: " << survived << " of " << first_ids.size());
  // The view shifts by ~10% over the sequence: most tracks must survive.
  CHECK(survived >= int(0.6 * first_ids.size()));
}

TEST_CASE("frontend: RANSAC removes a planted independently moving patch") {
  const Rig rig;
  const Sequence& seq = sequence();
  // Frame 1 with a 140x140 region moved by an extra (-3, 7) px: its tracks are outliers to the
  // rigid motion of the scene. The shift is nearly perpendicular to the region's epipolar
  // lines (the epipole of the motion lies to the right of the image, near row 430): an error
  // along its epipolar line no two-view test can see.
  StereoFrame f1 = seq.frames[1];
  f1.left = seq.frames[1].left.clone();
  const cv::Rect region(420, 160, 140, 140);
  seq.frames[1].left(region - cv::Point(-3, 7)).copyTo(f1.left(region));
  auto run = [&](bool ransac, int* planted, int* planted_kept, int* bad_kept) {
    vio::FrontendConfig c;
    c.ransac = ransac;
    c.stereo = false;
    vio::StereoTracker tr(c, rig.c0, rig.c1);
    const auto o0 = cam_obs(tr.track(seq.frames[0]), 0);
    const auto o1 = cam_obs(tr.track(f1), 0);
    *planted = *planted_kept = *bad_kept = 0;
    for (const auto& [id, uv0] : o0) {
      const auto t = correspond(scene(), rig.c0.model, seq.T_W_C0[0], rig.c0.model,
                                seq.T_W_C0[1], uv0);
      if (!t) continue;
      const cv::Rect inner(region.x + 12, region.y + 12, region.width - 24, region.height - 24);
      const bool in_patch = inner.contains(cv::Point(int(t->x() - 3), int(t->y() + 7)));
      if (in_patch) ++*planted;
      if (!o1.count(id)) continue;
      const double e = (o1.at(id) - *t).norm();
      if (in_patch) *planted_kept += e > 3.0;
      if (!in_patch) *bad_kept += e > 3.0;
    }
    return tr.stats().ransac_rejected;
  };
  int planted, kept, bad;
  run(false, &planted, &kept, &bad);
  MESSAGE("without RANSAC: " << planted << " planted outliers, " << kept << " kept");
  REQUIRE(planted >= 5);
  CHECK(kept >= planted * 8 / 10);  // KLT follows the patch, so the test can fail
  const int rejected = run(true, &planted, &kept, &bad);
  MESSAGE("with RANSAC: rejected " << rejected << ", planted kept " << kept << " of "
                                   << planted);
  CHECK(kept <= planted / 10);
  CHECK(rejected <= planted + 10);  // and it does not throw away the inliers
}

TEST_CASE("frontend: a gyro rotation prior tracks a fast head turn") {
  const Rig rig;
  const auto& sc = scene();
  // Pure rotation of 12 deg about the camera's y axis between two frames (~100 px).
  const Pose T0 = pose_at(0);
  const Mat3 R_C0_C1 = Mat3(Eigen::AngleAxisd(12.0 * M_PI / 180.0, Vec3::UnitY()));
  const Pose T1(T0.R() * R_C0_C1, T0.p);
  StereoFrame f0, f1;
  f0.t_ns = 0;
  f1.t_ns = 50'000'000;
  f1.index = 1;
  f0.left = render(rig.c0.model, T0, sc);
  f1.left = render(rig.c0.model, T1, sc);
  auto run = [&](bool prior) {
    vio::FrontendConfig c;
    c.stereo = false;
    vio::StereoTracker tr(c, rig.c0, rig.c1);
    const auto o0 = cam_obs(tr.track(f0), 0);
    const Mat3 R_C1k_C0r = R_C0_C1.transpose();  // maps reference-frame vectors into frame 1
    const auto o1 = cam_obs(tr.track(f1, prior ? std::optional<Mat3>(R_C1k_C0r) : std::nullopt), 0);
    int good = 0, checkable = 0;
    std::vector<double> err;
    for (const auto& [id, uv0] : o0) {
      const auto t = correspond(sc, rig.c0.model, T0, rig.c0.model, T1, uv0);
      if (!t) continue;
      ++checkable;
      if (!o1.count(id)) continue;
      const double e = (o1.at(id) - *t).norm();
      err.push_back(e);
      good += e < 1.0;
    }
 const std::string what = prior ? "with" : "without";
    MESSAGE(what << " prior: " << good << " of " << checkable
                                         << " good, median " << median(err) << " px");
    if (prior) CHECK(median(err) <= 0.3);
    return std::pair<int, int>(good, checkable);
  };
  const auto [good_np, n_np] = run(false);
  const auto [good_p, n_p] = run(true);
  REQUIRE(n_p > 50);
  CHECK(good_p >= int(0.8 * n_p));
  CHECK(good_p > good_np);
}

TEST_CASE("frontend: missing, black, saturated, noisy, frozen and occluded frames") {
  const Rig rig;
  const Sequence& seq = sequence();
  vio::StereoTracker tr(vio::FrontendConfig{}, rig.c0, rig.c1);
  const cv::Mat black(480, 752, CV_8UC1, cv::Scalar(0));
  const cv::Mat white(480, 752, CV_8UC1, cv::Scalar(255));

  auto frame = [&](int k, const cv::Mat& l, const cv::Mat& r) {
    StereoFrame f = seq.frames[k];
    f.left = l;
    f.right = r;
    return f;
  };
  // 0: good.
  auto o = tr.track(seq.frames[0]);
  const int n0 = tr.stats().features;
  REQUIRE(n0 >= 150);
  CHECK(tr.reference_t_ns() == seq.frames[0].t_ns);

  // 1: left missing -> no observations, reference kept.
  o = tr.track(frame(1, cv::Mat(), seq.frames[1].right));
  CHECK_FALSE(o.has_left);
  CHECK(o.has_right);
  CHECK(o.obs.empty());
  CHECK(tr.stats().missing[0]);
  CHECK(tr.reference_t_ns() == seq.frames[0].t_ns);

  // 2: good again, tracked against frame 0: the tracks resume.
  o = tr.track(seq.frames[2]);
  CHECK(o.has_left);
  CHECK(tr.stats().tracked >= int(0.8 * n0));

  // 3: black left (treated as missing by default) and black right.
  o = tr.track(frame(3, black, black));
  CHECK(tr.stats().black[0]);
  CHECK(tr.stats().black[1]);
  CHECK(tr.stats().mean_intensity[0] == 0.0);
  CHECK_FALSE(o.has_left);
  CHECK(o.obs.empty());

  // 4: right missing -> left-only observations.
  o = tr.track(frame(4, seq.frames[4].left, cv::Mat()));
  CHECK(o.has_left);
  CHECK_FALSE(o.has_right);
  CHECK(tr.stats().missing[1]);
  CHECK(tr.stats().tracked >= int(0.7 * n0));
  for (const auto& f : o.obs) CHECK(f.cam == 0);
  CHECK(tr.stats().stereo_matched == 0);

  // 5: frozen: identical to frame 4 (left) -> flagged and, by default, skipped.
  o = tr.track(frame(5, seq.frames[4].left, seq.frames[5].right));
  CHECK(tr.stats().frozen[0]);
  CHECK_FALSE(tr.stats().frozen[1]);
  CHECK_FALSE(o.has_left);

  // 6: saturated: all white -> blank (uniform), not black, skipped by default.
  o = tr.track(frame(6, white, white));
  CHECK(tr.stats().saturated_fraction[0] == 1.0);
  CHECK(tr.stats().mean_intensity[0] == 255.0);
  CHECK_FALSE(tr.stats().black[0]);
  CHECK(tr.stats().blank[0]);
  CHECK_FALSE(o.has_left);
  CHECK(tr.reference_t_ns() == seq.frames[4].t_ns);

  // 7: good again: tracked against frame 4, three frames back.
  o = tr.track(seq.frames[7]);
  CHECK(tr.stats().tracked >= int(0.6 * n0));
  CHECK(tr.stats().stereo_matched >= 100);

  // Noise (sigma 40 grey levels) and an occluder covering the left half: fewer features.
  Rng rng(9);
  cv::Mat noisy = seq.frames[7].left.clone();
  for (int r = 0; r < noisy.rows; ++r)
    for (int c = 0; c < noisy.cols; ++c) {
      const double v = noisy.at<std::uint8_t>(r, c) + rng.gaussian(0.0, 40.0);
      noisy.at<std::uint8_t>(r, c) = cv::saturate_cast<std::uint8_t>(v);
    }
  o = tr.track(frame(7, noisy, seq.frames[7].right));
  CHECK(o.has_left);
  CHECK(tr.stats().features <= 200);
  cv::Mat occl = seq.frames[7].left.clone();
  occl(cv::Rect(0, 0, 376, 480)).setTo(30);
  o = tr.track(frame(7, occl, seq.frames[7].right));
  CHECK(o.has_left);
  int right_half = 0;
  for (const auto& f : o.obs) right_half += (f.cam == 0 && f.uv.x() >= 376) ? 1 : 0;
  CHECK(right_half >= 60);
  CHECK(tr.stats().features <= 200);
}

TEST_CASE("frontend: image statistics: pixel noise, sharpness and smooth cells") {
  const Rig rig;
  const Sequence& seq = sequence();
  Rng rng(11);
  auto with_noise = [&](const cv::Mat& in, double sigma) {
    cv::Mat out = in.clone();
    for (int r = 0; r < out.rows; ++r)
      for (int c = 0; c < out.cols; ++c)
        out.at<std::uint8_t>(r, c) =
            cv::saturate_cast<std::uint8_t>(out.at<std::uint8_t>(r, c) + rng.gaussian(0.0, sigma));
    return out;
  };
  const cv::Mat right = with_noise(seq.frames[3].right, 3.0);
  auto stats_of = [&](const cv::Mat& left) {
    vio::StereoTracker tr(vio::FrontendConfig{}, rig.c0, rig.c1);
    StereoFrame f = seq.frames[3];
    f.left = left;
    f.right = right;
    tr.track(f);
    return tr.stats();
  };
  // A camera's own noise (3 grey levels), ten grey levels of added noise, a Gaussian blur of
  // 2 px, and an opaque disc over 30 % of the image (a hand).
  const cv::Mat clean = with_noise(seq.frames[3].left, 3.0);
  const cv::Mat noisy = with_noise(seq.frames[3].left, 10.0);
  cv::Mat blurred;
  cv::GaussianBlur(clean, blurred, cv::Size(0, 0), 2.0);
  cv::Mat covered = clean.clone();
  cv::circle(covered, cv::Point(376, 240), 186, cv::Scalar(20), cv::FILLED);
  const auto c = stats_of(clean), n = stats_of(noisy), b = stats_of(blurred),
             o = stats_of(covered);
  CHECK(o.smooth_cells[1] == 0.0);  // the right image, noisy as the clean left
  CAPTURE(c.noise_dn[0]);
  CAPTURE(n.noise_dn[0]);
  CAPTURE(c.sharpness[0]);
  CAPTURE(b.sharpness[0]);
  CAPTURE(o.smooth_cells[0]);
  // The texture adds a little to the median response: within 25 % of the noise added.
  CHECK(c.noise_dn[0] == doctest::Approx(3.0).epsilon(0.25));
  CHECK(n.noise_dn[0] == doctest::Approx(10.0).epsilon(0.25));
  CHECK(b.sharpness[0] < 0.7 * c.sharpness[0]);
  CHECK(n.sharpness[0] > c.sharpness[0]);  // noise is no blur
  CHECK(c.smooth_cells[0] == 0.0);
  CHECK(n.smooth_cells[0] == 0.0);
  // Blur everywhere leaves the cells alike, a few flat ones smooth (the monitor names the frame
  // by its lost sharpness); a covering makes many.
  CHECK(b.smooth_cells[0] < 0.1 * o.smooth_cells[0]);
  CHECK(o.smooth_cells[0] > 0.1);
  CHECK(o.smooth_cells[0] < 0.35);
}

TEST_CASE("frontend: blank frames used for tracking lose the tracks without a crash") {
  const Rig rig;
  const Sequence& seq = sequence();
  vio::FrontendConfig c;
  c.blank_as_missing = false;
  c.frozen_as_missing = false;
  vio::StereoTracker tr(c, rig.c0, rig.c1);
  tr.track(seq.frames[0]);
  const int n0 = tr.stats().features;
  StereoFrame f = seq.frames[1];
  f.left = cv::Mat(480, 752, CV_8UC1, cv::Scalar(255));
  f.right = cv::Mat(480, 752, CV_8UC1, cv::Scalar(0));
  auto o = tr.track(f);
  CHECK(o.has_left);
  CHECK(tr.stats().blank[0]);
  CHECK(tr.stats().black[1]);
  MESSAGE("white frame: tracked " << tr.stats().tracked << " lost " << tr.stats().lost
                                  << " ransac " << tr.stats().ransac_rejected << " of " << n0);
  CHECK(tr.stats().new_features == 0);  // nothing to detect on a uniform image
  CHECK(tr.stats().stereo_matched == 0);
  // A frozen frame used for tracking: zero motion, all tracks kept.
  tr.track(seq.frames[2]);
  const int n2 = tr.stats().features;
  o = tr.track(seq.frames[2]);
  CHECK(tr.stats().frozen[0]);
  CHECK(tr.stats().tracked == n2);
}

TEST_CASE("frontend: wrong image type or size is an input error") {
  const Rig rig;
  vio::StereoTracker tr(vio::FrontendConfig{}, rig.c0, rig.c1);
  StereoFrame f;
  f.left = cv::Mat(100, 100, CV_8UC1, cv::Scalar(0));
  CHECK_THROWS_AS(tr.track(f), InputError);
  f.left = cv::Mat(480, 752, CV_8UC3, cv::Scalar(0));
  CHECK_THROWS_AS(tr.track(f), InputError);
}

TEST_CASE("frontend: deterministic, whatever OpenCV's thread count") {
  const Rig rig;
  const Sequence& seq = sequence();
  auto run = [&](int threads) {
    const int old = cv::getNumThreads();
    cv::setNumThreads(threads);
    vio::FrontendConfig c;
    c.klt_fb_check_px = 0.5;
    vio::StereoTracker tr(c, rig.c0, rig.c1);
    std::vector<FeatureObservation> all;
    for (const auto& f : seq.frames) {
      const auto o = tr.track(f);
      all.insert(all.end(), o.obs.begin(), o.obs.end());
    }
    cv::setNumThreads(old);
    return all;
  };
  const auto a = run(0), b = run(0), c = run(4);
  REQUIRE(a.size() > 1000);
  REQUIRE(a.size() == b.size());
  REQUIRE(a.size() == c.size());
  bool same = true;
  for (std::size_t i = 0; i < a.size(); ++i) {
    same = same && a[i].id == b[i].id && a[i].cam == b[i].cam && a[i].uv == b[i].uv;
    same = same && a[i].id == c[i].id && a[i].cam == c[i].cam && a[i].uv == c[i].uv;
  }
  CHECK(same);
}
