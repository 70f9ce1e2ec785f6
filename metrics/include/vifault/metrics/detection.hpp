#pragma once
// Scoring of online fault detections against the fault injector's event log: per fault window
// detected or not, latency, time to clear, kind right or wrong; false alarms in fault-free time;
// precision. Definitions and the JSON layout in docs/metrics.md ("Fault detections").
//
// detections.csv (written by a fault monitor, one per run):
//
//   t_ns,stream,event,kind,confidence
//   1000000000,all,start,,0
//   3250000000,gyro,onset,imu_scale,0.82
//   4100000000,gyro,offset,,0.12
//   9000000000,all,end,,0
//
// - event `start` (first data row) and `end` (last data row): stream `all`, kind empty; they
//   give the scored span [start, end].
// - event `onset`: a detection interval opens on `stream` (cam0, cam1, gyro, accel) with the
//   suspected `kind` (a fault type name or `unknown`; not empty) and the confidence at onset.
// - event `offset`: that stream's open interval closes (kind is ignored and may be empty;
//   confidence at the clear). An interval open at the end is closed by an offset at the end time
//   written before the `end` row.
// - confidence is a number in [0, 1]; rows are sorted by t_ns (ties keep file order); blank
//   lines and lines starting with '#' are skipped.
// Anything else (another header, an unknown event or stream, a bad number, an offset with no
// open interval, an onset while one is open, an interval still open at `end`, a missing or
// repeated start/end, rows after `end`, rows out of order) throws InputError naming file:line.
#include <cstddef>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/time.hpp"
#include "vifault/metrics/fault_windows.hpp"

namespace vifault::metrics {

/// The largest detection grace [s] (DetectionScoreOptions::grace_s, eval --detection-grace).
inline constexpr double kMaxGraceS = 3600.0;

/// One detection interval [onset_ns, offset_ns] on one stream.
struct DetectionInterval {
  std::string stream;  ///< cam0 | cam1 | gyro | accel
  std::string kind;    ///< suspected fault type at onset, or "unknown"
  TimeNs onset_ns = 0;
  TimeNs offset_ns = 0;
  double onset_confidence = 0.0;
  double offset_confidence = 0.0;
  std::size_t line = 0;  ///< line of the onset row
};

struct DetectionLog {
  TimeNs start_ns = 0;
  TimeNs end_ns = 0;
  std::vector<DetectionInterval> intervals;  ///< in the order of their onset rows
};

/// Parses detections.csv text (format above); `source` names it in errors.
DetectionLog parse_detections(const std::string& text, const std::string& source);
DetectionLog read_detections(const std::filesystem::path& file);

struct DetectionScoreOptions {
  /// A detection may come up to grace_s after a fault window ends and still count; windows are
  /// widened by grace_s on both sides when false alarms and fault-free time are counted.
  double grace_s = 0.5;  ///< [s], in [0, kMaxGraceS]

  /// Lists every problem (empty when valid).
  std::vector<std::string> validate() const;
};

/// Strict: unknown keys are errors; validates. Keys as the member names. `path` is the key
/// prefix in errors when the options sit inside another object ("detection").
DetectionScoreOptions parse_detection_score_options(const Json& j, const std::string& source,
                                                    const std::string& path = "");
Json to_json(const DetectionScoreOptions& o);

/// The score of one fault window.
struct WindowDetection {
  StreamFaultWindow window;
  bool detected = false;          ///< a matching interval overlaps [t0, t1 + grace]
  std::size_t intervals = 0;      ///< matching intervals overlapping [t0, t1 + grace]
  double latency_ms = 0.0;        ///< first onset - t0 (0 if open at t0); NaN if not detected
  double time_to_clear_s = 0.0;   ///< last such interval's offset - t1, >= 0; NaN if not detected
  std::string kind;               ///< kind of the first such interval ("" if not detected)
  bool kind_correct = false;      ///< kind == window type
};

/// Aggregate over a set of windows. Rates and medians are NaN for an empty set.
struct DetectionGroup {
  std::size_t windows = 0;
  std::size_t detected = 0;
  double recall = 0.0;                  ///< detected / windows
  double latency_ms_median = 0.0;       ///< over detected windows
  double latency_ms_p90 = 0.0;          ///< linear interpolation between order statistics
  double time_to_clear_s_median = 0.0;  ///< over detected windows
  double kind_accuracy = 0.0;           ///< kind_correct / detected
};

/// Intervals of one detection stream and which of them were false alarms.
struct DetectionStreamCounts {
  std::size_t intervals = 0;
  std::size_t false_alarms = 0;
  double false_alarm_s = 0.0;
};

struct DetectionScore {
  DetectionScoreOptions options;
  TimeNs start_ns = 0, end_ns = 0;
  double span_s = 0.0;
  /// span minus the union of all windows widened by grace_s on both sides (clipped to span)
  double fault_free_s = 0.0;
  std::vector<WindowDetection> windows;  ///< windows overlapping [start, end], log order
  std::size_t windows_outside_span = 0;  ///< windows entirely before start or after end
  DetectionGroup overall;
  std::map<std::string, DetectionGroup> by_type;    ///< fault type
  std::map<std::string, DetectionGroup> by_stream;  ///< window stream: cam0 | cam1 | imu
  std::size_t intervals = 0;
  std::size_t matched_intervals = 0;  ///< overlapping a widened window of a matching stream
  double precision = 0.0;             ///< matched / intervals; NaN without intervals
  std::size_t false_alarms = 0;       ///< intervals - matched
  double false_alarm_s = 0.0;         ///< their total duration
  double false_alarms_per_min = 0.0;  ///< per minute of fault-free time; NaN if there is none
  double false_alarm_s_per_min = 0.0;
  std::map<std::string, DetectionStreamCounts> by_detection_stream;  ///< streams with intervals
};

/// Scores `log` against the fault windows. A camera window on camX is matched by intervals on
/// camX, an IMU window by intervals on gyro or accel. Throws InputError for invalid options.
DetectionScore score_detections(const DetectionLog& log,
                                const std::vector<StreamFaultWindow>& windows,
                                const DetectionScoreOptions& opts);

/// Layout in docs/metrics.md; NaN values are written as null.
Json to_json(const DetectionScore& s);

}  // namespace vifault::metrics
