#include "vifault/vio/health.hpp"

#include <cstdio>

namespace vifault::vio {

std::string to_string(Mode m) {
  switch (m) {
    case Mode::kUninitialized: return "uninitialized";
    case Mode::kVisualInertial: return "visual_inertial";
    case Mode::kImuOnly: return "imu_only";
    case Mode::kImuFallback: return "imu_fallback";
    case Mode::kRejected: return "rejected";
  }
  return "unknown";
}

std::string health_csv_header() {
  return "#t_ns,index,mode,flags,n_obs,n_tracks,n_candidates,n_used,n_gated,"
         "n_triangulation_failed,n_reprojection_failed,n_rows,innovation_rms_px,chi2_mean,imu_gap_s,pos_sigma_m,"
         "n_slam,n_slam_used,n_slam_new,n_slam_gated\n";
}

std::string health_csv_row(const FrameHealth& h) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "%lld,%lld,%s,%u,%d,%d,%d,%d,%d,%d,%d,%d,%.6g,%.6g,%.6g,%.6g,%d,%d,%d,%d\n",
                static_cast<long long>(h.t_ns), static_cast<long long>(h.index),
                to_string(h.mode).c_str(), h.flags, h.n_obs, h.n_tracks, h.n_candidates,
                h.n_used, h.n_gated, h.n_triangulation_failed, h.n_reprojection_failed, h.n_rows, h.innovation_rms_px,
                h.chi2_mean, h.imu_gap_s, h.pos_sigma_m, h.n_slam, h.n_slam_used, h.n_slam_new,
                h.n_slam_gated);
  return buf;
}

}  // namespace vifault::vio
