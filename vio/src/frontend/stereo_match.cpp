// Stereo matching of the frontend's left tracks into the right image (StereoTracker, step 7 of
// docs/frontend.md): the guess, KLT, and the residual, forward-backward, epipolar and depth
// checks.
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/video/tracking.hpp>

#include "frontend_util.hpp"
#include "vifault/vio/frontend.hpp"

namespace vifault::vio {

using detail::inside;
using detail::to_pt;
using detail::to_vec;

bool StereoTracker::stereo_guess(const Vec2& m0, Vec2& uv) const {
  const CameraModel& c1 = cam_[1].model;
  const Vec3 x0(m0.x(), m0.y(), 1.0);
  // The ray's point at inverse depth rho, seen by cam1: R x0 / rho + t, scaled by rho.
  const auto seen = [&](double rho, Vec2& g) {
    return c1.project(R_C1_C0_ * x0 + rho * p_C1_C0_, g) && c1.in_image(g);
  };
  Vec2 g;
  if (seen(1.0 / cfg_.stereo_guess_depth_m, g)) {
    uv = g;
    return true;
  }
  // Anywhere on the epipolar segment, infinity to the nearest accepted depth?
  constexpr int kSteps = 16;
  const double rho_max = 1.0 / cfg_.stereo_min_depth_m;
  for (int k = 0; k <= kSteps; ++k)
    if (seen(rho_max * k / kSteps, g)) return true;
  return false;
}

bool StereoTracker::on_rig_geometry(const Vec2& m0, const cv::Point2f& p1) const {
  const CameraModel& c1 = cam_[1].model;
  const double f1 = c1.intrinsics()[0];
  const double epi_thr = cfg_.stereo_epipolar_px / f1;
  const double baseline = p_C1_C0_.norm();
  const double rho_max = 1.0 / cfg_.stereo_min_depth_m;
  const double rho_min = baseline > 0.0 ? -epi_thr / baseline : 0.0;
  Vec2 m1;
  if (!c1.unproject(to_vec(p1), m1)) return false;
  const Vec3 x0(m0.x(), m0.y(), 1.0), x1(m1.x(), m1.y(), 1.0);
  // Distance of x1 to the epipolar line E x0 (normalized units of cam1).
  const Vec3 l = E_C1_C0_ * x0;
  const double dl = std::hypot(l.x(), l.y());
  if (!(dl > 0.0 && std::abs(x1.dot(l)) / dl <= epi_thr)) return false;
  if (!(baseline > 0.0)) return true;
  // Inverse depth along x0 from x1 x (R x0 + rho t) = 0 (least squares).
  const Vec3 a = x1.cross(R_C1_C0_ * x0), bt = x1.cross(p_C1_C0_);
  const double bb = bt.squaredNorm();
  const double rho = bb > 0.0 ? -bt.dot(a) / bb : 0.0;
  return rho >= rho_min && rho <= rho_max;
}

void StereoTracker::match_stereo(const std::vector<cv::Mat>& pyr0,
                                 const std::vector<cv::Mat>& pyr1) {
  const int n = int(tracks_.size());
  if (n == 0) return;
  const CameraModel& c1 = cam_[1].model;
  std::vector<cv::Point2f> p0(n), p1(n);
  std::vector<Vec2> m0(n);
  std::vector<char> ok0(n, 1), outside(n, 0);
  for (int i = 0; i < n; ++i) {
    p0[i] = tracks_[i].uv0;
    ok0[i] = undistorted(tracks_[i]);
    m0[i] = tracks_[i].m0;
    if (tracks_[i].has_uv1) {
      p1[i] = tracks_[i].uv1;  // previous disparity carried by track_left()
    } else {
      Vec2 uv = to_vec(p0[i]);
      // A ray that cam1 cannot see at any depth is not searched for, nor judged.
      if (ok0[i]) outside[i] = !stereo_guess(m0[i], uv);
      p1[i] = to_pt(uv);
    }
  }
  // Two KLT passes: the tracks with last frame's disparity as their guess need only the lower
  // levels, new features the whole pyramid. Every point is solved independently of the others,
  // so the split changes no result beyond the level count.
  std::vector<std::uint8_t> st(n, 0), st_back(n, 1);
  std::vector<float> residual(n, 0.f);
  std::vector<cv::Point2f> back = p0;
  // A match whose windows still differ by more than pixel noise explains (KLT's mean absolute
  // residual; the difference of two noisy pixels averages 0.8 sigma_d) is a wrong minimum,
  // typically at an occluding edge that the two cameras see differently.
  const double sigma_d = std::hypot(stats_.noise_dn[0], stats_.noise_dn[1]);
  const double max_residual = cfg_.stereo_max_residual_dn > 0.0
                                  ? std::max(cfg_.stereo_max_residual_dn, 3.0 * sigma_d)
                                  : 0.0;
  for (const bool guided : {true, false}) {
    std::vector<int> idx;
    for (int i = 0; i < n; ++i)
      if (tracks_[i].has_uv1 == guided && !outside[i]) idx.push_back(i);
    if (idx.empty()) continue;
    const int levels = guided ? cfg_.stereo_guided_levels : cfg_.pyramid_levels;
    std::vector<cv::Point2f> q0, q1, qb;
    for (int i : idx) {
      q0.push_back(p0[i]);
      q1.push_back(p1[i]);
    }
    std::vector<std::uint8_t> s, sb;
    std::vector<float> err, err_back;
    const cv::Size win(cfg_.klt_window_px, cfg_.klt_window_px);
    const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                cfg_.klt_max_iterations, cfg_.klt_epsilon_px);
    cv::calcOpticalFlowPyrLK(pyr0, pyr1, q0, q1, s, err, win, levels, crit,
                             cv::OPTFLOW_USE_INITIAL_FLOW, cfg_.klt_min_eigen);
    if (cfg_.stereo_fb_check_px > 0.0) {
      qb = q0;
      cv::calcOpticalFlowPyrLK(pyr1, pyr0, q1, qb, sb, err_back, win, levels, crit,
                               cv::OPTFLOW_USE_INITIAL_FLOW, cfg_.klt_min_eigen);
    }
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const int i = idx[k];
      p1[i] = q1[k];
      st[i] = s[k];
      residual[i] = err[k];
      if (!qb.empty()) {
        back[i] = qb[k];
        st_back[i] = sb[k];
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    Track& t = tracks_[i];
    t.has_uv1 = false;
    if (!st[i] || !ok0[i] || !inside(p1[i], c1.width(), c1.height())) continue;
    bool ok = max_residual <= 0.0 || residual[i] <= max_residual;
    if (ok && cfg_.stereo_fb_check_px > 0.0)
      ok = st_back[i] && cv::norm(back[i] - p0[i]) <= cfg_.stereo_fb_check_px;
    if (ok) ok = on_rig_geometry(m0[i], p1[i]);
    if (!ok) {
      ++stats_.stereo_rejected;
      continue;
    }
    t.uv1 = p1[i];
    t.has_uv1 = true;
    ++stats_.stereo_matched;
  }
}

}  // namespace vifault::vio
