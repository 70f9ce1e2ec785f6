#include "vifault/vio/monitor.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "vifault/core/error.hpp"

namespace vifault::vio {

namespace {

/// Calls f(field, key) for every number of the config, in the order of the JSON keys.
template <class C, class F>
void for_each_number(C& c, F f) {
  f(c.max_dynamic_accel, "max_dynamic_accel");
  f(c.max_gyro_rate, "max_gyro_rate");
  f(c.spike_gyro, "spike_gyro");
  f(c.spike_accel, "spike_accel");
  f(c.clip_min_gyro, "clip_min_gyro");
  f(c.clip_min_accel, "clip_min_accel");
  f(c.noise_window_s, "noise_window_s");
  f(c.noise_alarm_ratio, "noise_alarm_ratio");
  f(c.gap_periods, "gap_periods");
  f(c.timestamp_tolerance, "timestamp_tolerance");
  f(c.jitter_alarm_fraction, "jitter_alarm_fraction");
  f(c.frame_time_tolerance_s, "frame_time_tolerance_s");
  f(c.bias_window_s, "bias_window_s");
  f(c.bias_warmup_s, "bias_warmup_s");
  f(c.bias_alarm_z, "bias_alarm_z");
  f(c.gyro_bias_floor, "gyro_bias_floor");
  f(c.accel_bias_floor, "accel_bias_floor");
  f(c.bias_inflation_gain, "bias_inflation_gain");
  f(c.gate_alarm_fraction, "gate_alarm_fraction");
  f(c.gate_inflation_sigma, "gate_inflation_sigma");
  f(c.min_obs_fraction, "min_obs_fraction");
  f(c.desync_rejected_fraction, "desync_rejected_fraction");
  f(c.image_noise_alarm_dn, "image_noise_alarm_dn");
  f(c.blur_alarm_ratio, "blur_alarm_ratio");
  f(c.smooth_cells_alarm, "smooth_cells_alarm");
  f(c.freeze_max_motion_px, "freeze_max_motion_px");
  f(c.freeze_min_motion_px, "freeze_min_motion_px");
  f(c.time_offset_alarm_s, "time_offset_alarm_s");
  f(c.time_offset_window_s, "time_offset_window_s");
  f(c.time_offset_alarm_z, "time_offset_alarm_z");
  f(c.time_offset_hold_s, "time_offset_hold_s");
  f(c.step_half_window_s, "step_half_window_s");
  f(c.step_alarm_z, "step_alarm_z");
  f(c.step_memory_s, "step_memory_s");
  f(c.decay, "decay");
}

}  // namespace

std::vector<std::string> ResilienceConfig::validate() const {
  std::vector<std::string> e;
  for_each_number(*this, [&](double v, const char* k) {
    if (!(v > 0.0) || !std::isfinite(v)) e.push_back(std::string(k) + " must be > 0");
  });
  if (!(noise_alarm_ratio > 1.0)) e.push_back("noise_alarm_ratio must be > 1");
  if (!(bias_alarm_z > 1.0)) e.push_back("bias_alarm_z must be > 1");
  if (gate_window < 2 || gate_window > 200) e.push_back("gate_window must be in [2, 200]");
  if (!(gate_alarm_fraction < 1.0)) e.push_back("gate_alarm_fraction must be < 1");
  if (!(gap_periods > 1.0)) e.push_back("gap_periods must be > 1");
  if (!(timestamp_tolerance < 1.0)) e.push_back("timestamp_tolerance must be < 1");
  if (!(jitter_alarm_fraction <= 1.0)) e.push_back("jitter_alarm_fraction must be <= 1");
  if (!(min_obs_fraction < 1.0)) e.push_back("min_obs_fraction must be < 1");
  if (!(desync_rejected_fraction < 1.0)) e.push_back("desync_rejected_fraction must be < 1");
  if (!(blur_alarm_ratio < 1.0)) e.push_back("blur_alarm_ratio must be < 1");
  if (!(smooth_cells_alarm <= 1.0)) e.push_back("smooth_cells_alarm must be <= 1");
  if (!(decay < 1.0)) e.push_back("decay must be < 1");
  if (!(freeze_min_motion_px > freeze_max_motion_px))
    e.push_back("freeze_min_motion_px must be > freeze_max_motion_px");
  return e;
}

ResilienceConfig parse_resilience_config(const Json& j, const std::string& source) {
  ResilienceConfig c;
  JsonReader r(j, source, "resilience");
  r.get("mitigation", c.mitigation);
  r.get("estimate_time_offset", c.estimate_time_offset);
  r.get_in("gate_window", c.gate_window, 2, 200);
  for_each_number(c, [&](double& v, const char* k) { r.get(k, v); });
  r.finish();
  const auto errs = c.validate();
  if (!errs.empty()) {
    std::ostringstream os;
    os << source << ": invalid resilience config:";
    for (const auto& s : errs) os << " " << s << ";";
    throw InputError(os.str());
  }
  return c;
}

Json to_json(const ResilienceConfig& c) {
  Json j;
  j["mitigation"] = c.mitigation;
  j["estimate_time_offset"] = c.estimate_time_offset;
  j["gate_window"] = c.gate_window;
  for_each_number(c, [&](double v, const char* k) { j[k] = v; });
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
