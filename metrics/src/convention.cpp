#include "vifault/metrics/convention.hpp"

#include "vifault/core/error.hpp"

namespace vifault::metrics {

std::string to_string(Convention c) { return c == Convention::evo ? "evo" : "vifault"; }

Convention parse_convention(const std::string& s, const std::string& where) {
  if (s == "vifault") return Convention::vifault;
  if (s == "evo") return Convention::evo;
  throw InputError(where + ": '" + s + "' is not valid, expected vifault|evo");
}

}  // namespace vifault::metrics
