#pragma once
// Fault plans: a list of faults (type, window, severity, streams, seed) read from JSON with the
// strict JsonReader. parse_fault_plan() checks everything that does not depend on the sequence;
// resolve_windows() (window.hpp, called by FaultInjector) checks the windows against the
// sequence. docs/faults.md describes every type and key; camera_faults.hpp and imu_faults.hpp
// hold the parameters of each type.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/faults/camera_faults.hpp"
#include "vifault/faults/fault_params.hpp"
#include "vifault/faults/imu_faults.hpp"

namespace vifault::faults {

struct FaultDescriptor;

/// The parameters of one fault: one alternative per fault type, camera types first.
using FaultParams = VariantOf<JoinTypes<CameraFaultTypes, ImuFaultTypes>::type>::type;

/// Every fault type's name ("camera_drop", ...), in the order of FaultParams.
std::vector<std::string> all_fault_type_names();

/// Where a fault window starts: a camera frame index, an IMU sample index, or a time from the
/// sequence start (the earlier of the first camera frame and the first IMU sample).
struct FaultStart {
  enum class Kind { kFrame, kSample, kTime } kind = Kind::kTime;
  long long index = 0;  ///< for kFrame / kSample
  double time_s = 0.0;  ///< for kTime [s]
};

/// How long a fault lasts: a count of frames or samples, a time, or to the end of the sequence.
struct FaultDuration {
  enum class Kind { kFrames, kSamples, kTime, kEnd } kind = Kind::kEnd;
  long long count = 0;  ///< for kFrames / kSamples
  double time_s = 0.0;  ///< for kTime [s]
};

/// One fault: what every type has, and the parameters of its type.
struct FaultSpec {
  std::string id;
  FaultStart start;
  FaultDuration duration;
  bool cam0 = true;        ///< camera faults: acts on the left camera
  bool cam1 = true;        ///< camera faults: acts on the right camera
  std::uint64_t seed = 0;  ///< mixed with the plan seed for this fault's random stream
  FaultParams params;      ///< the type and its severity keys

  /// The type's descriptor (faults/src/fault_descriptor.hpp): name, stream, keys, effect.
  const FaultDescriptor& descriptor() const;
  const std::string& type_name() const;  ///< "camera_drop", ...
  bool is_camera() const;                ///< a camera fault (else an IMU fault)
  /// Changes pixels (skipped, but still logged, for sequences without images).
  bool is_pixel() const;
};

struct FaultPlan {
  std::uint64_t seed = 0;
  std::vector<FaultSpec> faults;  ///< applied in this order
};

/// Parses a plan; throws one InputError listing every problem ("<source>: fault 'id': key
/// 'k': ..."). Windows are checked later against the sequence (resolve_windows).
FaultPlan parse_fault_plan(const Json& j, const std::string& source);
FaultPlan load_fault_plan(const std::filesystem::path& file);
/// The effective plan (every key of every fault, defaults filled in), parseable again.
Json to_json(const FaultPlan& plan);

}  // namespace vifault::faults

#include "vifault/faults/window.hpp"
