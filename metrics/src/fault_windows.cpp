#include "vifault/metrics/fault_windows.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>
#include <utility>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace vifault::metrics {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

namespace {

/// One data row of the event log: its time, stream, fault id and type (empty views for
/// columns the header lacks), and "source:line" for errors.
struct EventRow {
  TimeNs t_ns = 0;
  std::string_view stream, id, type;
  const std::string* where = nullptr;
};

/// Reads the log's header by column name (t_ns and fault_id required; with `strict` also
/// stream and type, and the exact header named in errors), then calls fn(row) for every data
/// row with a non-empty fault_id; errors name source:line.
template <class F>
void read_event_rows(const std::string& text, const std::string& source, bool strict, F fn) {
  std::istringstream in(text);
  std::string line;
  std::size_t lineno = 0;
  long t_col = -1, stream_col = -1, id_col = -1, type_col = -1;
  std::size_t min_fields = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++lineno;
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    const auto f = split_fields(t, ',');
    const std::string where = source + ":" + std::to_string(lineno);
    if (!have_header) {
      for (std::size_t c = 0; c < f.size(); ++c) {
        if (f[c] == "t_ns") t_col = static_cast<long>(c);
        if (f[c] == "stream") stream_col = static_cast<long>(c);
        if (f[c] == "fault_id") id_col = static_cast<long>(c);
        if (f[c] == "type") type_col = static_cast<long>(c);
      }
      if (t_col < 0 || id_col < 0 || (strict && (stream_col < 0 || type_col < 0)))
        throw InputError(where + ": fault event log header '" + std::string(t) +
                         "' lacks the column(s)" + (t_col < 0 ? " t_ns" : "") +
                         (strict && stream_col < 0 ? " stream" : "") +
                         (id_col < 0 ? " fault_id" : "") +
                         (strict && type_col < 0 ? " type" : "") +
                         (strict ? "; expected t_ns,stream,index,fault_id,type,action"
                                 : "; expected e.g. t_ns,stream,index,fault_id,type,action"));
      if (!strict) stream_col = -1;  // the per-fault reader ignores the stream
      min_fields = static_cast<std::size_t>(std::max({t_col, stream_col, id_col, type_col})) + 1;
      have_header = true;
      continue;
    }
    if (f.size() < min_fields)
      throw InputError(where + ": expected at least " + std::to_string(min_fields) +
                       " fields, got " + std::to_string(f.size()));
    auto col = [&](long c) { return c >= 0 ? f[static_cast<std::size_t>(c)] : std::string_view(); };
    EventRow r;
    r.t_ns = parse_int64(f[static_cast<std::size_t>(t_col)], where);
    r.stream = col(stream_col);
    r.id = col(id_col);
    r.type = col(type_col);
    r.where = &where;
    if (r.id.empty()) throw InputError(where + ": empty fault_id");
    fn(r);
  }
  if (!have_header)
    throw InputError(source + (strict ? ": empty fault event log (expected the header "
                                        "t_ns,stream,index,fault_id,type,action)"
                                      : ": empty fault event log (expected a header line with "
                                        "t_ns and fault_id)"));
}

}  // namespace

std::vector<FaultWindow> parse_fault_windows(const std::string& text, const std::string& source) {
  std::map<std::string, FaultWindow> by_id;
  read_event_rows(text, source, false, [&](const EventRow& r) {
    auto [it, inserted] = by_id.try_emplace(std::string(r.id));
    FaultWindow& w = it->second;
    if (inserted) {
      w.id = std::string(r.id);
      w.t0_ns = w.t1_ns = r.t_ns;
      w.type = std::string(r.type);
    } else {
      w.t0_ns = std::min(w.t0_ns, r.t_ns);
      w.t1_ns = std::max(w.t1_ns, r.t_ns);
    }
  });
  std::vector<FaultWindow> out;
  for (auto& [id, w] : by_id) out.push_back(w);
  std::stable_sort(out.begin(), out.end(),
                   [](const FaultWindow& a, const FaultWindow& b) { return a.t0_ns < b.t0_ns; });
  return out;
}

std::vector<FaultWindow> read_fault_windows(const std::filesystem::path& file) {
  return parse_fault_windows(read_text_file(file), file.string());
}

