#pragma once
// Error before, during and after sensor faults, from a fault event log or explicit windows.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "vifault/core/time.hpp"

namespace vifault::metrics {

/// A fault active over [t0_ns, t1_ns] (inclusive).
struct FaultWindow {
  std::string id;
  std::string type;  ///< from the log's `type` column when present, else empty
  TimeNs t0_ns = 0;
  TimeNs t1_ns = 0;
};

/// Reads a fault event log (CSV with a header line holding at least `t_ns` and `fault_id`,
/// any column order, extra columns ignored) and returns one window per fault_id spanning its
/// first to last event time, ordered by start time (ties by id). Throws InputError naming
/// file:line for a missing column, a short row or a bad number.
std::vector<FaultWindow> read_fault_windows(const std::filesystem::path& file);
/// The same from text; `source` names it in errors.
std::vector<FaultWindow> parse_fault_windows(const std::string& text, const std::string& source);

/// One fault's activity on one stream of the event log: [first, last] t_ns of that fault's
/// rows for that stream (inclusive).
struct StreamFaultWindow {
  std::string id;
  std::string type;
  std::string stream;  ///< cam0 | cam1 | imu
  TimeNs t0_ns = 0;
  TimeNs t1_ns = 0;
};

/// Reads a fault event log as read_fault_windows does, but returns one window per
/// (fault_id, stream), ordered by start time (ties by id, then stream). The header must hold
/// `t_ns`, `stream`, `fault_id` and `type`; a stream other than cam0, cam1 or imu, an empty
/// fault_id or type, a short row or a bad number throws InputError naming file:line.
std::vector<StreamFaultWindow> read_stream_fault_windows(const std::filesystem::path& file);
/// The same from text; `source` names it in errors.
std::vector<StreamFaultWindow> parse_stream_fault_windows(const std::string& text,
                                                          const std::string& source);

struct FaultWindowOptions {
  double pre_window_s = 5.0;    ///< "before" = mean error over [t0 - pre, t0)
  double post_window_s = 10.0;  ///< "after" = mean error over (t1, t1 + post]
  double recover_factor = 2.0;  ///< threshold = max(factor * pre, pre + recover_add_m)
  double recover_add_m = 0.05;
  double recover_hold_s = 1.0;  ///< error must stay under the threshold this long
  double divergence_threshold_m = 10.0;
};

struct FaultWindowResult {
  FaultWindow window;
  std::size_t pre_count = 0, during_count = 0, after_count = 0;
  double pre_mean_m = 0.0;     ///< NaN when no sample lies before the fault
  double during_mean_m = 0.0;  ///< NaN when no sample lies in the fault
  double after_mean_m = 0.0;
  double peak_m = 0.0;         ///< max error over [t0, t1 + post]
  double peak_t_s = 0.0;
  double threshold_m = 0.0;    ///< recovery threshold (NaN without a pre-fault level)
  bool recovered = false;
  /// Seconds from the fault end t1 to the first sample from which the error stays below the
  /// threshold for recover_hold_s (0 if never above it); NaN when not recovered.
  double time_to_recover_s = 0.0;
  bool diverged = false;  ///< a non-finite estimate or error > divergence threshold in [t0, end]
};

/// `t_ns` and `e_m` are the per-pose error series (non-finite e = diverged estimate pose);
/// `t_ref0_ns` is the origin of the *_t_s values.
std::vector<FaultWindowResult> fault_window_metrics(const std::vector<TimeNs>& t_ns,
                                                    const std::vector<double>& e_m,
                                                    const std::vector<FaultWindow>& windows,
                                                    const FaultWindowOptions& opts,
                                                    TimeNs t_ref0_ns);

}  // namespace vifault::metrics
