#pragma once
// The fault monitor's per-frame detectors (fault_monitor.hpp): each judges one kind of evidence
// of the frame (FrameInput), keeps its own running state and raises the streams' instantaneous
// verdicts; the monitor runs them in a fixed order and fuses their verdicts over time.
#include <array>
#include <deque>
#include <unordered_map>
#include <vector>

#include "vifault/core/measurements.hpp"
#include "vifault/vio/frontend.hpp"
#include "vifault/vio/monitor.hpp"

namespace vifault::vio {

inline constexpr int kGyroStream = static_cast<int>(Stream::kGyro);
inline constexpr int kAccelStream = static_cast<int>(Stream::kAccel);

/// p = 0.5 where value reaches alarm, rising linearly from 0 at `base`, capped at 1.
double ramp(double value, double base, double alarm);
/// The median of v (reordered); 0 when empty.
double median_of(std::vector<double>& v);
bool is_bias(FaultKind k);
/// Raises the stream's verdict in `inst` to (p, kind) where p is above it.
void raise_verdict(Verdicts& inst, int stream, double p, FaultKind kind);

/// One frame's evidence after its updates (FaultMonitor::end_frame).
struct FrameEvidence {
  const FrameObservations& f;
  bool initialized = false;
  Vec3 dtheta_B = Vec3::Zero();  ///< the updates' orientation correction, body frame [rad]
  Vec3 dv_B = Vec3::Zero();      ///< the updates' velocity correction, body frame [m/s]
  double dt_s = 0.0;             ///< since the previous frame
  double expected_px = 0.0;      ///< how far the filter's rotation moved the view [px]
  bool clean_imu = false;  ///< propagated on IMU samples alone (no fallback, none left out)
  double dP_theta = 0.0;   ///< trace of the orientation covariance the updates removed
  double dP_v = 0.0;       ///< ... of the velocity covariance
  const FrontendStats* images = nullptr;  ///< the frontend's image health (null on tracks)
  int n_used = 0;   ///< features the updates used ...
  int n_gated = 0;  ///< ... and those their gates rejected
};

/// One frame as the detectors see it: the frame's evidence after its updates (FrameEvidence)
/// and what the monitor derives for it.
struct FrameInput {
  const FrameEvidence& e;
  bool warm = false;                 ///< initialized at least bias_warmup_s before this frame
  FaultKind gyro_bias_kind = FaultKind::kImuBiasDrift;   ///< a step lately in the samples, or a drift
  FaultKind accel_bias_kind = FaultKind::kImuBiasDrift;
  bool have_previous = false;        ///< a frame before this one ...
  TimeNs previous_t_ns = 0;          ///< ... at this time
  const Verdicts& fused;             ///< the fused verdicts up to the previous frame
};

/// A detector of one kind of per-frame evidence.
class FrameDetector {
 public:
  virtual ~FrameDetector() = default;
  /// Raises the verdicts this frame's evidence supports in `inst` (those of the detectors
  /// before it in the monitor's order already there).
  virtual void judge(const FrameInput& in, Verdicts& inst) = 0;
};

/// The updates' evidence on the IMU: their corrections over a window name a bias change (gyro
/// rate, accelerometer), the gates' rejections an inconsistent propagation; a drift seen at rest
/// at initialization is known from the start.
class UpdateEvidenceDetector final : public FrameDetector {
 public:
  explicit UpdateEvidenceDetector(const ResilienceConfig& cfg) : cfg_(cfg) {}
  void judge(const FrameInput& in, Verdicts& inst) override;
  void set_initial_gyro_drift(const Vec3& rate) { init_drift_ = rate; }
  const Vec3& initial_gyro_drift() const { return init_drift_; }
  const Vec3& gyro_rate_error() const { return gyro_rate_err_; }  ///< [rad/s]
  const Vec3& accel_error() const { return accel_err_; }          ///< [m/s^2]
  double gate_p() const { return gate_p_; }  ///< the gates' verdict at this frame

 private:
  struct Correction {
    Vec3 dtheta, dv;
    double dt, dP_theta, dP_v;
  };
  ResilienceConfig cfg_;
  std::deque<Correction> corr_;
  Vec3 gyro_rate_err_ = Vec3::Zero(), accel_err_ = Vec3::Zero();
  Vec3 init_drift_ = Vec3::Zero();
  std::deque<std::pair<int, int>> gates_;  ///< (used, gated) of the last frames
  double gate_p_ = 0.0;
};

/// Per camera: the frontend's image statistics (freeze, exposure, pixel noise, blur, covering,
/// stereo desync) and the observations (drops, occlusion, and on simulated tracks a freeze as
/// tracks that did not move while the rotation moved the view).
class CameraStreamDetector final : public FrameDetector {
 public:
  explicit CameraStreamDetector(const ResilienceConfig& cfg) : cfg_(cfg) {}
  void judge(const FrameInput& in, Verdicts& inst) override;

 private:
  /// The image statistics of camera c; true when they name a fault.
  bool judge_images(const FrontendStats& images, std::size_t c, Verdicts& inst);
  ResilienceConfig cfg_;
  std::array<double, 2> obs_level_{0.0, 0.0};     ///< running observation count
  std::array<double, 2> mean_level_{0.0, 0.0};    ///< running mean intensity (images)
  std::array<double, 2> sharp_level_{0.0, 0.0};   ///< running sharpness (images)
  std::array<int, 2> drop_run_{0, 0};             ///< consecutive frames without observations
  std::array<std::unordered_map<std::uint64_t, Vec2>, 2> prev_uv_;
};

/// Camera time stamps: the frames' spacings against their recent median (jitter).
class FrameTimingDetector final : public FrameDetector {
 public:
  explicit FrameTimingDetector(const ResilienceConfig& cfg) : cfg_(cfg) {}
  void judge(const FrameInput& in, Verdicts& inst) override;
  /// The stamps' jitter std the last frames show [s]: the median deviation of their spacings
  /// from the median spacing over that of two independent normal jitters (0.6745 sqrt 2 sigma).
  double jitter_sigma_s() const { return jitter_sigma_s_; }

 private:
  ResilienceConfig cfg_;
  std::deque<double> frame_dt_;  ///< spacings of the last frames [s]
  double jitter_sigma_s_ = 0.0;
};

/// A camera-IMU time offset: the score test of the updates along the offset, and the filter's
/// own estimate of it where it estimates one.
class TimeOffsetDetector final : public FrameDetector {
 public:
  explicit TimeOffsetDetector(const ResilienceConfig& cfg) : cfg_(cfg) {}
  void judge(const FrameInput& in, Verdicts& inst) override;
  void set_estimate(double dtd_s, double sigma_s) {
    dtd_s_ = dtd_s;
    td_sigma_s_ = sigma_s;
  }
  void set_score(double g, double information) {
    score_g_ = g;
    score_info_ = information;
  }
  bool seen() const { return td_seen_; }

 private:
  ResilienceConfig cfg_;
  double dtd_s_ = 0.0, td_sigma_s_ = 0.0;  ///< the estimate against its configured value
  /// The frame's score and information, their sums over the window (exponentially
  /// forgotten), and whether the alarm was reached.
  double score_g_ = 0.0, score_info_ = 0.0;
  double sum_g_ = 0.0, sum_info_ = 0.0;
  bool td_seen_ = false;
  TimeNs quiet_since_ = 0;  ///< the first frame after the last other verdict
  bool have_quiet_ = false;
};

}  // namespace vifault::vio
