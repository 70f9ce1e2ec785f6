#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "vifault/core/error.hpp"
#include "frontend_util.hpp"
#include "vifault/vio/frontend.hpp"

namespace vifault::vio {

using detail::inside;
using detail::to_pt;
using detail::to_vec;

Mat3 camera_rotation_from_body(const Mat3& R_Bk_Br, const Pose& T_B_C) {
  const Mat3 R_B_C = T_B_C.R();
  return R_B_C.transpose() * R_Bk_Br * R_B_C;
}

StereoTracker::StereoTracker(const FrontendConfig& config, const CameraCalib& cam0,
                             const CameraCalib& cam1)
    : cfg_(config), health_(config) {
  require_valid(cfg_);
  cam_[0] = cam0;
  cam_[1] = cam1;
  for (int c = 0; c < 2; ++c) {
    if (cam_[c].model.width() <= 2 * cfg_.border_px + 2 ||
        cam_[c].model.height() <= 2 * cfg_.border_px + 2)
      throw InputError("frontend: cam" + std::to_string(c) + " image size " +
                       std::to_string(cam_[c].model.width()) + "x" +
                       std::to_string(cam_[c].model.height()) +
                       " is too small for border_px " + std::to_string(cfg_.border_px));
  }
  const Pose T_C1_C0 = cam1.T_B_C.inverse() * cam0.T_B_C;
  R_C1_C0_ = T_C1_C0.R();
  p_C1_C0_ = T_C1_C0.p;
  E_C1_C0_ = skew(p_C1_C0_) * R_C1_C0_;
}

void StereoTracker::preprocess(const cv::Mat& in, cv::Mat& out) const {
  if (cfg_.equalize == "hist") {
    cv::equalizeHist(in, out);
  } else if (cfg_.equalize == "clahe") {
    auto clahe = cv::createCLAHE(cfg_.clahe_clip_limit, cv::Size(cfg_.clahe_tiles, cfg_.clahe_tiles));
    clahe->apply(in, out);
  } else {
    out = in;  // shallow: the pyramid copies it
  }
}

bool StereoTracker::undistorted(Track& t) const {
  if (t.m0_state == 0) t.m0_state = cam_[0].model.unproject(to_vec(t.uv0), t.m0) ? 1 : -1;
  return t.m0_state > 0;
}

void StereoTracker::track_left(const std::vector<cv::Mat>& pyr,
                               const std::optional<Mat3>& R_prior) {
  const CameraModel& cam = cam_[0].model;
  const int n = int(tracks_.size());
  std::vector<cv::Point2f> p0(n), p1(n);
  for (int i = 0; i < n; ++i) {
    p0[i] = tracks_[i].uv0;
    p1[i] = p0[i];
    if (R_prior) {
      Vec2 uv;
      if (undistorted(tracks_[i])) {
        const Vec2& m = tracks_[i].m0;
        const Vec3 f = *R_prior * Vec3(m.x(), m.y(), 1.0);
        if (f.z() > 0.2 && cam.project(f, uv)) p1[i] = to_pt(uv);
      }
    }
  }
  const cv::Size win(cfg_.klt_window_px, cfg_.klt_window_px);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                              cfg_.klt_max_iterations, cfg_.klt_epsilon_px);
  std::vector<std::uint8_t> st;
  std::vector<float> err;
  const int levels =
      R_prior ? std::min(cfg_.klt_prior_levels, cfg_.pyramid_levels) : cfg_.pyramid_levels;
  cv::calcOpticalFlowPyrLK(ref_pyr_, pyr, p0, p1, st, err, win, levels, crit,
                           cv::OPTFLOW_USE_INITIAL_FLOW, cfg_.klt_min_eigen);
  std::vector<std::uint8_t> st_back(n, 1);
  std::vector<cv::Point2f> back;
  if (cfg_.klt_fb_check_px > 0.0) {
    back = p0;
    cv::calcOpticalFlowPyrLK(pyr, ref_pyr_, p1, back, st_back, err, win, levels,
                             crit, cv::OPTFLOW_USE_INITIAL_FLOW, cfg_.klt_min_eigen);
  }
  std::vector<Track> prev, cur;
  prev.reserve(n);
  cur.reserve(n);
  for (int i = 0; i < n; ++i) {
    bool ok = st[i] && inside(p1[i], cam.width(), cam.height());
    if (ok && cfg_.klt_fb_check_px > 0.0)
      ok = st_back[i] && cv::norm(back[i] - p0[i]) <= cfg_.klt_fb_check_px;
    if (!ok) {
      ++stats_.lost;
      continue;
    }
    prev.push_back(tracks_[i]);
    Track t = tracks_[i];
    // Carry the previous disparity as the stereo guess.
    t.uv1 = p1[i] + (t.uv1 - t.uv0);
    t.uv0 = p1[i];
    t.m0_state = 0;  // a new pixel
    cur.push_back(t);
  }
  reject_ransac(prev, cur);
  stats_.tracked = int(cur.size());
  tracks_ = std::move(cur);
}

