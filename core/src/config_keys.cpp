#include "vifault/core/config_keys.hpp"

#include <cstdio>

#include "vifault/core/error.hpp"

namespace vifault {

bool Bounds::holds(double v) const {
  if (std::isnan(v) || (finite && !std::isfinite(v))) return false;
  const bool lo_ok = lo_open ? v > lo : v >= lo;
  const bool hi_ok = hi_open ? v < hi : v <= hi;
  return lo_ok && hi_ok;
}

std::string bound_number(double v) {
  if (v == std::floor(v) && std::abs(v) < 1e6) return std::to_string(static_cast<long long>(v));
  const double e = std::log10(std::abs(v));
  if (v != 0.0 && e == std::floor(e) && e >= 6.0 && std::isfinite(v))
    return std::string(v < 0 ? "-" : "") + "1e" + std::to_string(static_cast<int>(e));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string Bounds::text(const std::string& unit) const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  std::string t;
  if (has_lo && has_hi)
    t = std::string("in ") + (lo_open ? "(" : "[") + bound_number(lo) + ", " + bound_number(hi) +
        (hi_open ? ")" : "]");
  else if (has_lo)
    t = (lo_open ? "> " : ">= ") + bound_number(lo);
  else if (has_hi)
    t = (hi_open ? "< " : "<= ") + bound_number(hi);
  else
    t = "a number";
  if (finite && !has_hi) t += " and finite";
  if (!unit.empty()) t += " " + unit;
  if (!note.empty()) t += " (" + note + ")";
  return t;
}

void throw_if_invalid(const std::vector<std::string>& problems, const std::string& source,
                      const std::string& what) {
  if (problems.empty()) return;
  std::string msg = source + ": invalid " + what + ":";
  for (std::size_t i = 0; i < problems.size(); ++i)
    msg += (i ? "; " : " ") + problems[i];
  throw InputError(msg);
}

}  // namespace vifault
