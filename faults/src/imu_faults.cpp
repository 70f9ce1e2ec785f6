// The IMU fault types (docs/faults.md): one descriptor each.
#include "vifault/faults/imu_faults.hpp"

#include <algorithm>
#include <cmath>

#include "fault_descriptor.hpp"

namespace vifault::faults {

namespace {

/// Calls f(sample) for every sample inside the fault's window.
template <class F>
void for_window(ImuStream& s, F f) {
  for (auto& x : s.samples)
    if (s.window.contains(x.idx)) f(x);
}

/// Removes the samples for which `remove(x)` holds, logging `action` for each.
template <class F>
void remove_samples(ImuStream& s, const char* action, F remove) {
  std::vector<TaggedImuSample> kept;
  kept.reserve(s.samples.size());
  for (auto& x : s.samples) {
    if (remove(x, kept)) {
      s.log(x, action);
    } else {
      kept.push_back(x);
    }
  }
  s.samples.swap(kept);
}

/// After a time fault: removes the samples whose time does not increase (or is negative).
void enforce_order(ImuStream& s) {
  remove_samples(s, "removed_out_of_order", [](const TaggedImuSample& x, const auto& kept) {
    return (!kept.empty() && x.s.t_ns <= kept.back().s.t_ns) || x.s.t_ns < 0;
  });
}

void shift_times(ImuStream& s, const std::function<TimeNs(const TaggedImuSample&)>& shift) {
  for_window(s, [&](TaggedImuSample& x) {
    const TimeNs d = shift(x);
    x.s.t_ns += d;
    s.log(x, shifted(d));
  });
  enforce_order(s);
}

Vec3 random_unit(Rng& rng) {
  for (;;) {
    const Vec3 v(rng.gaussian(), rng.gaussian(), rng.gaussian());
    const double n = v.norm();
    if (n > 1e-12) return v / n;
  }
}

void sensors_json(const ImuSensors& s, Json& o) {
  Json a = Json::array();
  if (s.gyro) a.push_back("gyro");
  if (s.accel) a.push_back("accel");
  o["sensors"] = a;
}

Json vec_json(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

/// The bias faults: a per-axis gyro and accel term (a number or [x, y, z], at least one of the
/// two given) added inside the window; a ramp multiplies it by the time since the fault's start.
template <class P>
FaultDescriptor bias_fault(const char* name, const char* gyro_key, Vec3 P::*gyro,
                           const char* accel_key, Vec3 P::*accel, const std::string& what,
                           const char* action, bool ramp) {
  FaultDescriptor d;
  d.name = name;
  d.stream = StreamKind::kImu;
  d.keys = {"streams", gyro_key, accel_key};
  d.parse = [=](JsonReader& r, Problems& p, const FaultSpec&, FaultParams& v) {
    P& f = std::get<P>(v);
    p.run([&] { get_vec3(r, gyro_key, f.*gyro); });
    p.run([&] { get_vec3(r, accel_key, f.*accel); });
    p.run([&] {
      if (!r.has(gyro_key) && !r.has(accel_key)) r.fail(gyro_key, what);
    });
  };
  d.to_json = [=](const FaultParams& v, Json& o) {
    const P& f = std::get<P>(v);
    o[gyro_key] = vec_json(f.*gyro);
    o[accel_key] = vec_json(f.*accel);
  };
  d.apply_imu = [=](const FaultParams& v, ImuStream& s) {
    const P& f = std::get<P>(v);
    for_window(s, [&](TaggedImuSample& x) {
      if (ramp) {
        const double dt_s = ns_to_s(x.t_nom - s.window.t_start_ns);
        x.s.omega_B += f.*gyro * dt_s;
        x.s.a_B += f.*accel * dt_s;
      } else {
        x.s.omega_B += f.*gyro;
        x.s.a_B += f.*accel;
      }
      s.log(x, action);
    });
  };
  return d;
}

}  // namespace

const FaultDescriptor& ImuNoiseFault::descriptor() {
  static const FaultDescriptor d = describe<ImuNoiseFault>({
      .name = "imu_noise",
      .stream = StreamKind::kImu,
      .keys = {"streams", "factor", "sensors"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, ImuNoiseFault& f) {
            p.run([&] {
              require(r, "factor", "total noise std / nominal std (>= 1)");
              r.get("factor", f.factor);
              if (!(f.factor >= 1.0))
                r.fail("factor", "expected >= 1 (total std = factor x nominal)");
            });
            p.run([&] { parse_sensors(r, f.sensors); });
          },
      .to_json =
          [](const ImuNoiseFault& f, Json& o) {
            o["factor"] = f.factor;
            sensors_json(f.sensors, o);
          },
      // Total per-sample std = factor * nominal, nominal = density * sqrt(rate) (white noise
      // discretised at the IMU rate): extra std = nominal * sqrt(factor^2 - 1).
      .apply_imu =
          [](const ImuNoiseFault& f, ImuStream& s) {
            const double rate_sqrt = std::sqrt(s.calib.rate_hz);
            const double extra = std::sqrt(f.factor * f.factor - 1.0);
            const double sg = s.calib.noise.gyro_noise_density * rate_sqrt * extra;
            const double sa = s.calib.noise.accel_noise_density * rate_sqrt * extra;
            for_window(s, [&](TaggedImuSample& x) {
              Rng rng = indexed_rng(s.key, x.idx);
              const Vec3 ng(rng.gaussian(), rng.gaussian(), rng.gaussian());
              const Vec3 na(rng.gaussian(), rng.gaussian(), rng.gaussian());
              if (f.sensors.gyro) x.s.omega_B += sg * ng;
              if (f.sensors.accel) x.s.a_B += sa * na;
              s.log(x, "noise");
            });
          },
  });
  return d;
}

const FaultDescriptor& ImuScale::descriptor() {
  static const FaultDescriptor d = describe<ImuScale>({
      .name = "imu_scale",
      .stream = StreamKind::kImu,
      .keys = {"streams", "factor", "sensors"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, ImuScale& f) {
            p.run([&] {
              require(r, "factor", "the gain applied to the measurements");
              r.get("factor", f.factor);
            });
            p.run([&] { parse_sensors(r, f.sensors); });
          },
      .to_json =
          [](const ImuScale& f, Json& o) {
            o["factor"] = f.factor;
            sensors_json(f.sensors, o);
          },
      .apply_imu =
          [](const ImuScale& f, ImuStream& s) {
            for_window(s, [&](TaggedImuSample& x) {
              if (f.sensors.gyro) x.s.omega_B *= f.factor;
              if (f.sensors.accel) x.s.a_B *= f.factor;
              s.log(x, "scaled");
            });
          },
  });
  return d;
}

const FaultDescriptor& ImuDropout::descriptor() {
  static const FaultDescriptor d = describe<ImuDropout>({
      .name = "imu_dropout",
      .stream = StreamKind::kImu,
      .keys = {"streams"},
      .apply_imu =
          [](const ImuDropout&, ImuStream& s) {
            remove_samples(s, "removed", [&](const TaggedImuSample& x, const auto&) {
              return s.window.contains(x.idx);
            });
          },
  });
  return d;
}

const FaultDescriptor& ImuBiasDrift::descriptor() {
  static const FaultDescriptor d = bias_fault(
      "imu_bias_drift", "gyro_rate", &ImuBiasDrift::gyro_rate, "accel_rate",
      &ImuBiasDrift::accel_rate, "give 'gyro_rate' [rad/s^2] and/or 'accel_rate' [m/s^3]",
      "bias_drift", /*ramp=*/true);
  return d;
}

const FaultDescriptor& ImuSaturation::descriptor() {
  static const FaultDescriptor d = describe<ImuSaturation>({
      .name = "imu_saturation",
      .stream = StreamKind::kImu,
      .keys = {"streams", "gyro_limit", "accel_limit"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, ImuSaturation& f) {
            p.run([&] {
              r.get("gyro_limit", f.gyro_limit);
              if (r.has("gyro_limit") && !(f.gyro_limit > 0.0))
                r.fail("gyro_limit", "expected > 0 [rad/s]");
            });
            p.run([&] {
              r.get("accel_limit", f.accel_limit);
              if (r.has("accel_limit") && !(f.accel_limit > 0.0))
                r.fail("accel_limit", "expected > 0 [m/s^2]");
            });
            p.run([&] {
              if (!r.has("gyro_limit") && !r.has("accel_limit"))
                r.fail("gyro_limit", "give 'gyro_limit' [rad/s] and/or 'accel_limit' [m/s^2]");
            });
          },
      .to_json =
          [](const ImuSaturation& f, Json& o) {
            o["gyro_limit"] = f.gyro_limit;
            o["accel_limit"] = f.accel_limit;
          },
      .apply_imu =
          [](const ImuSaturation& f, ImuStream& s) {
            for_window(s, [&](TaggedImuSample& x) {
              bool clipped = false;
              auto clip = [&](Vec3& v, double lim) {
                if (!(lim > 0.0)) return;
                for (int a = 0; a < 3; ++a) {
                  const double c = std::clamp(v[a], -lim, lim);
                  if (c != v[a]) clipped = true;
                  v[a] = c;
                }
              };
              clip(x.s.omega_B, f.gyro_limit);
              clip(x.s.a_B, f.accel_limit);
              if (clipped) s.log(x, "clipped");
            });
          },
  });
  return d;
}

const FaultDescriptor& ImuSpike::descriptor() {
  static const FaultDescriptor d = describe<ImuSpike>({
      .name = "imu_spike",
      .stream = StreamKind::kImu,
      .keys = {"streams", "probability", "gyro_magnitude", "accel_magnitude"},
      .parse =
          [](JsonReader& r, Problems& p, const FaultSpec&, ImuSpike& f) {
            p.run([&] {
              require(r, "probability", "the spike probability per sample in [0, 1]");
              r.get_in("probability", f.probability, 0.0, 1.0);
            });
            p.run([&] {
              r.get("gyro_magnitude", f.gyro_magnitude);
              if (f.gyro_magnitude < 0.0) r.fail("gyro_magnitude", "expected >= 0 [rad/s]");
            });
            p.run([&] {
              r.get("accel_magnitude", f.accel_magnitude);
              if (f.accel_magnitude < 0.0) r.fail("accel_magnitude", "expected >= 0 [m/s^2]");
            });
            p.run([&] {
              if (!r.has("gyro_magnitude") && !r.has("accel_magnitude"))
                r.fail("gyro_magnitude",
                       "give 'gyro_magnitude' [rad/s] and/or 'accel_magnitude' [m/s^2]");
            });
          },
      .to_json =
          [](const ImuSpike& f, Json& o) {
            o["probability"] = f.probability;
            o["gyro_magnitude"] = f.gyro_magnitude;
            o["accel_magnitude"] = f.accel_magnitude;
          },
      .apply_imu =
          [](const ImuSpike& f, ImuStream& s) {
            for_window(s, [&](TaggedImuSample& x) {
              Rng rng = indexed_rng(s.key, x.idx);
              if (!rng.bernoulli(f.probability)) return;
              const Vec3 dg = random_unit(rng);
              const Vec3 da = random_unit(rng);
              x.s.omega_B += f.gyro_magnitude * dg;
              x.s.a_B += f.accel_magnitude * da;
              s.log(x, "spike");
            });
          },
  });
  return d;
}

const FaultDescriptor& ImuFreeze::descriptor() {
  static const FaultDescriptor d = describe<ImuFreeze>({
      .name = "imu_freeze",
      .stream = StreamKind::kImu,
      .keys = {"streams", "sensors"},
      .parse = [](JsonReader& r, Problems& p, const FaultSpec&,
                  ImuFreeze& f) { p.run([&] { parse_sensors(r, f.sensors); }); },
      .to_json = [](const ImuFreeze& f, Json& o) { sensors_json(f.sensors, o); },
      .apply_imu =
          [](const ImuFreeze& f, ImuStream& s) {
            const TaggedImuSample* held = nullptr;
            for (auto& x : s.samples) {
              if (x.idx < s.window.first) {
                held = &x;
                continue;
              }
              if (!s.window.contains(x.idx)) continue;
              if (!held) {  // nothing before the window: the first sample in it is held
                held = &x;
                continue;
              }
              if (f.sensors.gyro) x.s.omega_B = held->s.omega_B;
              if (f.sensors.accel) x.s.a_B = held->s.a_B;
              s.log(x, "frozen");
            }
          },
  });
  return d;
}

const FaultDescriptor& ImuBiasStep::descriptor() {
  static const FaultDescriptor d = bias_fault(
      "imu_bias_step", "gyro_offset", &ImuBiasStep::gyro_offset, "accel_offset",
      &ImuBiasStep::accel_offset, "give 'gyro_offset' [rad/s] and/or 'accel_offset' [m/s^2]",
      "bias_step", /*ramp=*/false);
  return d;
}

const FaultDescriptor& ImuTimeOffset::descriptor() {
  static const FaultDescriptor d = describe<ImuTimeOffset>({
      .name = "imu_time_offset",
      .stream = StreamKind::kImu,
      .keys = {"streams", "offset_s"},
      .parse = [](JsonReader& r, Problems& p, const FaultSpec&,
                  ImuTimeOffset& f) { parse_time_offset(r, p, f.offset_s); },
      .to_json = [](const ImuTimeOffset& f, Json& o) { o["offset_s"] = f.offset_s; },
      .apply_imu =
          [](const ImuTimeOffset& f, ImuStream& s) {
            const TimeNs shift = s_to_ns(f.offset_s);
            shift_times(s, [shift](const TaggedImuSample&) { return shift; });
          },
  });
  return d;
}

const FaultDescriptor& ImuJitter::descriptor() {
  static const FaultDescriptor d = describe<ImuJitter>({
      .name = "imu_jitter",
      .stream = StreamKind::kImu,
      .keys = {"streams", "sigma_s"},
      .parse = [](JsonReader& r, Problems& p, const FaultSpec&,
                  ImuJitter& f) { parse_jitter(r, p, f.sigma_s); },
      .to_json = [](const ImuJitter& f, Json& o) { o["sigma_s"] = f.sigma_s; },
      .apply_imu =
          [](const ImuJitter& f, ImuStream& s) {
            shift_times(s, [&](const TaggedImuSample& x) {
              Rng rng = indexed_rng(s.key, x.idx);
              return jitter_ns(rng, f.sigma_s,
                               neighbour_gap(s.nominal_t, static_cast<std::size_t>(x.idx)));
            });
          },
  });
  return d;
}

}  // namespace vifault::faults
