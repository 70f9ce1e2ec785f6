#pragma once
// Small conversions shared by the frontend's sources.
#include <opencv2/core/types.hpp>

#include "vifault/core/lie.hpp"

namespace vifault::vio::detail {

inline Vec2 to_vec(const cv::Point2f& p) { return Vec2(p.x, p.y); }
inline cv::Point2f to_pt(const Vec2& v) { return cv::Point2f(float(v.x()), float(v.y())); }
/// p lies within a w x h image (pixel centres 0 .. w - 1, 0 .. h - 1).
inline bool inside(const cv::Point2f& p, int w, int h) {
  return p.x >= 0.f && p.y >= 0.f && p.x <= float(w - 1) && p.y <= float(h - 1);
}

}  // namespace vifault::vio::detail
