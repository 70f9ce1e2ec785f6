#include "vifault/faults/injector.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "image_ops.hpp"
#include "vifault/core/error.hpp"

namespace vifault::faults {

namespace {

constexpr std::uint64_t kCamSalt[2] = {0x6a09e667f3bcc908ULL, 0xbb67ae8584caa73bULL};
constexpr std::int64_t kStaticIndex = -1;  ///< "index" of draws made once per fault window

// A time-stamp jitter is clamped to +-kJitterClamp of the smaller gap to the neighbours, so
// jitter alone never reorders samples.
constexpr double kJitterClamp = 0.45;

TimeNs neighbour_gap(const std::vector<TimeNs>& t, std::size_t i) {
  TimeNs g = std::numeric_limits<TimeNs>::max();
  if (i > 0) g = std::min(g, t[i] - t[i - 1]);
  if (i + 1 < t.size()) g = std::min(g, t[i + 1] - t[i]);
  return g == std::numeric_limits<TimeNs>::max() ? TimeNs{1000000000} : g;
}

TimeNs jitter_ns(Rng& rng, double sigma_s, TimeNs gap_ns) {
  const double d = sigma_s * 1e9 * rng.gaussian();
  const double lim = kJitterClamp * static_cast<double>(gap_ns);
  return static_cast<TimeNs>(std::llround(std::clamp(d, -lim, lim)));
}

std::string shifted(TimeNs d) { return "shifted_ns=" + std::to_string(d); }

Vec3 random_unit(Rng& rng) {
  for (;;) {
    const Vec3 v(rng.gaussian(), rng.gaussian(), rng.gaussian());
    const double n = v.norm();
    if (n > 1e-12) return v / n;
  }
}

}  // namespace

const char* to_string(EventStream s) {
  switch (s) {
    case EventStream::kCam0: return "cam0";
    case EventStream::kCam1: return "cam1";
    case EventStream::kImu: return "imu";
  }
  return "?";
}

Rng indexed_rng(std::uint64_t key, std::int64_t index) {
  std::uint64_t s = key ^ (0xd1b54a32d192ed03ULL * (static_cast<std::uint64_t>(index) + 2));
  return Rng(splitmix64(s));
}

FaultInjector::FaultInjector(FaultPlan plan, std::vector<TimeNs> cam_t_ns,
                             std::vector<TimeNs> imu_t_ns, const ImuCalib& imu_calib,
                             const std::string& source)
    : plan_(std::move(plan)),
      cam_t_ns_(std::move(cam_t_ns)),
      imu_t_ns_(std::move(imu_t_ns)),
      imu_calib_(imu_calib) {
  windows_ = resolve_windows(plan_, cam_t_ns_, imu_t_ns_, source);
  const std::size_t nf = plan_.faults.size();
  keys_.resize(nf);
  cam_shift_ns_.resize(nf);
  cam_removed_.resize(nf);
  cam_state_.resize(nf);
  const std::size_t n = cam_t_ns_.size();
  std::vector<TimeNs> t_eff = cam_t_ns_;
  std::vector<char> alive(n, 1);
  for (std::size_t k = 0; k < nf; ++k) {
    const FaultSpec& f = plan_.faults[k];
    keys_[k] = Rng::stream(plan_.seed ^ f.seed, "fault." + f.id).next_u64();
    cam_state_[k].resize(2);
    if (f.type != FaultType::kCameraTimeOffset && f.type != FaultType::kCameraJitter) continue;
    // Camera time faults act on the nominal list in plan order; a frame whose new time does
    // not come after the previous surviving frame is removed by the fault that caused it.
    cam_shift_ns_[k].assign(n, 0);
    cam_removed_[k].assign(n, 0);
    const ResolvedWindow& w = windows_[k];
    for (auto i = w.first; i < w.last; ++i) {
      const auto u = static_cast<std::size_t>(i);
      if (f.type == FaultType::kCameraTimeOffset) {
        cam_shift_ns_[k][u] = s_to_ns(f.offset_s);
      } else {
        Rng rng = indexed_rng(keys_[k], i);
        cam_shift_ns_[k][u] = jitter_ns(rng, f.sigma_s, neighbour_gap(cam_t_ns_, u));
      }
      t_eff[u] += cam_shift_ns_[k][u];
    }
    TimeNs prev = std::numeric_limits<TimeNs>::min();
    for (std::size_t i = 0; i < n; ++i) {
      if (!alive[i]) continue;
      if (t_eff[i] <= prev || t_eff[i] < 0) {
        alive[i] = 0;
        cam_removed_[k][i] = 1;
      } else {
        prev = t_eff[i];
      }
    }
  }
  events_.reserve(1024);
}

FaultInjector FaultInjector::for_sequence(FaultPlan plan, const Sequence& seq,
                                          const std::string& source) {
  if (seq.cam0.t_ns != seq.cam1.t_ns) {
    std::size_t i = 0;
    while (i < seq.cam0.t_ns.size() && i < seq.cam1.t_ns.size() &&
           seq.cam0.t_ns[i] == seq.cam1.t_ns[i])
      ++i;
    throw InputError(seq.root.string() + ": cam0 and cam1 time stamps differ at row " +
                     std::to_string(i + 1) + " of data.csv (" + std::to_string(seq.cam0.t_ns.size()) +
                     " vs " + std::to_string(seq.cam1.t_ns.size()) +
                     " frames); fault injection needs synchronised stereo frames");
  }
  std::vector<TimeNs> imu_t;
  imu_t.reserve(seq.imu.size());
  for (const auto& m : seq.imu) imu_t.push_back(m.t_ns);
  return FaultInjector(std::move(plan), seq.cam0.t_ns, std::move(imu_t), seq.imu_calib, source);
}

void FaultInjector::log(TimeNs t_ns, EventStream s, std::int64_t index, std::size_t fault,
                        std::string action) {
  events_.push_back(FaultEvent{t_ns, s, index, static_cast<int>(fault), std::move(action)});
}

std::vector<ImuSample> FaultInjector::apply_imu(const std::vector<ImuSample>& imu) {
  if (imu.size() != imu_t_ns_.size())
    throw InputError("fault injection: apply_imu got " + std::to_string(imu.size()) +
                     " IMU samples, the plan was resolved on " + std::to_string(imu_t_ns_.size()));
  struct Tagged {
    ImuSample s;
    std::int64_t idx;
    TimeNs t_nom;
  };
  std::vector<Tagged> cur(imu.size());
  for (std::size_t i = 0; i < imu.size(); ++i) {
    if (imu[i].t_ns != imu_t_ns_[i])
      throw InputError("fault injection: IMU sample " + std::to_string(i) + " has time " +
                       std::to_string(imu[i].t_ns) + ", the plan was resolved on " +
                       std::to_string(imu_t_ns_[i]));
    cur[i] = Tagged{imu[i], static_cast<std::int64_t>(i), imu[i].t_ns};
  }
  imu_in_ = static_cast<std::int64_t>(imu.size());
  const double rate_sqrt = std::sqrt(imu_calib_.rate_hz);
  const EventStream S = EventStream::kImu;

  for (std::size_t k = 0; k < plan_.faults.size(); ++k) {
    const FaultSpec& f = plan_.faults[k];
    if (is_camera_fault(f.type)) continue;
    const ResolvedWindow& w = windows_[k];
    const std::uint64_t key = keys_[k];
    // Removes samples whose time does not increase, attributing them to fault k.
    auto enforce_order = [&] {
      std::vector<Tagged> kept;
      kept.reserve(cur.size());
      for (auto& x : cur) {
        if (!kept.empty() && x.s.t_ns <= kept.back().s.t_ns) {
          log(x.t_nom, S, x.idx, k, "removed_out_of_order");
        } else if (x.s.t_ns < 0) {
          log(x.t_nom, S, x.idx, k, "removed_out_of_order");
        } else {
          kept.push_back(x);
        }
      }
      cur.swap(kept);
    };
    switch (f.type) {
      case FaultType::kImuDropout: {
        std::vector<Tagged> kept;
        kept.reserve(cur.size());
        for (auto& x : cur) {
          if (w.contains(x.idx)) {
            log(x.t_nom, S, x.idx, k, "removed");
          } else {
            kept.push_back(x);
          }
        }
        cur.swap(kept);
        break;
      }
      case FaultType::kImuNoise: {
        // Total per-sample std = factor * nominal, nominal = density * sqrt(rate) (white noise
        // discretised at the IMU rate): extra std = nominal * sqrt(factor^2 - 1).
        const double extra = std::sqrt(f.factor * f.factor - 1.0);
        const double sg = imu_calib_.noise.gyro_noise_density * rate_sqrt * extra;
        const double sa = imu_calib_.noise.accel_noise_density * rate_sqrt * extra;
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
          Rng rng = indexed_rng(key, x.idx);
          const Vec3 ng(rng.gaussian(), rng.gaussian(), rng.gaussian());
          const Vec3 na(rng.gaussian(), rng.gaussian(), rng.gaussian());
          if (f.gyro) x.s.omega_B += sg * ng;
          if (f.accel) x.s.a_B += sa * na;
          log(x.t_nom, S, x.idx, k, "noise");
        }
        break;
      }
      case FaultType::kImuScale:
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
          if (f.gyro) x.s.omega_B *= f.factor;
          if (f.accel) x.s.a_B *= f.factor;
          log(x.t_nom, S, x.idx, k, "scaled");
        }
        break;
      case FaultType::kImuBiasDrift:
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
          const double dt_s = ns_to_s(x.t_nom - w.t_start_ns);
          x.s.omega_B += f.gyro_rate * dt_s;
          x.s.a_B += f.accel_rate * dt_s;
          log(x.t_nom, S, x.idx, k, "bias_drift");
        }
        break;
      case FaultType::kImuBiasStep:
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
          x.s.omega_B += f.gyro_offset;
          x.s.a_B += f.accel_offset;
          log(x.t_nom, S, x.idx, k, "bias_step");
        }
        break;
      case FaultType::kImuSaturation:
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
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
          if (clipped) log(x.t_nom, S, x.idx, k, "clipped");
        }
        break;
      case FaultType::kImuSpike:
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
          Rng rng = indexed_rng(key, x.idx);
          if (!rng.bernoulli(f.probability)) continue;
          const Vec3 dg = random_unit(rng);
          const Vec3 da = random_unit(rng);
          x.s.omega_B += f.gyro_magnitude * dg;
          x.s.a_B += f.accel_magnitude * da;
          log(x.t_nom, S, x.idx, k, "spike");
        }
        break;
      case FaultType::kImuFreeze: {
        const Tagged* held = nullptr;
        for (auto& x : cur) {
          if (x.idx < w.first) {
            held = &x;
            continue;
          }
          if (!w.contains(x.idx)) continue;
          if (!held) {  // nothing before the window: the first sample in it is held
            held = &x;
            continue;
          }
          if (f.gyro) x.s.omega_B = held->s.omega_B;
          if (f.accel) x.s.a_B = held->s.a_B;
          log(x.t_nom, S, x.idx, k, "frozen");
        }
        break;
      }
      case FaultType::kImuTimeOffset: {
        const TimeNs d = s_to_ns(f.offset_s);
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
          x.s.t_ns += d;
          log(x.t_nom, S, x.idx, k, shifted(d));
        }
        enforce_order();
        break;
      }
      case FaultType::kImuJitter:
        for (auto& x : cur) {
          if (!w.contains(x.idx)) continue;
          Rng rng = indexed_rng(key, x.idx);
          const TimeNs d =
              jitter_ns(rng, f.sigma_s, neighbour_gap(imu_t_ns_, static_cast<std::size_t>(x.idx)));
          x.s.t_ns += d;
          log(x.t_nom, S, x.idx, k, shifted(d));
        }
        enforce_order();
        break;
      default:
        break;
    }
  }
  std::vector<ImuSample> out;
  out.reserve(cur.size());
  for (const auto& x : cur) out.push_back(x.s);
  imu_out_ = static_cast<std::int64_t>(out.size());
  return out;
}

