#pragma once
// Readers for the outputs of `vifault run` that the end-to-end and fault-fuzzing tests check:
// health.csv / estimate.csv as tables (columns by header name, rows by nominal frame) and
// fault_events.csv as a list of events.
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace vifault::e2e {

/// A CSV file whose first line is the header (a leading '#' is dropped); later lines starting
/// with '#' and empty lines are skipped.
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;

  std::size_t size() const { return rows.size(); }
  bool has(const std::string& name) const {
    for (const auto& h : header)
      if (h == name) return true;
    return false;
  }
  /// Column index of `name`; throws when the header lacks it (a renamed column must fail the
  /// test, not read zeros).
  std::size_t col(const std::string& name) const {
    for (std::size_t c = 0; c < header.size(); ++c)
      if (header[c] == name) return c;
    throw std::runtime_error("CSV has no column '" + name + "'");
  }
  const std::string& cell(std::size_t row, const std::string& name) const {
    const std::size_t c = col(name);
    if (row >= rows.size() || c >= rows[row].size())
      throw std::runtime_error("CSV row " + std::to_string(row) + " has no column '" + name + "'");
    return rows[row][c];
  }
  double num(std::size_t row, const std::string& name) const {
    return std::strtod(cell(row, name).c_str(), nullptr);
  }
  long long integer(std::size_t row, const std::string& name) const {
    return std::strtoll(cell(row, name).c_str(), nullptr, 10);
  }
};

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream s(line);
  std::string x;
  while (std::getline(s, x, ',')) f.push_back(x);
  if (!line.empty() && line.back() == ',') f.emplace_back();
  return f;
}

inline CsvTable read_csv_table(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read " + file.string());
  CsvTable t;
  std::string line;
  bool first = true;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (first) {
      t.header = split_csv_line(line[0] == '#' ? line.substr(1) : line);
      first = false;
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    t.rows.push_back(split_csv_line(line));
  }
  return t;
}

/// One row of fault_events.csv (t_ns and index are nominal, before any time fault).
struct FaultEvent {
  std::int64_t t_ns = 0;
  std::string stream;  ///< cam0, cam1 or imu
  std::int64_t index = 0;
  std::string fault_id, type, action;
};

inline std::vector<FaultEvent> read_fault_events(const std::filesystem::path& file) {
  const CsvTable t = read_csv_table(file);
  std::vector<FaultEvent> ev;
  for (std::size_t r = 0; r < t.size(); ++r) {
    FaultEvent e;
    e.t_ns = t.integer(r, "t_ns");
    e.stream = t.cell(r, "stream");
    e.index = t.integer(r, "index");
    e.fault_id = t.cell(r, "fault_id");
    e.type = t.cell(r, "type");
    e.action = t.cell(r, "action");
    ev.push_back(std::move(e));
  }
  return ev;
}

/// True for the actions that remove a camera frame from the stream (docs/faults.md).
inline bool is_frame_removal(const std::string& action) {
  return action == "dropped" || action == "dropped_no_delayed_frame" ||
         action == "dropped_out_of_order";
}

/// Nominal indices of `stream` with an event whose action starts with `action_prefix`.
inline std::set<std::int64_t> event_indices(const std::vector<FaultEvent>& ev,
                                            const std::string& stream,
                                            const std::string& action_prefix) {
  std::set<std::int64_t> s;
  for (const auto& e : ev)
    if (e.stream == stream && e.action.rfind(action_prefix, 0) == 0) s.insert(e.index);
  return s;
}

/// Nominal frame indices of camera `cam` (0, 1) removed by any fault.
inline std::set<std::int64_t> removed_frames(const std::vector<FaultEvent>& ev, int cam) {
  std::set<std::int64_t> s;
  const std::string stream = "cam" + std::to_string(cam);
  for (const auto& e : ev)
    if (e.stream == stream && is_frame_removal(e.action)) s.insert(e.index);
  return s;
}

/// Row of a per-frame table (health.csv) for each nominal frame index, from its "index" column.
inline std::map<std::int64_t, std::size_t> rows_by_index(const CsvTable& t) {
  std::map<std::int64_t, std::size_t> m;
  for (std::size_t r = 0; r < t.size(); ++r) m[t.integer(r, "index")] = r;
  return m;
}

}  // namespace vifault::e2e
