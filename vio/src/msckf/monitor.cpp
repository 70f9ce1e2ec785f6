#include "vifault/vio/monitor.hpp"

#include <cmath>
#include <cstdio>

#include "vifault/core/config_keys.hpp"
#include "vifault/core/error.hpp"

namespace vifault::vio {

namespace {

/// Every key of ResilienceConfig, in the order of to_json. Every number is positive and
/// finite; ratios that compare with 1 say so.
const ConfigKeys<ResilienceConfig>& resilience_keys() {
  using C = ResilienceConfig;
  const Bounds pos = Bounds::positive().finite_only();
  const Bounds share = Bounds::in_open(0.0, 1.0);       // a fraction below 1
  const Bounds upto1 = Bounds::above_to(0.0, 1.0);      // a fraction up to 1
  const Bounds above1 = Bounds::above(1.0).finite_only();
  static const ConfigKeys<C> keys = [&] {
    ConfigKeys<C> k;
    k.flag("mitigation", &C::mitigation)
        .flag("estimate_time_offset", &C::estimate_time_offset)
        .integer("gate_window", &C::gate_window, Bounds::in(2, 200))
        .number("max_dynamic_accel", &C::max_dynamic_accel, pos, "m/s^2")
        .number("max_gyro_rate", &C::max_gyro_rate, pos, "rad/s")
        .number("spike_gyro", &C::spike_gyro, pos, "rad/s")
        .number("spike_accel", &C::spike_accel, pos, "m/s^2")
        .number("clip_min_gyro", &C::clip_min_gyro, pos, "rad/s")
        .number("clip_min_accel", &C::clip_min_accel, pos, "m/s^2")
        .number("noise_window_s", &C::noise_window_s, pos, "s")
        .number("noise_alarm_ratio", &C::noise_alarm_ratio, above1)
        .number("gap_periods", &C::gap_periods, above1)
        .number("timestamp_tolerance", &C::timestamp_tolerance, share)
        .number("jitter_alarm_fraction", &C::jitter_alarm_fraction, upto1)
        .number("frame_time_tolerance_s", &C::frame_time_tolerance_s, pos, "s")
        .number("bias_window_s", &C::bias_window_s, pos, "s")
        .number("bias_warmup_s", &C::bias_warmup_s, pos, "s")
        .number("bias_alarm_z", &C::bias_alarm_z, above1)
        .number("gyro_bias_floor", &C::gyro_bias_floor, pos, "rad/s")
        .number("accel_bias_floor", &C::accel_bias_floor, pos, "m/s^2")
        .number("bias_inflation_gain", &C::bias_inflation_gain, pos)
        .number("gate_alarm_fraction", &C::gate_alarm_fraction, share)
        .number("gate_inflation_sigma", &C::gate_inflation_sigma, pos, "rad, rad/s")
        .number("min_obs_fraction", &C::min_obs_fraction, share)
        .number("desync_rejected_fraction", &C::desync_rejected_fraction, share)
        .number("image_noise_alarm_dn", &C::image_noise_alarm_dn, pos, "DN")
        .number("blur_alarm_ratio", &C::blur_alarm_ratio, share)
        .number("smooth_cells_alarm", &C::smooth_cells_alarm, upto1)
        .number("freeze_max_motion_px", &C::freeze_max_motion_px, pos, "px")
        .number("freeze_min_motion_px", &C::freeze_min_motion_px, pos, "px")
        .number("time_offset_alarm_s", &C::time_offset_alarm_s, pos, "s")
        .number("time_offset_window_s", &C::time_offset_window_s, pos, "s")
        .number("time_offset_alarm_z", &C::time_offset_alarm_z, pos)
        .number("time_offset_hold_s", &C::time_offset_hold_s, pos, "s")
        .number("step_half_window_s", &C::step_half_window_s, pos, "s")
        .number("step_alarm_z", &C::step_alarm_z, pos)
        .number("step_memory_s", &C::step_memory_s, pos, "s")
        .number("decay", &C::decay, share);
    return k;
  }();
  return keys;
}

}  // namespace

std::vector<std::string> ResilienceConfig::validate() const {
  std::vector<std::string> e;
  resilience_keys().check(*this, e);
  if (!(freeze_min_motion_px > freeze_max_motion_px))
    e.push_back("freeze_min_motion_px must be > freeze_max_motion_px");
  return e;
}

ResilienceConfig parse_resilience_config(const Json& j, const std::string& source) {
  ResilienceConfig c;
  JsonReader r(j, source, "resilience");
  resilience_keys().read(r, c);
  r.finish();
  throw_if_invalid(c.validate(), source, "resilience config");
  return c;
}

Json to_json(const ResilienceConfig& c) {
  Json j;
  resilience_keys().write(c, j);
  return j;
}

const char* stream_name(int stream) {
  static const char* const names[kNumStreams] = {"cam0", "cam1", "gyro", "accel"};
  return stream >= 0 && stream < kNumStreams ? names[stream] : "unknown";
}

const char* fault_kind_name(FaultKind k) {
  switch (k) {
    case FaultKind::kNone: return "";
    case FaultKind::kUnknown: return "unknown";
    case FaultKind::kImuDropout: return "imu_dropout";
    case FaultKind::kImuJitter: return "imu_jitter";
    case FaultKind::kImuFreeze: return "imu_freeze";
    case FaultKind::kImuSaturation: return "imu_saturation";
    case FaultKind::kImuScale: return "imu_scale";
    case FaultKind::kImuSpike: return "imu_spike";
    case FaultKind::kImuNoise: return "imu_noise";
    case FaultKind::kImuBiasDrift: return "imu_bias_drift";
    case FaultKind::kCameraDrop: return "camera_drop";
    case FaultKind::kCameraFreeze: return "camera_freeze";
    case FaultKind::kCameraOcclusion: return "camera_occlusion";
    case FaultKind::kCameraNoise: return "camera_noise";
    case FaultKind::kCameraRandomDrop: return "camera_random_drop";
    case FaultKind::kCameraExposure: return "camera_exposure";
    case FaultKind::kCameraDesync: return "camera_desync";
    case FaultKind::kCameraJitter: return "camera_jitter";
    case FaultKind::kCameraBlur: return "camera_blur";
    case FaultKind::kCameraTimeOffset: return "camera_time_offset";
    case FaultKind::kImuBiasStep: return "imu_bias_step";
  }
  return "unknown";
}

FaultKind fault_kind_from_name(std::string_view name) {
  for (int k = 0; k < kFaultKindCount; ++k)
    if (name == fault_kind_name(static_cast<FaultKind>(k))) return static_cast<FaultKind>(k);
  return FaultKind::kUnknown;
}

std::string detections_csv(const std::vector<TimeNs>& t_ns, const std::vector<Verdicts>& v) {
  std::string out = "t_ns,stream,event,kind,confidence\n";
  if (t_ns.empty() || t_ns.size() != v.size()) return out;
  char buf[160];
  auto row = [&](TimeNs t, const char* stream, const char* event, const char* kind, double p) {
    std::snprintf(buf, sizeof buf, "%lld,%s,%s,%s,%.3f\n", static_cast<long long>(t), stream,
                  event, kind, p);
    out += buf;
  };
  // Each interval is named by its dominant kind: the kind whose verdicts sum to the most p over
  // the interval's frames (the first such on a tie). A fault whose first frame looks like
  // another (a desync's first late frame is a repeated one) is named by what follows.
  constexpr std::size_t kKinds = static_cast<std::size_t>(kFaultKindCount);
  std::array<std::vector<FaultKind>, kNumStreams> interval_kind;
  for (int s = 0; s < kNumStreams; ++s) {
    std::array<double, kKinds> sum{};
    bool in = false;
    auto close = [&] {
      std::size_t best = 0;
      for (std::size_t k = 1; k < sum.size(); ++k)
        if (sum[k] > sum[best]) best = k;
      interval_kind[static_cast<std::size_t>(s)].push_back(static_cast<FaultKind>(best));
      sum.fill(0.0);
    };
    for (std::size_t i = 0; i < t_ns.size(); ++i) {
      const StreamVerdict& x = v[i][static_cast<std::size_t>(s)];
      if (detected(x)) {
        in = true;
        sum[static_cast<std::size_t>(x.kind)] += x.p;
      } else if (in) {
        in = false;
        close();
      }
    }
    if (in) close();
  }
  row(t_ns.front(), "all", "start", "", 0.0);
  std::array<bool, kNumStreams> open{};
  std::array<std::size_t, kNumStreams> next{};
  std::array<FaultKind, kNumStreams> open_kind{};  // an offset names its onset's kind
  for (std::size_t i = 0; i < t_ns.size(); ++i) {
    for (int s = 0; s < kNumStreams; ++s) {
      const StreamVerdict& x = v[i][static_cast<std::size_t>(s)];
      auto& o = open[static_cast<std::size_t>(s)];
      if (!o && detected(x)) {
        const FaultKind kind = interval_kind[static_cast<std::size_t>(s)][next[static_cast<std::size_t>(s)]++];
        row(t_ns[i], stream_name(s), "onset", fault_kind_name(kind), x.p);
        o = true;
        open_kind[static_cast<std::size_t>(s)] = kind;
      } else if (o && !detected(x)) {
        row(t_ns[i], stream_name(s), "offset", fault_kind_name(open_kind[static_cast<std::size_t>(s)]), x.p);
        o = false;
      }
    }
  }
  const TimeNs t_end = t_ns.back();
  for (int s = 0; s < kNumStreams; ++s)
    if (open[static_cast<std::size_t>(s)])
      row(t_end, stream_name(s), "offset", fault_kind_name(open_kind[static_cast<std::size_t>(s)]),
          v.back()[static_cast<std::size_t>(s)].p);
  row(t_end, "all", "end", "", 0.0);
  return out;
}

}  // namespace vifault::vio
