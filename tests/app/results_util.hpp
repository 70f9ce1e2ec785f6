#pragma once
// Reading a campaign's results.csv and the report page in the app tests: one CSV record
// reader, the rows as named fields, and the report's number formats (scripts/report.py).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "vifault/core/io.hpp"

namespace vifault::test {

/// One CSV record, with RFC 4180 quoting (results.csv quotes its params field).
inline std::vector<std::string> csv_record(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        out.back() += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  return out;
}

using CsvRow = std::map<std::string, std::string>;

/// results.csv as rows of named fields (every row as long as the header).
inline std::vector<CsvRow> read_results_csv(const std::filesystem::path& file) {
  std::istringstream in(read_text_file(file));
  std::string line;
  std::getline(in, line);
  const auto header = csv_record(line);
  std::vector<CsvRow> rows;
  while (std::getline(in, line)) {
    const auto f = csv_record(line);
    REQUIRE_MESSAGE(f.size() == header.size(), "results.csv: " << line);
    CsvRow row;
    for (std::size_t i = 0; i < f.size(); ++i) row[header[i]] = f[i];
    rows.push_back(row);
  }
  return rows;
}

inline const std::string kDash = "\xE2\x80\x93";  // the en dash the report prints for "no number"

inline double csv_number(const std::string& s) { return s.empty() ? std::nan("") : std::stod(s); }

/// Median of the numbers that are not NaN (NaN if none).
inline double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2;
}

/// A length as the report prints it (scripts/report.py fmt_m).
inline std::string report_length(double v) {
  if (std::isnan(v)) return kDash;
  char buf[48];
  if (std::fabs(v) < 1.0)
    std::snprintf(buf, sizeof buf, "%.2f cm", 100 * v);
  else
    std::snprintf(buf, sizeof buf, "%.2f m", v);
  return buf;
}

inline std::string html_unescape(std::string s) {
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#x27;", "'"}, {"&amp;", "&"}})
    for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
      s.replace(p, from.size(), to);
  return s;
}

}  // namespace vifault::test
