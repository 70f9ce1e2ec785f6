#pragma once
// The fault-injection layer: stream transformers between a sequence reader and its consumer.
// A FaultInjector is built from a parsed FaultPlan and the sequence's nominal camera times, IMU
// times and IMU calibration. The IMU stream is transformed whole (apply_imu), camera frames one
// by one in increasing index order (apply_frame). Faults compose in the order of the plan; each
// acts on what the faults before it delivered (a frame or sample already removed stays removed).
//
// Determinism: every stochastic fault draws from its own generator, derived from the plan seed,
// the fault's seed and its id; per-frame and per-sample draws are derived from that generator's
// key and the nominal frame or sample index, so a frame's result does not depend on which other
// frames were processed. Only camera_freeze and camera_desync remember earlier frames.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/core/rng.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/faults/plan.hpp"

namespace vifault::faults {

enum class EventStream : std::uint8_t { kCam0 = 0, kCam1 = 1, kImu = 2 };
const char* to_string(EventStream s);

/// One affected frame (per camera) or IMU sample. t_ns is the nominal time stamp of that frame
/// or sample (before any time-offset fault), index its nominal index.
struct FaultEvent {
  TimeNs t_ns = 0;
  EventStream stream = EventStream::kImu;
  std::int64_t index = 0;
  int fault = 0;       ///< index of the fault in the plan
  std::string action;  ///< "dropped", "noise", "shifted_ns=5000000", ... (docs/faults.md)
};

/// The memory of one camera fault for one camera: the held image of freeze, the fixed mask of
/// occlusion and kernel of blur (held), the recent frames of desync (history).
struct CameraFaultState {
  cv::Mat held;
  bool has_held = false;
  std::vector<std::pair<std::int64_t, cv::Mat>> history;  ///< (index, image)
};

class FaultInjector {
 public:
  /// Throws InputError (naming fault id and key) for windows outside the sequence or time
  /// faults that cannot keep time stamps increasing. cam_t_ns / imu_t_ns: nominal times.
  FaultInjector(FaultPlan plan, std::vector<TimeNs> cam_t_ns, std::vector<TimeNs> imu_t_ns,
                const ImuCalib& imu_calib, const std::string& source = "fault plan");
  /// Uses cam0's time list as the stereo frame times (cam1's must be equal).
  static FaultInjector for_sequence(FaultPlan plan, const Sequence& seq,
                                    const std::string& source = "fault plan");

  /// Transforms the whole nominal IMU stream (sample i must have time imu_t_ns[i]). Removed
  /// samples are left out; time faults change t_ns (samples that would break the strictly
  /// increasing order are removed and logged). Logs one event per affected sample and fault.
  std::vector<ImuSample> apply_imu(const std::vector<ImuSample>& imu);

  /// Transforms one stereo frame in place. frame.index is its nominal index; frame.t_ns its
  /// nominal time (a time fault changes it). A dropped camera gets an empty cv::Mat; images are
  /// never modified in place (a changed image is a new cv::Mat). With pixels == false (sequences
  /// without images; the Mats are then placeholders meaning "present") pixel faults are logged
  /// but change nothing. Frames must arrive in increasing index order (freeze and desync
  /// remember earlier frames); skipped frames are fine.
  void apply_frame(StereoFrame& frame, bool pixels = true);

  /// Whether apply_frame needs the real pixels of nominal frame `index`: a pixel fault acts on
  /// it, or a fault with memory (freeze, desync) will remember it. Elsewhere apply_frame with
  /// placeholders (pixels == false) gives the same frame, so a writer of a faulted copy can
  /// link such frames' files instead of decoding and re-encoding them.
  bool needs_pixels(std::int64_t index) const;

  const FaultPlan& plan() const { return plan_; }
  const std::vector<ResolvedWindow>& windows() const { return windows_; }
  const std::vector<FaultEvent>& events() const { return events_; }
  /// The event log: header "t_ns,stream,index,fault_id,type,action", rows sorted by (t_ns,
  /// stream, index, plan order) so the bytes do not depend on the call order.
  std::string events_csv() const;
  /// Counts per fault and action and per stream, windows, and frames / samples in and out.
  Json summary() const;

 private:
  void log(TimeNs t_ns, EventStream s, std::int64_t index, std::size_t fault, std::string action);

  FaultPlan plan_;
  std::vector<const FaultDescriptor*> types_;  ///< per fault, its type
  std::vector<TimeNs> cam_t_ns_;
  std::vector<TimeNs> imu_t_ns_;
  ImuCalib imu_calib_;
  std::vector<ResolvedWindow> windows_;
  std::vector<std::uint64_t> keys_;  ///< per-fault random key
  // Camera time faults, precomputed on the nominal frame list: per fault, the shift of every
  // frame [ns] and whether the frame is removed because its time would not increase.
  std::vector<std::vector<TimeNs>> cam_shift_ns_;
  std::vector<std::vector<char>> cam_removed_;
  std::vector<std::vector<CameraFaultState>> cam_state_;  ///< [fault][camera]
  std::vector<FaultEvent> events_;
  std::int64_t frames_in_ = 0;
  std::int64_t frames_out_[2] = {0, 0};
  std::int64_t imu_in_ = 0;
  std::int64_t imu_out_ = 0;
};

/// The generator for one frame or sample of a fault: derived from the fault's key and the
/// nominal index, so it is the same however the consumer iterates.
Rng indexed_rng(std::uint64_t key, std::int64_t index);

}  // namespace vifault::faults
