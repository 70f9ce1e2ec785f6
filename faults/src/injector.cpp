#include "vifault/faults/injector.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "fault_descriptor.hpp"
#include "vifault/core/error.hpp"

namespace vifault::faults {

namespace {

constexpr std::uint64_t kCamSalt[2] = {0x6a09e667f3bcc908ULL, 0xbb67ae8584caa73bULL};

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
  types_.resize(nf);
  keys_.resize(nf);
  cam_shift_ns_.resize(nf);
  cam_removed_.resize(nf);
  cam_state_.resize(nf);
  const std::size_t n = cam_t_ns_.size();
  std::vector<TimeNs> t_eff = cam_t_ns_;
  std::vector<char> alive(n, 1);
  for (std::size_t k = 0; k < nf; ++k) {
    const FaultSpec& f = plan_.faults[k];
    types_[k] = &f.descriptor();
    keys_[k] = Rng::stream(plan_.seed ^ f.seed, "fault." + f.id).next_u64();
    cam_state_[k].resize(2);
    if (!types_[k]->time_shift) continue;
    // Camera time faults act on the nominal list in plan order; a frame whose new time does
    // not come after the previous surviving frame is removed by the fault that caused it.
    cam_shift_ns_[k].assign(n, 0);
    cam_removed_[k].assign(n, 0);
    const ResolvedWindow& w = windows_[k];
    for (auto i = w.first; i < w.last; ++i) {
      const auto u = static_cast<std::size_t>(i);
      cam_shift_ns_[k][u] = types_[k]->time_shift(f.params, keys_[k], i, cam_t_ns_);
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
  std::vector<TaggedImuSample> cur(imu.size());
  for (std::size_t i = 0; i < imu.size(); ++i) {
    if (imu[i].t_ns != imu_t_ns_[i])
      throw InputError("fault injection: IMU sample " + std::to_string(i) + " has time " +
                       std::to_string(imu[i].t_ns) + ", the plan was resolved on " +
                       std::to_string(imu_t_ns_[i]));
    cur[i] = TaggedImuSample{imu[i], static_cast<std::int64_t>(i), imu[i].t_ns};
  }
  imu_in_ = static_cast<std::int64_t>(imu.size());
  for (std::size_t k = 0; k < plan_.faults.size(); ++k) {
    const FaultDescriptor& d = *types_[k];
    if (d.stream != StreamKind::kImu) continue;
    ImuStream stream{cur,
                     windows_[k],
                     keys_[k],
                     imu_calib_,
                     imu_t_ns_,
                     [&](const TaggedImuSample& x, std::string action) {
                       log(x.t_nom, EventStream::kImu, x.idx, k, std::move(action));
                     }};
    d.apply_imu(plan_.faults[k].params, stream);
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
    const FaultDescriptor& d = *types_[k];
    if (d.stream != StreamKind::kCamera) continue;
    const ResolvedWindow& w = windows_[k];
    const auto u = static_cast<std::size_t>(i);

    if (d.time_shift) {
      if (cam_removed_[k][u]) {
        for (int c = 0; c < 2; ++c) {
          if (img[c]->empty()) continue;
          *img[c] = cv::Mat();
          log(t_nom, es[c], i, k, "dropped_out_of_order");
        }
      } else if (w.contains(i)) {
        const TimeNs shift = cam_shift_ns_[k][u];
        frame.t_ns += shift;
        for (int c = 0; c < 2; ++c)
          if (!img[c]->empty()) log(t_nom, es[c], i, k, shifted(shift));
      }
      continue;
    }

    const bool sel[2] = {f.cam0, f.cam1};
    if (!w.contains(i)) {
      // Memory for freeze (the last frame before the window) and desync (recent frames).
      if (i < w.first && d.remember) {
        for (int c = 0; c < 2; ++c)
          if (sel[c] && !img[c]->empty())
            d.remember(f.params, cam_state_[k][static_cast<std::size_t>(c)], i, *img[c]);
      }
      continue;
    }
    for (int c = 0; c < 2; ++c) {
      if (!sel[c] || img[c]->empty()) continue;
      CameraImage ci{
          *img[c], cam_state_[k][static_cast<std::size_t>(c)], i, keys_[k], keys_[k] ^ kCamSalt[c],
          pixels};
      std::string action = d.apply_camera(f.params, ci);
      if (!action.empty()) log(t_nom, es[c], i, k, std::move(action));
    }
  }
  for (int c = 0; c < 2; ++c)
    if (!img[c]->empty()) ++frames_out_[c];
}

bool FaultInjector::needs_pixels(std::int64_t i) const {
  std::size_t n_camera = 0;
  for (const FaultDescriptor* d : types_) n_camera += d->stream == StreamKind::kCamera ? 1 : 0;
  for (std::size_t k = 0; k < plan_.faults.size(); ++k) {
    const FaultDescriptor& d = *types_[k];
    if (d.stream != StreamKind::kCamera || !d.pixel) continue;
    const ResolvedWindow& w = windows_[k];
    if (w.contains(i)) return true;
    if (!d.remember || i >= w.first) continue;
    // How far back the fault remembers: desync its lag, freeze the last frame before it. With
    // other camera faults in the plan that frame may be dropped or changed, so then every
    // earlier frame counts.
    const auto* desync = std::get_if<CameraDesync>(&plan_.faults[k].params);
    const std::int64_t memory = n_camera > 1 ? w.first : desync ? desync->lag_frames : 1;
    if (i >= w.first - memory) return true;
  }
  return false;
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
    s += f.type_name();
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
    o["type"] = f.type_name();
    o["window"] = {{"unit", f.is_camera() ? "frame" : "sample"},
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
