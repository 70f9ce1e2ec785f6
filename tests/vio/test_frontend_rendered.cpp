// The image frontend on frames of the default industrial room rendered by the OSMesa renderer
// (MSAA, shot and read noise on), scored against ground-truth correspondences from the
// renderer's depth maps: frame to frame and left to right.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "vifault/render/stereo_renderer.hpp"
#include "vifault/vio/frontend.hpp"

using namespace vifault;

namespace {

/// Body pose looking along `yaw` (about world z) from p, level; EuRoC bodies hold the optical
/// axis along body z and image "up" along body x.
Pose body_pose(const Vec3& p, double yaw) {
  const Vec3 fwd(std::cos(yaw), std::sin(yaw), 0.0);
  Mat3 R;
  R.col(0) = Vec3::UnitZ();
  R.col(2) = fwd;
  R.col(1) = fwd.cross(Vec3::UnitZ());
  return Pose(R, p);
}

/// Point of camera `model`'s pixel uv at the depth map's z (nearest pixel); false without a
/// surface or at a depth edge (3 x 3 neighbourhood spanning more than 3 % of z).
bool backproject(const CameraModel& model, const cv::Mat& depth_mm, const Vec2& uv, Vec3& p_C,
                 bool& edge) {
  const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
  if (u < 1 || v < 1 || u >= depth_mm.cols - 1 || v >= depth_mm.rows - 1) return false;
  const double z = depth_mm.at<std::uint16_t>(v, u) * 1e-3;
  if (z <= 0.0) return false;
  double lo = z, hi = z;
  for (int dv = -1; dv <= 1; ++dv)
    for (int du = -1; du <= 1; ++du) {
      const double zz = depth_mm.at<std::uint16_t>(v + dv, u + du) * 1e-3;
      lo = std::min(lo, zz);
      hi = std::max(hi, zz);
    }
  edge = hi - lo > 0.03 * z;
  Vec3 f;
  if (!model.bearing(uv, f) || f.z() <= 0.0) return false;
  p_C = f * (z / f.z());
  return true;
}

double median(std::vector<double> v) {
  if (v.empty()) return 1e9;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST_CASE("slow: frontend on rendered room frames: sub-pixel against depth-map correspondences") {
  render::RenderConfig cfg;  // defaults: industrial room, MSAA 4, noise on
  cfg.depth = true;
  const CameraCalib c0 = euroc_cam0(), c1 = euroc_cam1();
  render::StereoRenderer r(cfg, c0, c1);
  std::vector<Pose> poses;
  std::vector<render::StereoImages> frames;
  for (int k = 0; k < 10; ++k) {
    // Walking 2 cm per frame along the hall while turning 0.6 degrees per frame (1.2 m/s walk
    // speed would be 6 cm: the slow end of a head motion at 20 Hz).
    poses.push_back(body_pose(Vec3(-1.0 + 0.02 * k, -1.5, 1.5), 1.2 + 0.0105 * k));
    frames.push_back(r.render(poses.back(), 50'000'000LL * k, static_cast<std::uint64_t>(k + 1)));
  }
  // Without a rotation prior (every pyramid level) and with the true one, as a run passes the
  // integrated gyro (klt_prior_levels).
  for (const bool with_prior : {false, true}) {
    CAPTURE(with_prior);
    vio::StereoTracker tracker(vio::FrontendConfig{}, c0, c1);
    std::vector<double> step, stereo;
    int step_edge = 0, step_out = 0, stereo_out = 0, step_none = 0;
    std::map<std::uint64_t, Vec2> prev_left;
    for (int k = 0; k < 10; ++k) {
      const Pose& T_W_B = poses[static_cast<std::size_t>(k)];
      const auto& img = frames[static_cast<std::size_t>(k)];
      StereoFrame f;
      f.t_ns = 50'000'000LL * k;
      f.index = k;
      f.left = img.left;
      f.right = img.right;
      std::optional<Mat3> prior;
      if (with_prior && k > 0)
        prior = vio::camera_rotation_from_body(
            T_W_B.R().transpose() * poses[static_cast<std::size_t>(k - 1)].R(), c0.T_B_C);
      const FrameObservations o = tracker.track(f, prior);
      std::map<std::uint64_t, Vec2> left, right;
      for (const auto& ob : o.obs) (ob.cam == 0 ? left : right)[ob.id] = ob.uv;
      const Pose T_W_C0 = T_W_B * c0.T_B_C, T_W_C1 = T_W_B * c1.T_B_C;
      // Left to right in this frame.
      for (const auto& [id, uv1] : right) {
        Vec3 p_C0;
        bool edge = false;
        if (!left.count(id) || !backproject(c0.model, img.depth0, left.at(id), p_C0, edge) || edge) continue;
        Vec2 expect;
        if (!c1.model.project(T_W_C1.inverse() * (T_W_C0 * p_C0), expect)) continue;
        const double e = (uv1 - expect).norm();
        stereo.push_back(e);
        stereo_out += e > 1.0;
      }
      // Previous left frame to this one.
      if (k > 0) {
        const Pose T_W_C0p = poses[static_cast<std::size_t>(k - 1)] * c0.T_B_C;
        const cv::Mat& depth_prev = frames[static_cast<std::size_t>(k - 1)].depth0;
        for (const auto& [id, uv] : left) {
          if (!prev_left.count(id)) continue;
          Vec3 p_C;
          bool edge = false;
          if (!backproject(c0.model, depth_prev, prev_left.at(id), p_C, edge)) {
            ++step_none;
            continue;
          }
          if (edge) {
            ++step_edge;
            continue;
          }
          Vec2 expect;
          if (!c0.model.project(T_W_C0.inverse() * (T_W_C0p * p_C), expect)) continue;
          const double e = (uv - expect).norm();
          step.push_back(e);
          step_out += e > 1.0;
        }
      }
      prev_left = left;
    }
    const double ms = median(step), mst = median(stereo);
    MESSAGE(std::string(with_prior ? "with the rotation prior: " : "without a prior: ")
            << "frame to frame: " << step.size() << " tracks, median " << ms << " px, beyond 1 px "
            << step_out << " (" << 100.0 * step_out / std::max<std::size_t>(1, step.size())
            << " %), at depth edges (not scored) " << step_edge << ", no depth " << step_none);
    MESSAGE("left to right: " << stereo.size() << " matches, median " << mst << " px, beyond 1 px "
                              << stereo_out << " ("
                              << 100.0 * stereo_out / std::max<std::size_t>(1, stereo.size())
                              << " %)");
    REQUIRE(step.size() > 1000);
    REQUIRE(stereo.size() > 1000);
    CHECK(ms <= 0.3);
    CHECK(mst <= 0.3);
    CHECK(static_cast<double>(step_out) <= 0.05 * static_cast<double>(step.size()));
    CHECK(static_cast<double>(stereo_out) <= 0.05 * static_cast<double>(stereo.size()));
  }
}
