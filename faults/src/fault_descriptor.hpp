#pragma once
// What a fault type is, in one place (internal to faults/): its name, the stream it acts on,
// its severity keys, how they are parsed and written back, and its effect on the streams.
// camera_faults.cpp and imu_faults.cpp define one descriptor per type; plan.cpp, window.cpp and
// injector.cpp only go through them.
#include <cstdint>
#include <functional>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/imu.hpp"
#include "vifault/core/lie.hpp"
#include "vifault/core/measurements.hpp"
#include "vifault/faults/injector.hpp"
#include "vifault/faults/plan.hpp"

namespace vifault::faults {

/// Collects InputErrors so one exception can list every problem of a plan.
struct Problems {
  std::vector<std::string> list;
  void run(const std::function<void()>& f);
  void throw_if_any(const std::string& source) const;
};

std::string join(const std::vector<std::string>& v, const std::string& sep);

// Parsing helpers for the severity keys.
void require(JsonReader& r, const std::string& key, const std::string& what);
/// A number or an [x, y, z] array (a number applies to all three axes).
void get_vec3(JsonReader& r, const std::string& key, Vec3& out);
/// The `sensors` key: a subset of "gyro", "accel".
void parse_sensors(JsonReader& r, ImuSensors& out);
/// The required `offset_s` of the time offset faults.
void parse_time_offset(JsonReader& r, Problems& p, double& offset_s);
/// The required `sigma_s` of the jitter faults.
void parse_jitter(JsonReader& r, Problems& p, double& sigma_s);

enum class StreamKind { kCamera, kImu };

/// One camera image of a frame inside a camera fault's window.
struct CameraImage {
  cv::Mat& image;            ///< the fault replaces it (an empty Mat drops it)
  CameraFaultState& state;   ///< this fault's memory for this camera
  std::int64_t index;        ///< nominal frame index
  std::uint64_t key;         ///< the fault's random key (the same for both cameras)
  std::uint64_t camera_key;  ///< the fault's random key for this camera
  bool pixels;               ///< false: images are placeholders, change no pixels
};

/// An IMU sample with its nominal index and time stamp.
struct TaggedImuSample {
  ImuSample s;
  std::int64_t idx;
  TimeNs t_nom;
};

/// The IMU stream as one fault sees it: the samples the faults before it delivered.
struct ImuStream {
  std::vector<TaggedImuSample>& samples;
  const ResolvedWindow& window;
  std::uint64_t key;  ///< the fault's random key
  const ImuCalib& calib;
  const std::vector<TimeNs>& nominal_t;  ///< nominal sample times
  std::function<void(const TaggedImuSample&, std::string action)> log;
};

struct FaultDescriptor {
  std::string name;  ///< "camera_drop", ...
  StreamKind stream = StreamKind::kCamera;
  bool pixel = false;             ///< changes pixels
  std::vector<std::string> keys;  ///< keys of the type besides id, type, start, duration, seed
  /// Reads the severity keys into params (which holds the type's defaults), each problem into
  /// `problems`. Empty for types without severity keys.
  std::function<void(JsonReader&, Problems&, const FaultSpec&, FaultParams&)> parse;
  /// Writes the severity keys (every one in `keys` but "streams", in that order).
  std::function<void(const FaultParams&, Json&)> to_json;

  // Camera faults: a time fault has time_shift, any other apply_camera.
  /// The time shift of nominal frame i inside the window [ns].
  std::function<TimeNs(const FaultParams&, std::uint64_t key, std::int64_t i,
                       const std::vector<TimeNs>& t_ns)>
      time_shift;
  /// Called for each selected camera's image of the frames before the window.
  std::function<void(const FaultParams&, CameraFaultState&, std::int64_t i, const cv::Mat&)>
      remember;
  /// Acts on one selected, present camera image inside the window; returns the logged action
  /// ("" logs nothing).
  std::function<std::string(const FaultParams&, CameraImage&)> apply_camera;

  /// IMU faults: acts on the stream inside the window, logging each affected sample.
  std::function<void(const FaultParams&, ImuStream&)> apply_imu;
};

/// A descriptor written with the parameter type P of its fault type; describe() turns it into
/// a FaultDescriptor acting on FaultParams holding a P.
template <class P>
struct TypedDescriptor {
  const char* name = "";
  StreamKind stream = StreamKind::kCamera;
  bool pixel = false;
  std::vector<std::string> keys;
  void (*parse)(JsonReader&, Problems&, const FaultSpec&, P&) = nullptr;
  void (*to_json)(const P&, Json&) = nullptr;
  TimeNs (*time_shift)(const P&, std::uint64_t, std::int64_t, const std::vector<TimeNs>&) = nullptr;
  void (*remember)(const P&, CameraFaultState&, std::int64_t, const cv::Mat&) = nullptr;
  std::string (*apply_camera)(const P&, CameraImage&) = nullptr;
  void (*apply_imu)(const P&, ImuStream&) = nullptr;
};

template <class P>
FaultDescriptor describe(const TypedDescriptor<P>& t) {
  FaultDescriptor d;
  d.name = t.name;
  d.stream = t.stream;
  d.pixel = t.pixel;
  d.keys = t.keys;
  if (auto f = t.parse)
    d.parse = [f](JsonReader& r, Problems& p, const FaultSpec& s, FaultParams& v) {
      f(r, p, s, std::get<P>(v));
    };
  if (auto f = t.to_json) d.to_json = [f](const FaultParams& v, Json& o) { f(std::get<P>(v), o); };
  if (auto f = t.time_shift)
    d.time_shift = [f](const FaultParams& v, std::uint64_t key, std::int64_t i,
                       const std::vector<TimeNs>& t_ns) { return f(std::get<P>(v), key, i, t_ns); };
  if (auto f = t.remember)
    d.remember = [f](const FaultParams& v, CameraFaultState& st, std::int64_t i,
                     const cv::Mat& im) { f(std::get<P>(v), st, i, im); };
  if (auto f = t.apply_camera)
    d.apply_camera = [f](const FaultParams& v, CameraImage& c) { return f(std::get<P>(v), c); };
  if (auto f = t.apply_imu)
    d.apply_imu = [f](const FaultParams& v, ImuStream& s) { f(std::get<P>(v), s); };
  return d;
}

/// A time-stamp jitter of std sigma_s, clamped to +-0.45 gap_ns so that jitter alone never
/// reorders frames or samples.
TimeNs jitter_ns(Rng& rng, double sigma_s, TimeNs gap_ns);
/// The smaller gap from t[i] to its neighbours (1 s for a lone time).
TimeNs neighbour_gap(const std::vector<TimeNs>& t, std::size_t i);
/// The action logged by time faults.
std::string shifted(TimeNs d);

}  // namespace vifault::faults
