#include "vifault/metrics/detection.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "vifault/core/config_keys.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/metrics/stats.hpp"

namespace vifault::metrics {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kHeader = "t_ns,stream,event,kind,confidence";

// NaN/Inf -> null, as in the rest of metrics.json.
Json num(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

bool is_detection_stream(const std::string& s) {
  return s == "cam0" || s == "cam1" || s == "gyro" || s == "accel";
}

/// Whether a detection on `det` speaks for a fault window on `win` (cam0, cam1 or imu).
bool matches(const std::string& win, const std::string& det) {
  if (win == "imu") return det == "gyro" || det == "accel";
  return win == det;
}

double ratio(std::size_t a, std::size_t b) {
  return b ? static_cast<double>(a) / static_cast<double>(b) : kNaN;
}

/// Quantile q of `v` by linear interpolation between order statistics (numpy's default);
/// NaN for an empty sample.
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - static_cast<double>(lo));
}

DetectionGroup group_of(const std::vector<const WindowDetection*>& ws) {
  DetectionGroup g;
  g.windows = ws.size();
  std::vector<double> lat, clear;
  std::size_t kind_ok = 0;
  for (const WindowDetection* w : ws) {
    if (!w->detected) continue;
    ++g.detected;
    lat.push_back(w->latency_ms);
    clear.push_back(w->time_to_clear_s);
    if (w->kind_correct) ++kind_ok;
  }
  g.recall = ratio(g.detected, g.windows);
  g.latency_ms_median = compute_stats(lat).median;
  g.latency_ms_p90 = quantile(lat, 0.9);
  g.time_to_clear_s_median = compute_stats(clear).median;
  g.kind_accuracy = ratio(kind_ok, g.detected);
  return g;
}

Json group_json(const DetectionGroup& g) {
  return {{"windows", g.windows},
          {"detected", g.detected},
          {"recall", num(g.recall)},
          {"latency_ms_median", num(g.latency_ms_median)},
          {"latency_ms_p90", num(g.latency_ms_p90)},
          {"time_to_clear_s_median", num(g.time_to_clear_s_median)},
          {"kind_accuracy", num(g.kind_accuracy)}};
}

}  // namespace

DetectionLog parse_detections(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  std::size_t lineno = 0, start_line = 0, end_line = 0;
  bool have_header = false;
  TimeNs prev_t = 0;
  DetectionLog log;
  std::map<std::string, std::size_t> open;  // stream -> index into log.intervals
  while (std::getline(in, line)) {
    ++lineno;
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    const auto f = split_fields(t, ',');
    const std::string where = source + ":" + std::to_string(lineno);
    if (!have_header) {
      if (t != kHeader && !(f.size() == 5 && f[0] == "t_ns" && f[1] == "stream" &&
                            f[2] == "event" && f[3] == "kind" && f[4] == "confidence"))
        throw InputError(where + ": detections header '" + std::string(t) +
                         "' is not valid; expected " + kHeader);
      have_header = true;
      continue;
    }
    if (f.size() != 5)
      throw InputError(where + ": expected 5 fields (" + kHeader + "), got " +
                       std::to_string(f.size()));
    if (end_line)
      throw InputError(where + ": a row after the end row (line " + std::to_string(end_line) +
                       ")");
    const TimeNs t_ns = parse_int64(f[0], where + ": t_ns");
    const std::string stream(f[1]), event(f[2]), kind(f[3]);
    if (event != "start" && event != "onset" && event != "offset" && event != "end")
      throw InputError(where + ": event '" + event + "' is not valid, expected start|onset|offset|end");
    if (!start_line && event != "start")
      throw InputError(where + ": expected the start row first (event start, stream all), got event '" +
                       event + "'");
    if (start_line && event == "start")
      throw InputError(where + ": a second start row (the first is line " +
                       std::to_string(start_line) + ")");
    if (start_line && t_ns < prev_t)
      throw InputError(where + ": t_ns " + std::to_string(t_ns) + " is before the previous row's " +
                       std::to_string(prev_t) + " (rows must be sorted by t_ns)");
    const bool span_row = event == "start" || event == "end";
    if (span_row) {
      if (stream != "all")
        throw InputError(where + ": a " + event + " row has stream 'all', got '" + stream + "'");
      if (!kind.empty())
        throw InputError(where + ": a " + event + " row has an empty kind, got '" + kind + "'");
    } else if (!is_detection_stream(stream)) {
      throw InputError(where + ": stream '" + stream + "' is not valid, expected cam0|cam1|gyro|accel");
    }
    const double conf = parse_double(f[4], where + ": confidence");
    if (conf < 0.0 || conf > 1.0)
      throw InputError(where + ": confidence " + std::string(f[4]) + " is outside [0, 1]");
    prev_t = t_ns;
    if (event == "start") {
      start_line = lineno;
      log.start_ns = t_ns;
    } else if (event == "end") {
      if (!open.empty()) {
        const DetectionInterval& d = log.intervals[open.begin()->second];
        throw InputError(where + ": end row while the interval on " + d.stream +
                         " opened at line " + std::to_string(d.line) +
                         " is still open (close it with an offset row first)");
      }
      end_line = lineno;
      log.end_ns = t_ns;
    } else if (event == "onset") {
      if (kind.empty())
        throw InputError(where + ": onset on " + stream + " has an empty kind (use 'unknown')");
      if (const auto it = open.find(stream); it != open.end())
        throw InputError(where + ": onset on " + stream + " while the interval opened at line " +
                         std::to_string(log.intervals[it->second].line) + " is still open");
      DetectionInterval d;
      d.stream = stream;
      d.kind = kind;
      d.onset_ns = d.offset_ns = t_ns;
      d.onset_confidence = conf;
      d.line = lineno;
      open[stream] = log.intervals.size();
      log.intervals.push_back(std::move(d));
    } else {  // offset
      const auto it = open.find(stream);
      if (it == open.end())
        throw InputError(where + ": offset on " + stream + " with no open interval on " + stream);
      DetectionInterval& d = log.intervals[it->second];
      d.offset_ns = t_ns;
      d.offset_confidence = conf;
      open.erase(it);
    }
  }
  const std::string last = source + ":" + std::to_string(std::max<std::size_t>(lineno, 1));
  if (!have_header)
    throw InputError(last + ": empty detections file (expected the header " + kHeader + ")");
  if (!start_line) throw InputError(last + ": no start row (event start, stream all)");
  if (!end_line) throw InputError(last + ": no end row (event end, stream all) after line " +
                                  std::to_string(start_line));
  return log;
}