void FaultInjector::apply_frame(StereoFrame& frame, bool pixels) {
  const std::int64_t i = frame.index;
  if (i < 0 || i >= static_cast<std::int64_t>(cam_t_ns_.size()))
    throw InputError("fault injection: frame index " + std::to_string(i) +
                     " is outside the sequence (" + std::to_string(cam_t_ns_.size()) + " frames)");
  ++frames_in_;
  const TimeNs t_nom = cam_t_ns_[static_cast<std::size_t>(i)];
  cv::Mat* img[2] = {&frame.left, &frame.right};
  const EventStream es[2] = {EventStream::kCam0, EventStream::kCam1};

  for (std::size_t k = 0; k < plan_.faults.size(); ++k) {
    const FaultSpec& f = plan_.faults[k];
    if (!is_camera_fault(f.type)) continue;
    const ResolvedWindow& w = windows_[k];
    const std::uint64_t key = keys_[k];
    const auto u = static_cast<std::size_t>(i);

    if (f.type == FaultType::kCameraTimeOffset || f.type == FaultType::kCameraJitter) {
      if (cam_removed_[k][u]) {
        for (int c = 0; c < 2; ++c) {
          if (img[c]->empty()) continue;
          *img[c] = cv::Mat();
          log(t_nom, es[c], i, k, "dropped_out_of_order");
        }
      } else if (w.contains(i)) {
        const TimeNs d = cam_shift_ns_[k][u];
        frame.t_ns += d;
        for (int c = 0; c < 2; ++c)
          if (!img[c]->empty()) log(t_nom, es[c], i, k, shifted(d));
      }
      continue;
    }

    const bool sel[2] = {f.cam0, f.cam1};
    if (!w.contains(i)) {
      // Memory for freeze (the last frame before the window) and desync (recent frames).
      if (i < w.first) {
        for (int c = 0; c < 2; ++c) {
          if (!sel[c] || img[c]->empty()) continue;
          CamState& st = cam_state_[k][static_cast<std::size_t>(c)];
          if (f.type == FaultType::kCameraFreeze) {
            st.held = *img[c];
            st.has_held = true;
          } else if (f.type == FaultType::kCameraDesync) {
            st.history.emplace_back(i, *img[c]);
            while (!st.history.empty() && st.history.front().first < i - f.lag_frames)
              st.history.erase(st.history.begin());
          }
        }
      }
      continue;
    }

    // Whole-stereo-frame random drop: one draw per frame unless `independent`.
    bool drop_both = false;
    if (f.type == FaultType::kCameraRandomDrop && !f.independent) {
      Rng rng = indexed_rng(key, i);
      drop_both = rng.bernoulli(f.probability);
    }
    for (int c = 0; c < 2; ++c) {
      if (!sel[c] || img[c]->empty()) continue;
      cv::Mat& im = *img[c];
      CamState& st = cam_state_[k][static_cast<std::size_t>(c)];
      const std::uint64_t ckey = key ^ kCamSalt[c];
      switch (f.type) {
        case FaultType::kCameraDrop:
          im = cv::Mat();
          log(t_nom, es[c], i, k, "dropped");
          break;
        case FaultType::kCameraRandomDrop: {
          bool drop = drop_both;
          if (f.independent) {
            Rng rng = indexed_rng(ckey, i);
            drop = rng.bernoulli(f.probability);
          }
          if (drop) {
            im = cv::Mat();
            log(t_nom, es[c], i, k, "dropped");
          }
          break;
        }
        case FaultType::kCameraNoise:
          if (pixels) {
            Rng rng = indexed_rng(ckey, i);
            im = detail::add_gaussian_noise(im, f.sigma, rng);
          }
          log(t_nom, es[c], i, k, "noise");
          break;
        case FaultType::kCameraOcclusion:
          if (pixels) {
            if (f.per_frame || st.held.empty() || st.held.size() != im.size()) {
              Rng rng = indexed_rng(ckey, f.per_frame ? i : kStaticIndex);
              st.held = detail::occlusion_mask(im.cols, im.rows, f.fraction, f.blobs, rng);
            }
            im = detail::apply_occlusion(im, st.held, f.mode == "opaque", f.value, f.blur_sigma_px);
          }
          log(t_nom, es[c], i, k, "occluded");
          break;
        case FaultType::kCameraExposure:
          if (pixels) im = detail::apply_exposure(im, f.gain, f.offset);
          log(t_nom, es[c], i, k, "exposure");
          break;
        case FaultType::kCameraBlur:
          if (pixels) {
            if (st.held.empty())
              st.held = f.kernel == "motion" ? detail::motion_kernel(f.length_px, f.angle_deg)
                                             : detail::defocus_kernel(f.radius_px);
            im = detail::convolve(im, st.held);
          }
          log(t_nom, es[c], i, k, "blurred");
          break;
        case FaultType::kCameraFreeze:
          if (!st.has_held) {  // nothing before the window: the first frame in it is held
            st.held = im;
            st.has_held = true;
          } else {
            im = st.held;
            log(t_nom, es[c], i, k, "frozen");
          }
          break;
        case FaultType::kCameraDesync: {
          st.history.emplace_back(i, im);
          while (!st.history.empty() && st.history.front().first < i - f.lag_frames)
            st.history.erase(st.history.begin());
          const auto it = std::find_if(st.history.begin(), st.history.end(), [&](const auto& h) {
            return h.first == i - f.lag_frames;
          });
          if (it != st.history.end()) {
            im = it->second;
            log(t_nom, es[c], i, k, "delayed_frames=" + std::to_string(f.lag_frames));
          } else {
            im = cv::Mat();
            log(t_nom, es[c], i, k, "dropped_no_delayed_frame");
          }
          break;
        }
        default:
          break;
      }
    }
  }
  for (int c = 0; c < 2; ++c)
    if (!img[c]->empty()) ++frames_out_[c];
}

