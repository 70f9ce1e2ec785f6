#include "initializer.hpp"

#include <limits>

#include "feature_model.hpp"
#include "vifault/vio/health.hpp"

namespace vifault::vio {

Initializer::Initializer(const InitOptions& o, const Rig& rig, const ImuCalib& calib)
    : opt_(o), rig_(rig), calib_(calib) {}

void Initializer::clear() {
  frames_.clear();
  still_.clear();
}

std::optional<InitStart> Initializer::try_start(const FrameObservations& f,
                                                const std::deque<ImuSample>& imu,
                                                TimeNs t_first_frame_ns, const ImuState* lost,
                                                bool fit_gyro_drift) {
  if (opt_.policy != InitPolicy::kDynamic) {
    if (auto s = try_rest(f, imu, t_first_frame_ns, lost != nullptr, fit_gyro_drift)) return s;
  }
  if (opt_.policy != InitPolicy::kStatic) return try_dynamic(f, imu, lost);
  return std::nullopt;
}

std::optional<InitStart> Initializer::try_rest(const FrameObservations& f,
                                               const std::deque<ImuSample>& imu,
                                               TimeNs t_first_frame_ns, bool recovering,
                                               bool fit_gyro_drift) {
  InitOptions o = opt_;
  if (recovering) o.static_init_timeout_s = 0.0;
  bool forced = false;
  InitStart s;
  if (auto x = initial_state(imu, f.t_ns, t_first_frame_ns, o, calib_, forced,
                             fit_gyro_drift ? &s.gyro_drift : nullptr)) {
    s.x = *x;
    s.P = initial_covariance(opt_.init_sigma);
    s.from_rest = true;
    if (forced) s.flags |= kFlagForcedInit;
    return s;
  }
  if (opt_.policy == InitPolicy::kAuto && still_at_rest(f)) {
    // The cameras see rest where the IMU did not (vibration): the IMU's means still give
    // gravity and the gyro bias; only its variance tests are lifted.
    o.static_rest_multiple = std::numeric_limits<double>::infinity();
    if (auto x = static_initialize(imu, f.t_ns, o, calib_)) {
      s.x = *x;
      s.P = initial_covariance(opt_.init_sigma);
      s.flags |= kFlagStillInit;
      return s;
    }
  }
  return std::nullopt;
}

bool Initializer::still_at_rest(const FrameObservations& f) {
  still_.push_back(make_still_frame(f));
  while (still_.size() > 1 && f.t_ns - still_.front().t_ns > s_to_ns(opt_.dynamic_window_s))
    still_.pop_front();
  return still_test(still_, f.t_ns, opt_).still;
}

std::optional<InitStart> Initializer::try_dynamic(const FrameObservations& f,
                                                  const std::deque<ImuSample>& imu,
                                                  const ImuState* lost) {
  frames_.push_back(make_init_frame(f, rig_, opt_));
  // Frames older than the window (and a frame) are not needed.
  while (frames_.size() > 2 && ns_to_s(f.t_ns - frames_[1].t_ns) >= opt_.dynamic_window_s)
    frames_.pop_front();
  if (opt_.policy == InitPolicy::kAuto) {
    // The alignment only once the rest test has a full window and fails it: at rest the
    // static initializer starts the filter.
    const RestTest rest = rest_test(imu, f.t_ns, opt_, calib_, opt_.static_rest_multiple);
    if (!rest.enough_samples || rest.at_rest) return std::nullopt;
  }
  DynamicInitResult r;
  if (dynamic_initialize(frames_, imu, rig_, opt_, calib_, r) != DynamicInitStatus::kOk)
    return std::nullopt;
  InitStart s;
  s.x = r.state;
  s.P = r.P;
  s.flags = kFlagDynamicInit;
  if (lost) s.gap_W = r.v_start_W * ns_to_s(r.t_start_ns - lost->t_ns);
  return s;
}

}  // namespace vifault::vio