void StereoTracker::reject_ransac(std::vector<Track>& prev, std::vector<Track>& cur) {
  const int n = int(cur.size());
  if (!cfg_.ransac || n < 8) return;
  // Undistort to normalized coordinates, scaled by fx0 so the threshold reads in pixels.
  const CameraModel& cam = cam_[0].model;
  const double f = cam.intrinsics()[0];
  std::vector<cv::Point2f> a, b;
  std::vector<int> idx;
  a.reserve(n);
  b.reserve(n);
  idx.reserve(n);
  std::vector<char> keep(n, 1);
  for (int i = 0; i < n; ++i) {
    if (!undistorted(prev[i]) || !undistorted(cur[i])) {
      keep[i] = 0;  // cannot undistort: not a usable observation
      continue;
    }
    a.push_back(to_pt(prev[i].m0 * f));
    b.push_back(to_pt(cur[i].m0 * f));
    idx.push_back(i);
  }
  if (a.size() >= 8) {
    std::vector<std::uint8_t> inl;
    cv::Mat F;
    try {
      F = cv::findFundamentalMat(a, b, cv::FM_RANSAC, cfg_.ransac_threshold_px,
                                 cfg_.ransac_confidence, inl);
    } catch (const cv::Exception&) {
      F.release();
    }
    if (!F.empty() && inl.size() == a.size()) {
      for (std::size_t k = 0; k < idx.size(); ++k)
        if (!inl[k]) keep[idx[k]] = 0;
    }
  }
  std::vector<Track> out;
  out.reserve(n);
  for (int i = 0; i < n; ++i) {
    if (keep[i])
      out.push_back(cur[i]);
    else
      ++stats_.ransac_rejected;
  }
  cur = std::move(out);
}

void StereoTracker::detect(const cv::Mat& img) {
  const int W = img.cols, H = img.rows;
  const int need_total = cfg_.max_features - int(tracks_.size());
  if (need_total <= 0) return;
  const int cols = cfg_.grid_cols, rows = cfg_.grid_rows;
  const int cw = (W + cols - 1) / cols, ch = (H + rows - 1) / rows;
  const int quota = (cfg_.max_features + cols * rows - 1) / (cols * rows);
  std::vector<int> count(cols * rows, 0);
  mask_.create(H, W, CV_8UC1);
  mask_.setTo(255);
  const int r = cfg_.min_distance_px;
  for (const Track& t : tracks_) {
    const int cx = std::clamp(int(t.uv0.x) / cw, 0, cols - 1);
    const int cy = std::clamp(int(t.uv0.y) / ch, 0, rows - 1);
    ++count[cy * cols + cx];
    cv::circle(mask_, cv::Point(cvRound(t.uv0.x), cvRound(t.uv0.y)), r, 0, cv::FILLED);
  }
  const int b = cfg_.border_px;
  int added = 0;
  std::vector<cv::KeyPoint> kps;
  std::vector<cv::Point2f> corners;
  for (int cy = 0; cy < rows && added < need_total; ++cy) {
    for (int cx = 0; cx < cols && added < need_total; ++cx) {
      const int want = std::min(quota - count[cy * cols + cx], need_total - added);
      if (want <= 0) continue;
      // The cell, clipped to the border, plus 3 px for FAST's circle.
      const int x0 = std::max(cx * cw, b), y0 = std::max(cy * ch, b);
      const int x1 = std::min((cx + 1) * cw, W - b), y1 = std::min((cy + 1) * ch, H - b);
      if (x1 - x0 < 8 || y1 - y0 < 8) continue;
      const cv::Rect cell(x0, y0, x1 - x0, y1 - y0);
      struct Cand {
        float response;
        cv::Point2f pt;
      };
      std::vector<Cand> cands;
      if (cfg_.detector == "fast") {
        const cv::Rect roi = (cell + cv::Size(6, 6) - cv::Point(3, 3)) & cv::Rect(0, 0, W, H);
        kps.clear();
        cv::FAST(img(roi), kps, cfg_.fast_threshold, true);
        for (const auto& k : kps) {
          const cv::Point2f p = k.pt + cv::Point2f(float(roi.x), float(roi.y));
          if (cell.contains(cv::Point(int(p.x), int(p.y)))) cands.push_back({k.response, p});
        }
      } else {
        corners.clear();
        cv::goodFeaturesToTrack(img(cell), corners, 4 * want, cfg_.gftt_quality,
                                double(cfg_.min_distance_px), mask_(cell));
        // goodFeaturesToTrack returns corners sorted by strength; keep that order.
        for (std::size_t k = 0; k < corners.size(); ++k)
          cands.push_back({float(corners.size() - k),
                           corners[k] + cv::Point2f(float(cell.x), float(cell.y))});
      }
      // Strongest first; ties broken by position so the order never depends on the sort.
      std::sort(cands.begin(), cands.end(), [](const Cand& p, const Cand& q) {
        if (p.response != q.response) return p.response > q.response;
        if (p.pt.y != q.pt.y) return p.pt.y < q.pt.y;
        return p.pt.x < q.pt.x;
      });
      int got = 0;
      for (const Cand& c : cands) {
        if (got >= want) break;
        const cv::Point ip(cvRound(c.pt.x), cvRound(c.pt.y));
        if (ip.x < 0 || ip.y < 0 || ip.x >= W || ip.y >= H || !mask_.at<std::uint8_t>(ip))
          continue;
        cv::circle(mask_, ip, r, 0, cv::FILLED);
        Track t;
        t.id = next_id_++;
        t.uv0 = c.pt;
        t.uv1 = c.pt;
        t.has_uv1 = false;
        tracks_.push_back(t);
        ++got;
      }
      added += got;
    }
  }
  stats_.new_features = added;
}