std::string FaultInjector::events_csv() const {
  std::vector<std::size_t> order(events_.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const FaultEvent& x = events_[a];
    const FaultEvent& y = events_[b];
    if (x.t_ns != y.t_ns) return x.t_ns < y.t_ns;
    if (x.stream != y.stream) return x.stream < y.stream;
    if (x.index != y.index) return x.index < y.index;
    return x.fault < y.fault;
  });
  std::string s = "t_ns,stream,index,fault_id,type,action\n";
  s.reserve(events_.size() * 48 + s.size());
  for (std::size_t o : order) {
    const FaultEvent& e = events_[o];
    const FaultSpec& f = plan_.faults[static_cast<std::size_t>(e.fault)];
    s += std::to_string(e.t_ns);
    s += ',';
    s += to_string(e.stream);
    s += ',';
    s += std::to_string(e.index);
    s += ',';
    s += f.id;
    s += ',';
    s += to_string(f.type);
    s += ',';
    s += e.action;
    s += '\n';
  }
  return s;
}

Json FaultInjector::summary() const {
  std::vector<std::map<std::string, std::map<std::string, std::int64_t>>> counts(
      plan_.faults.size());
  std::vector<std::int64_t> totals(plan_.faults.size(), 0);
  for (const auto& e : events_) {
    const auto k = static_cast<std::size_t>(e.fault);
    const std::string base = e.action.substr(0, e.action.find('='));
    ++counts[k][to_string(e.stream)][base];
    ++totals[k];
  }
  Json j;
  j["seed"] = plan_.seed;
  j["frames_in"] = frames_in_;
  j["cam0_frames_out"] = frames_out_[0];
  j["cam1_frames_out"] = frames_out_[1];
  j["imu_samples_in"] = imu_in_;
  j["imu_samples_out"] = imu_out_;
  j["events"] = events_.size();
  j["faults"] = Json::array();
  for (std::size_t k = 0; k < plan_.faults.size(); ++k) {
    const FaultSpec& f = plan_.faults[k];
    const ResolvedWindow& w = windows_[k];
    Json o;
    o["id"] = f.id;
    o["type"] = to_string(f.type);
    o["window"] = {{"unit", is_camera_fault(f.type) ? "frame" : "sample"},
                   {"first", w.first},
                   {"last", w.last},
                   {"t_start_ns", w.t_start_ns},
                   {"t_end_ns", w.t_end_ns}};
    o["events"] = totals[k];
    Json c = Json::object();
    for (const auto& [stream, m] : counts[k])
      for (const auto& [action, n] : m) c[stream][action] = n;
    o["counts"] = c;
    j["faults"].push_back(o);
  }
  return j;
}

}  // namespace vifault::faults