DetectionLog read_detections(const std::filesystem::path& file) {
  return parse_detections(read_text_file(file), file.string());
}

std::vector<std::string> DetectionScoreOptions::validate() const {
  std::vector<std::string> p;
  if (!std::isfinite(grace_s) || grace_s < 0.0 || grace_s > kMaxGraceS)
    p.push_back("grace_s must be a number in [0, 3600]");
  return p;
}

DetectionScoreOptions parse_detection_score_options(const Json& j, const std::string& source,
                                                    const std::string& path) {
  DetectionScoreOptions o;
  JsonReader r(j, source, path);
  r.get("grace_s", o.grace_s);
  r.finish();
  throw_if_invalid(o.validate(), source,
                   "detection options" + (path.empty() ? std::string() : " ('" + path + "')"));
  return o;
}

Json to_json(const DetectionScoreOptions& o) {
  Json j = Json::object();
  j["grace_s"] = o.grace_s;
  return j;
}

DetectionScore score_detections(const DetectionLog& log,
                                const std::vector<StreamFaultWindow>& windows,
                                const DetectionScoreOptions& opts) {
  if (const auto p = opts.validate(); !p.empty()) {
    std::string msg = "invalid detection options:";
    for (const auto& s : p) msg += "\n  " + s;
    throw InputError(msg);
  }
  if (log.end_ns < log.start_ns) throw InputError("detections: end before start");
  DetectionScore s;
  s.options = opts;
  s.start_ns = log.start_ns;
  s.end_ns = log.end_ns;
  s.span_s = ns_to_s(log.end_ns - log.start_ns);
  const TimeNs g = s_to_ns(opts.grace_s);

  // Fault-free time: the span less the union of the widened windows.
  std::vector<std::pair<TimeNs, TimeNs>> cover;
  for (const StreamFaultWindow& w : windows) {
    const TimeNs a = std::max(log.start_ns, w.t0_ns - g), b = std::min(log.end_ns, w.t1_ns + g);
    if (a <= b) cover.emplace_back(a, b);
  }
  std::sort(cover.begin(), cover.end());
  TimeNs covered = 0, cur_a = 0, cur_b = 0;
  bool have = false;
  for (const auto& [a, b] : cover) {
    if (have && a <= cur_b) {
      cur_b = std::max(cur_b, b);
      continue;
    }
    if (have) covered += cur_b - cur_a;
    cur_a = a;
    cur_b = b;
    have = true;
  }
  if (have) covered += cur_b - cur_a;
  s.fault_free_s = ns_to_s(log.end_ns - log.start_ns - covered);

  // Per window.
  for (const StreamFaultWindow& w : windows) {
    if (w.t1_ns < log.start_ns || w.t0_ns > log.end_ns) {
      ++s.windows_outside_span;
      continue;
    }
    WindowDetection r;
    r.window = w;
    r.latency_ms = r.time_to_clear_s = kNaN;
    const DetectionInterval* first = nullptr;
    TimeNs last_off = 0;
    for (const DetectionInterval& d : log.intervals) {
      if (!matches(w.stream, d.stream) || d.onset_ns > w.t1_ns + g || d.offset_ns < w.t0_ns)
        continue;
      ++r.intervals;
      if (!first || d.onset_ns < first->onset_ns) first = &d;  // ties: the earlier row
      last_off = r.intervals == 1 ? d.offset_ns : std::max(last_off, d.offset_ns);
    }
    if (first) {
      r.detected = true;
      r.latency_ms = 1e-6 * static_cast<double>(std::max<TimeNs>(0, first->onset_ns - w.t0_ns));
      r.time_to_clear_s = ns_to_s(std::max<TimeNs>(0, last_off - w.t1_ns));
      r.kind = first->kind;
      r.kind_correct = first->kind == w.type;
    }
    s.windows.push_back(std::move(r));
  }
  std::vector<const WindowDetection*> all;
  std::map<std::string, std::vector<const WindowDetection*>> by_type, by_stream;
  for (const WindowDetection& r : s.windows) {
    all.push_back(&r);
    by_type[r.window.type].push_back(&r);
    by_stream[r.window.stream].push_back(&r);
  }
  s.overall = group_of(all);
  for (const auto& [k, v] : by_type) s.by_type[k] = group_of(v);
  for (const auto& [k, v] : by_stream) s.by_stream[k] = group_of(v);

  // Intervals: matched, or false alarms.
  for (const DetectionInterval& d : log.intervals) {
    DetectionStreamCounts& c = s.by_detection_stream[d.stream];
    ++c.intervals;
    ++s.intervals;
    const bool matched = std::any_of(windows.begin(), windows.end(), [&](const StreamFaultWindow& w) {
      return matches(w.stream, d.stream) && d.onset_ns <= w.t1_ns + g && d.offset_ns >= w.t0_ns - g;
    });
    if (matched) {
      ++s.matched_intervals;
      continue;
    }
    const double dur = ns_to_s(d.offset_ns - d.onset_ns);
    ++c.false_alarms;
    c.false_alarm_s += dur;
    ++s.false_alarms;
    s.false_alarm_s += dur;
  }
  s.precision = ratio(s.matched_intervals, s.intervals);
  const double ff_min = s.fault_free_s / 60.0;
  s.false_alarms_per_min = ff_min > 0.0 ? static_cast<double>(s.false_alarms) / ff_min : kNaN;
  s.false_alarm_s_per_min = ff_min > 0.0 ? s.false_alarm_s / ff_min : kNaN;
  return s;
}

