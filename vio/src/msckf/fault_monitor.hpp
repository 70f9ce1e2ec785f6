#pragma once
// The fault monitors (vifault/vio/monitor.hpp): per IMU sample a plausibility judgement, per
// frame the streams' verdicts from the samples since the previous frame, the frame's
// observations and the filter's corrections, and the mitigation's inputs.
#include <deque>
#include <unordered_map>

#include <Eigen/Core>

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

  /// After the frame's updates: the camera verdicts from the observations, the bias verdicts
  /// from the updates' corrections in the body frame (dtheta_B [rad], dv_B [m/s]) over dt_s;
  /// `expected_px`: how far the filter's rotation since the previous frame moved the view [px];
  /// `clean_imu`: the interval was propagated on IMU samples alone (no fallback, none left out);
  /// dP_theta / dP_v: the traces of the orientation / velocity covariance the updates removed;
  /// `images`: the frontend's image health of the frame (null on simulated tracks).
  void end_frame(const FrameObservations& f, bool initialized, const Vec3& dtheta_B,
                 const Vec3& dv_B, double dt_s, double expected_px, bool clean_imu,
                 double dP_theta = 0.0, double dP_v = 0.0, const FrontendStats* images = nullptr,
                 int n_used = 0, int n_gated = 0);
  /// The filter's time offset estimate against its configured value and its sigma (sigma 0:
  /// not estimated), for the next end_frame().
  void set_time_offset(double dtd_s, double sigma_s) {
    dtd_s_ = dtd_s;
    td_sigma_s_ = sigma_s;
  }
  /// The frame's MSCKF update evidence on the time offset (UpdaterMsckf::OffsetScore), for
  /// the next end_frame().
  void set_offset_score(double g, double information) {
    score_g_ = g;
    score_info_ = information;
  }
  /// Extra variances for the gyro / accel bias blocks at this frame (mitigation).
  double gyro_bias_variance(double dt_s) const;
  double accel_bias_variance(double dt_s) const;
  /// Extra orientation variance at this frame (mitigation of an inconsistent propagation).
  double orientation_variance() const;

  const Verdicts& verdicts() const { return v_; }
  /// The time-offset evidence (the updates' score test, set_offset_score) reached its alarm at
  /// some frame so far.
  bool time_offset_seen() const { return td_seen_; }
  /// A drift of the gyro bias seen during a rest window at initialization [rad/s^2].
  void set_initial_gyro_drift(const Vec3& rate) { init_drift_ = rate; }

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
  struct Correction {
    Vec3 dtheta, dv;
    double dt, dP_theta, dP_v;
  };
  void judge_sensor(Sensor& s, const Vec3& x, bool implausible, double spike_thr,
                    double clip_min, bool& drop);
  void push_noise(Sensor& s, const Vec3& x);
  void push_step(Sensor& s, const Vec3& x, TimeNs t_ns);
  /// Forgets the step fit's samples (after a gap, a rescaled or a dropped sample).
  static void reset_step(Sensor& s);
  /// The bias kind of a sensor at t_ns: a step if one was found in its samples lately.
  FaultKind bias_kind(const Sensor& s, TimeNs t_ns) const;
  void set(int stream, double p, FaultKind kind, Verdicts& inst) const;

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
  std::deque<Correction> corr_;
  Vec3 gyro_rate_err_ = Vec3::Zero(), accel_err_ = Vec3::Zero();
  Vec3 init_drift_ = Vec3::Zero();
  TimeNs init_t_ = 0;
  bool have_init_t_ = false;
  // Gain episode: consecutive implausible samples start it; the gain is the mean |a| / g of
  // its scaled samples; it ends after kGainEndRun samples closer to gain 1.
  int implausible_run_ = 0;
  bool gain_active_ = false, gain_in_frame_ = false;
  double gain_sum_ = 0.0;
  int gain_n_ = 0, gain_normal_run_ = 0, n_gain_ = 0;
  std::deque<std::pair<int, int>> gates_;  ///< (used, gated) of the last frames
  double gate_p_ = 0.0;
  std::array<double, 2> obs_level_{0.0, 0.0};
  std::array<double, 2> mean_level_{0.0, 0.0};     ///< running mean intensity (images)
  std::array<double, 2> sharp_level_{0.0, 0.0};    ///< running sharpness (images)
  std::array<int, 2> drop_run_{0, 0};  ///< consecutive frames without observations
  std::deque<double> frame_dt_;        ///< spacings of the last frames [s]
  double dtd_s_ = 0.0, td_sigma_s_ = 0.0;  ///< time offset estimate (set_time_offset)
  /// Time-offset evidence: the frame's score and information (set_offset_score), their sums
  /// over the window (exponentially forgotten), and whether the alarm was reached.
  double score_g_ = 0.0, score_info_ = 0.0;
  double sum_g_ = 0.0, sum_info_ = 0.0;
  bool td_seen_ = false;
  TimeNs quiet_since_ = 0;  ///< the first frame after the last other verdict
  bool have_quiet_ = false;
  bool camera_suspect_ = false;        ///< a camera verdict at p >= 0.5 (this frame)
  std::array<std::unordered_map<std::uint64_t, Vec2>, 2> prev_uv_;
  Verdicts imu_inst_{};
  Verdicts v_{};
};

}  // namespace vifault::vio
