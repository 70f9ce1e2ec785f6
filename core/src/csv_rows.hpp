#pragma once
// Line-by-line reading of the CSV and TUM files in core (sequence.cpp, trajectory_io.cpp):
// internal to core/src.
#include <filesystem>
#include <string>
#include <string_view>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/time.hpp"

namespace vifault::detail {

/// Calls fn(line, lineno) for every line of `text` that is neither empty nor a `#` comment
/// (trimmed), until fn returns false.
template <typename Fn>
void for_each_data_line(const std::string& text, Fn&& fn) {
  std::size_t lineno = 0;
  for (std::size_t pos = 0; pos < text.size();) {
    std::size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    const std::string_view t = trim(std::string_view(text).substr(pos, eol - pos));
    pos = eol + 1;
    ++lineno;
    if (t.empty() || t.front() == '#') continue;
    if (!fn(t, lineno)) return;
  }
}

/// Calls fn(fields, where) for every data line of a CSV file (a regular file, size-limited:
/// read_text_file), split on `sep` (' ': runs of whitespace); `where` is "FILE:LINE".
template <typename Fn>
void for_each_csv_row(const std::filesystem::path& file, char sep, Fn&& fn) {
  const std::string text = read_text_file(file);
  for_each_data_line(text, [&](std::string_view t, std::size_t lineno) {
    const auto fields = sep == ' ' ? split_ws(t) : split_fields(t, sep);
    fn(fields, file.string() + ":" + std::to_string(lineno));
    return true;
  });
}

inline void check_increasing(TimeNs prev, TimeNs t, bool first, const std::string& where) {
  if (!first && t <= prev)
    throw InputError(where + ": timestamp " + std::to_string(t) +
                     " is not after the previous one (" + std::to_string(prev) +
                     "), timestamps must increase strictly");
}

}  // namespace vifault::detail
