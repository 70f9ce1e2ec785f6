// The range check of the numeric command-line options (vifault/app/command.hpp).
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

#include "vifault/app/command.hpp"
#include "vifault/core/io.hpp"

namespace vifault::app {

namespace {

std::string in_quotes(const std::string& s) { return "'" + s + "'"; }

/// "-12", "+12", "12" as decimal digits (no spaces, no base prefix); false otherwise.
template <typename T>
bool parse_decimal(const std::string& s, T& out, bool& overflow) {
  overflow = false;
  std::string_view v = s;
  if (v.size() > 1 && v.front() == '+' && v[1] != '-') v.remove_prefix(1);
  if (v.empty()) return false;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), out, 10);
  if (r.ptr != v.data() + v.size()) return false;
  if (r.ec == std::errc::result_out_of_range) {
    overflow = true;
    return false;
  }
  return r.ec == std::errc();
}

template <typename T>
CLI::Validator integer_check(T lo, T hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  return CLI::Validator(
      [lo, hi, range](std::string& s) -> std::string {
        T v{};
        bool overflow = false;
        if (!parse_decimal(s, v, overflow)) {
          // A digit string too long for the type is out of range; a minus sign for an
          // unsigned option is below it (CLI11 would read "-1" as 2^64-1).
          const bool digits =
              !s.empty() && s.find_first_not_of("+-0123456789") == std::string::npos;
          if (overflow || (digits && s.front() == '-'))
            return in_quotes(s) + " is out of range, expected an integer in " + range;
          return in_quotes(s) + " is not a decimal integer, expected one in " + range;
        }
        if (v < lo || v > hi)
          return in_quotes(s) + " is out of range, expected an integer in " + range;
        s = std::to_string(v);
        return {};
      },
      "", "vifault_integer_in");
}

}  // namespace

CLI::Validator real_in(double lo, double hi, bool lo_open) {
  const std::string range =
      (lo_open ? "(" : "[") + format_double(lo) + ", " + format_double(hi) + "]";
  return CLI::Validator(
      [lo, hi, lo_open, range](std::string& s) -> std::string {
        // The reading CLI11 makes afterwards (strtold, then double), so the value checked is
        // the value used.
        const char* b = s.c_str();
        char* end = nullptr;
        errno = 0;
        const long double ld = s.empty() ? 0.0L : std::strtold(b, &end);
        if (s.empty() || end != b + s.size() || std::isspace(static_cast<unsigned char>(s[0])))
          return in_quotes(s) + " is not a number, expected one in " + range;
        const double v = static_cast<double>(ld);
        if (!std::isfinite(v))
          return in_quotes(s) + " is not a finite number, expected one in " + range;
        if (s.find_first_of("xX") != std::string::npos)
          return in_quotes(s) + " is not a decimal number, expected one in " + range;
        if (v < lo || v > hi || (lo_open && v == lo))
          return in_quotes(s) + " is out of range, expected a number in " + range;
        return {};
      },
      "", "vifault_real_in");
}

CLI::Validator integer_in(long long lo, long long hi) { return integer_check<long long>(lo, hi); }

CLI::Validator unsigned_in(std::uint64_t lo, std::uint64_t hi) {
  return integer_check<std::uint64_t>(lo, hi);
}

}  // namespace vifault::app
