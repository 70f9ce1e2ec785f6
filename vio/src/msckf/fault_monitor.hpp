#pragma once
// The fault monitors (vifault/vio/monitor.hpp): per IMU sample a plausibility judgement; per
// frame the streams' verdicts from the samples since the previous frame and, after the
// updates, from the frame's detectors (frame_detectors.hpp), fused over time; and the
// mitigation's inputs.
#include <deque>
#include <unordered_map>

#include <Eigen/Core>

#include "frame_detectors.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/vio/frontend.hpp"
#include "vifault/vio/monitor.hpp"

namespace vifault::vio {

class FaultMonitor {
 public:
  FaultMonitor(const ResilienceConfig& cfg, const ImuCalib& imu, double imu_noise_scale);

  enum class SampleUse { kKeep, kDrop, kRescale };
  /// Judges one sample (finite, in range and in order): keep it, leave it out, or (a gain
  /// fault: the specific force a consistent multiple of gravity's) divide it by `gain`.
  SampleUse on_imu(const ImuSample& s, double& gain);

  /// The IMU verdicts of the interval ending at the frame time (before propagation).
  void begin_frame(TimeNs t_ns);
  /// Multipliers (>= 1) of the IMU white-noise densities for this frame's propagation.
  double gyro_noise_inflation() const;
  double accel_noise_inflation() const;
  /// After the frame's propagation (the inflation for a gain episode is per frame).
  void frame_propagated();

  /// After the frame's updates: the frame detectors' verdicts on its evidence, fused with the
  /// IMU's of begin_frame() and with the earlier frames'.
  void end_frame(const FrameEvidence& e);
  /// The filter's time offset estimate against its configured value and its sigma (sigma 0:
  /// not estimated), for the next end_frame().
  void set_time_offset(double dtd_s, double sigma_s) { time_offset_.set_estimate(dtd_s, sigma_s); }
  /// The frame's MSCKF update evidence on the time offset (UpdaterMsckf::OffsetScore), for
  /// the next end_frame().
  void set_offset_score(double g, double information) {
    time_offset_.set_score(g, information);
  }
  /// Extra variances for the gyro / accel bias blocks at this frame (mitigation).
  double gyro_bias_variance(double dt_s) const;
  double accel_bias_variance(double dt_s) const;
  /// Extra orientation variance at this frame (mitigation of an inconsistent propagation).
  double orientation_variance() const;

  /// The cameras' time-stamp jitter std while a camera_jitter verdict stands [s], else 0
  /// (mitigation: the updates' pixel noise grows by the image motion over it).
  double camera_time_sigma_s() const;

  const Verdicts& verdicts() const { return v_; }
  /// The time-offset evidence (the updates' score test, set_offset_score) reached its alarm at
  /// some frame so far.
  bool time_offset_seen() const { return time_offset_.seen(); }
  /// A drift of the gyro bias seen during a rest window at initialization [rad/s^2].
  void set_initial_gyro_drift(const Vec3& rate) { updates_.set_initial_gyro_drift(rate); }

 private:
  struct Sensor {  ///< per-sensor state (gyro, accel)
    Vec3 last_raw = Vec3::Zero();
    Vec3 last_ok = Vec3::Zero();
    bool have_raw = false, have_ok = false;
    int jumps = 0;                 ///< consecutive samples far from last_ok
    int frozen_run = 0;            ///< consecutive samples equal to the previous one
    std::deque<Vec3> ok;           ///< last two accepted samples (second differences)
    std::deque<double> d2;         ///< squared second differences (mean over axes) in the window
    double d2_sum = 0.0;
    double sigma = 0.0;            ///< white std per sample of the noise model
    // Counts since the previous frame.
    int n_implausible = 0, n_spike = 0, n_frozen = 0, n_clipped = 0;
    double noise_ratio = 1.0;
    // Step: the last accepted samples (evenly spaced) and the last step found in them.
    std::deque<Vec3> recent;
    Vec3 block_sum = Vec3::Zero();  ///< samples of the block being averaged (push_step)
    int block_n = 0;
    TimeNs step_t_ns = 0;
    bool have_step = false;
    bool step_new = false;      ///< found since the previous frame
    double step_z = 0.0;
    Vec3 step_size = Vec3::Zero();
    bool step_episode = false;  ///< the open bias alarm is this step's
    double step_var = 0.0;      ///< bias variance to add at this frame (mitigation, once)
  };
  void judge_sensor(Sensor& s, const Vec3& x, bool implausible, double spike_thr,
                    double clip_min, bool& drop);
  void push_noise(Sensor& s, const Vec3& x);
  void push_step(Sensor& s, const Vec3& x, TimeNs t_ns);
  /// Forgets the step fit's samples (after a gap, a rescaled or a dropped sample).
  static void reset_step(Sensor& s);
  /// The bias kind of a sensor at t_ns: a step if one was found in its samples lately.
  FaultKind bias_kind(const Sensor& s, TimeNs t_ns) const;
  /// The frame's verdicts `inst` into the fused ones (decay unless renewed), and the bias
  /// steps' variances for the mitigation.
  void fuse(const Verdicts& inst);

  ResilienceConfig cfg_;
  double period_s_;
  Sensor gyro_, accel_;
  TimeNs last_t_ = 0;
  bool have_t_ = false;
  int n_samples_ = 0, n_irregular_ = 0;
  double max_spacing_s_ = 0.0;
  TimeNs last_frame_t_ = 0;
  bool have_frame_ = false;
  std::size_t noise_n_;
  /// The step fit runs at 200 Hz or the IMU's rate if lower: above it on the means of
  /// step_block_ consecutive samples (a head turn is as far from a quadratic over the window
  /// at any rate, so more samples would only make its misfit look like a step).
  int step_block_ = 1;
  double step_sigma_scale_ = 1.0;  ///< 1 / sqrt(step_block_): the white std of a block's mean
  Eigen::VectorXd step_w_;  ///< least-squares weights of the step in a window (push_step)
  double step_w_norm_ = 0.0;
  Eigen::Matrix<double, Eigen::Dynamic, 4> step_q_;  ///< orthonormal basis of the model
  TimeNs init_t_ = 0;
  bool have_init_t_ = false;
  // Gain episode: consecutive implausible samples start it; the gain is the mean |a| / g of
  // its scaled samples; it ends after kGainEndRun samples closer to gain 1.
  int implausible_run_ = 0;
  bool gain_active_ = false, gain_in_frame_ = false;
  double gain_sum_ = 0.0;
  int gain_n_ = 0, gain_normal_run_ = 0, n_gain_ = 0;
  bool camera_suspect_ = false;        ///< a camera verdict at p >= 0.5 (this frame)
  // The frame detectors, run in this order (a verdict's kind on a tie is the first's).
  UpdateEvidenceDetector updates_;
  CameraStreamDetector cameras_;
  FrameTimingDetector timing_;
  TimeOffsetDetector time_offset_;
  Verdicts imu_inst_{};
  Verdicts v_{};
};

}  // namespace vifault::vio
