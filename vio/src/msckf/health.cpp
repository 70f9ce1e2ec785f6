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
    case Mode::kLost: return "lost";
    case Mode::kReinitializing: return "reinitializing";
  }
  return "unknown";
}

std::string health_csv_header() {
  return "#t_ns,index,mode,flags,n_obs,n_tracks,n_candidates,n_used,n_gated,"
         "n_triangulation_failed,n_reprojection_failed,n_rows,innovation_rms_px,chi2_mean,imu_gap_s,pos_sigma_m,"
         "n_slam,n_slam_used,n_slam_new,n_slam_gated,"
         "p_cam0,p_cam1,p_gyro,p_accel,kind_cam0,kind_cam1,kind_gyro,kind_accel,td_s,td_sigma_s\n";
}

std::string health_csv_row(const FrameHealth& h) {
  char buf[768];
  const Verdicts& v = h.verdicts;
  std::snprintf(buf, sizeof buf,
                "%lld,%lld,%s,%u,%d,%d,%d,%d,%d,%d,%d,%d,%.6g,%.6g,%.6g,%.6g,%d,%d,%d,%d,"
                "%.3f,%.3f,%.3f,%.3f,%s,%s,%s,%s,%.6g,%.3g\n",
                static_cast<long long>(h.t_ns), static_cast<long long>(h.index),
                to_string(h.mode).c_str(), h.flags, h.n_obs, h.n_tracks, h.n_candidates,
                h.n_used, h.n_gated, h.n_triangulation_failed, h.n_reprojection_failed, h.n_rows, h.innovation_rms_px,
                h.chi2_mean, h.imu_gap_s, h.pos_sigma_m, h.n_slam, h.n_slam_used, h.n_slam_new,
                h.n_slam_gated, v[0].p, v[1].p, v[2].p, v[3].p, fault_kind_name(v[0].kind),
                fault_kind_name(v[1].kind), fault_kind_name(v[2].kind), fault_kind_name(v[3].kind),
                h.td_s, h.td_sigma_s);
  return buf;
}

}  // namespace vifault::vio