Json to_json(const DetectionScore& s) {
  Json j = Json::object();
  j["options"] = to_json(s.options);
  j["start_ns"] = s.start_ns;
  j["end_ns"] = s.end_ns;
  j["span_s"] = s.span_s;
  j["fault_free_s"] = s.fault_free_s;
  j["windows_outside_span"] = s.windows_outside_span;
  j["overall"] = group_json(s.overall);
  Json bt = Json::object(), bs = Json::object();
  for (const auto& [k, g] : s.by_type) bt[k] = group_json(g);
  for (const auto& [k, g] : s.by_stream) bs[k] = group_json(g);
  j["by_type"] = bt;
  j["by_stream"] = bs;
  j["intervals"] = s.intervals;
  j["matched_intervals"] = s.matched_intervals;
  j["precision"] = num(s.precision);
  Json fa_streams = Json::object();
  for (const auto& [k, c] : s.by_detection_stream)
    fa_streams[k] = {{"intervals", c.intervals},
                     {"false_alarms", c.false_alarms},
                     {"false_alarm_s", c.false_alarm_s}};
  j["false_alarms"] = {{"count", s.false_alarms},
                       {"total_s", s.false_alarm_s},
                       {"per_min", num(s.false_alarms_per_min)},
                       {"s_per_min", num(s.false_alarm_s_per_min)},
                       {"by_stream", fa_streams}};
  Json ws = Json::array();
  for (const WindowDetection& r : s.windows)
    ws.push_back({{"id", r.window.id},
                  {"type", r.window.type},
                  {"stream", r.window.stream},
                  {"t0_ns", r.window.t0_ns},
                  {"t1_ns", r.window.t1_ns},
                  {"t0_s", ns_to_s(r.window.t0_ns - s.start_ns)},
                  {"t1_s", ns_to_s(r.window.t1_ns - s.start_ns)},
                  {"detected", r.detected},
                  {"intervals", r.intervals},
                  {"latency_ms", num(r.latency_ms)},
                  {"time_to_clear_s", num(r.time_to_clear_s)},
                  {"kind", r.kind},
                  {"kind_correct", r.kind_correct}});
  j["windows"] = ws;
  return j;
}

}  // namespace vifault::metrics