std::vector<StreamFaultWindow> parse_stream_fault_windows(const std::string& text,
                                                          const std::string& source) {
  std::map<std::pair<std::string, std::string>, StreamFaultWindow> by_key;
  read_event_rows(text, source, true, [&](const EventRow& r) {
    const std::string stream(r.stream);
    if (stream != "cam0" && stream != "cam1" && stream != "imu")
      throw InputError(*r.where + ": stream '" + stream + "' is not valid, expected cam0|cam1|imu");
    if (r.type.empty()) throw InputError(*r.where + ": empty type");
    auto [it, inserted] = by_key.try_emplace({std::string(r.id), stream});
    StreamFaultWindow& w = it->second;
    if (inserted) {
      w.id = std::string(r.id);
      w.type = std::string(r.type);
      w.stream = stream;
      w.t0_ns = w.t1_ns = r.t_ns;
    } else {
      w.t0_ns = std::min(w.t0_ns, r.t_ns);
      w.t1_ns = std::max(w.t1_ns, r.t_ns);
    }
  });
  std::vector<StreamFaultWindow> out;
  for (auto& [key, w] : by_key) out.push_back(w);
  std::stable_sort(out.begin(), out.end(), [](const StreamFaultWindow& a,
                                              const StreamFaultWindow& b) { return a.t0_ns < b.t0_ns; });
  return out;
}

std::vector<StreamFaultWindow> read_stream_fault_windows(const std::filesystem::path& file) {
  return parse_stream_fault_windows(read_text_file(file), file.string());
}

std::vector<FaultWindowResult> fault_window_metrics(const std::vector<TimeNs>& t_ns,
                                                    const std::vector<double>& e_m,
                                                    const std::vector<FaultWindow>& windows,
                                                    const FaultWindowOptions& o,
                                                    TimeNs t_ref0_ns) {
  std::vector<FaultWindowResult> out;
  const TimeNs pre_ns = s_to_ns(o.pre_window_s), post_ns = s_to_ns(o.post_window_s);
  const TimeNs hold_ns = s_to_ns(o.recover_hold_s);
  auto rel_s = [&](TimeNs t) { return ns_to_s(t - t_ref0_ns); };
  for (const FaultWindow& w : windows) {
    FaultWindowResult r;
    r.window = w;
    double sp = 0.0, sd = 0.0, sa = 0.0;
    r.peak_m = r.peak_t_s = kNaN;
    for (std::size_t k = 0; k < t_ns.size(); ++k) {
      const TimeNs t = t_ns[k];
      const double e = e_m[k];
      const bool fin = std::isfinite(e);
      if (t >= w.t0_ns && t <= w.t1_ns + post_ns) {
        if (!fin || e > o.divergence_threshold_m) r.diverged = true;
        if (fin && !(e <= r.peak_m)) {
          r.peak_m = e;
          r.peak_t_s = rel_s(t);
        }
      }
      if (!fin) continue;
      if (t >= w.t0_ns - pre_ns && t < w.t0_ns) {
        sp += e;
        ++r.pre_count;
      } else if (t >= w.t0_ns && t <= w.t1_ns) {
        sd += e;
        ++r.during_count;
      } else if (t > w.t1_ns && t <= w.t1_ns + post_ns) {
        sa += e;
        ++r.after_count;
      }
    }
    r.pre_mean_m = r.pre_count ? sp / static_cast<double>(r.pre_count) : kNaN;
    r.during_mean_m = r.during_count ? sd / static_cast<double>(r.during_count) : kNaN;
    r.after_mean_m = r.after_count ? sa / static_cast<double>(r.after_count) : kNaN;
    r.threshold_m = std::isfinite(r.pre_mean_m)
                        ? std::max(o.recover_factor * r.pre_mean_m, r.pre_mean_m + o.recover_add_m)
                        : kNaN;
    r.time_to_recover_s = kNaN;
    if (std::isfinite(r.threshold_m)) {
      // First sample at or after t1 from which the error stays under the threshold (and
      // finite) for recover_hold_s; the series must extend that far.
      const auto k0 = static_cast<std::size_t>(
          std::lower_bound(t_ns.begin(), t_ns.end(), w.t1_ns) - t_ns.begin());
      std::size_t cand = t_ns.size();
      for (std::size_t k = k0; k < t_ns.size(); ++k) {
        const bool good = std::isfinite(e_m[k]) && e_m[k] <= r.threshold_m;
        if (!good) {
          cand = t_ns.size();
          continue;
        }
        if (cand == t_ns.size()) cand = k;
        if (t_ns[k] - t_ns[cand] >= hold_ns) {
          r.recovered = true;
          r.time_to_recover_s = std::max(0.0, ns_to_s(t_ns[cand] - w.t1_ns));
          break;
        }
      }
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace vifault::metrics