FrameObservations StereoTracker::track(const StereoFrame& frame,
                                       const std::optional<Mat3>& R_prior) {
  stats_ = FrontendStats{};
  stats_.t_ns = frame.t_ns;
  stats_.index = frame.index;
  health_.judge(0, frame.left, cam_[0].model, stats_);
  health_.judge(1, frame.right, cam_[1].model, stats_);
  FrameObservations out;
  out.t_ns = frame.t_ns;
  out.index = frame.index;
  out.has_left = stats_.used[0];
  out.has_right = stats_.used[1];
  // An unusable left frame: no observations; the reference frame and its tracks are kept so
  // the next usable frame is tracked against the last good one.
  if (!stats_.used[0]) return out;

  const cv::Size win(cfg_.klt_window_px, cfg_.klt_window_px);
  cv::Mat img0;
  preprocess(frame.left, eq_[0]);
  img0 = eq_[0];
  // No reuse of the input buffer: the pyramid outlives the call as the next reference.
  cv::buildOpticalFlowPyramid(img0, cur_pyr_, win, cfg_.pyramid_levels, true,
                              cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, false);
  if (!ref_pyr_.empty() && !tracks_.empty()) track_left(cur_pyr_, R_prior);
  detect(img0);

  if (cfg_.stereo && stats_.used[1]) {
    preprocess(frame.right, eq_[1]);
    cv::buildOpticalFlowPyramid(eq_[1], right_pyr_, win, cfg_.pyramid_levels,
                                cfg_.stereo_fb_check_px > 0.0, cv::BORDER_REFLECT_101,
                                cv::BORDER_CONSTANT, false);
    match_stereo(cur_pyr_, right_pyr_);
  } else {
    for (Track& t : tracks_) t.has_uv1 = false;
  }
  std::swap(ref_pyr_, cur_pyr_);  // this frame becomes the reference; old buffers are reused
  if (cfg_.equalize == "none") {
    eq_[0].release();  // they alias the caller's images; never write into those
    eq_[1].release();
  }
  ref_t_ns_ = frame.t_ns;

  out.obs.reserve(2 * tracks_.size());
  for (const Track& t : tracks_) {
    out.obs.push_back({t.id, 0, Vec2(t.uv0.x, t.uv0.y)});
    if (t.has_uv1) out.obs.push_back({t.id, 1, Vec2(t.uv1.x, t.uv1.y)});
  }
  stats_.features = int(tracks_.size());
  return out;
}

}  // namespace vifault::vio
