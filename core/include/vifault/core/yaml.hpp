#pragma once
// The one reader of YAML files (sensor.yaml, Kalibr calibrations) on yaml-cpp.
#include <filesystem>

#include <yaml-cpp/yaml.h>

namespace vifault {

/// Parses a YAML file. InputError "FILE: file not found" for a missing one, "FILE:LINE:
/// invalid YAML: ..." for a syntax error, and "FILE:LINE: key 'a.b' given twice" for a mapping
/// that repeats a key (yaml-cpp keeps both pairs and a lookup returns the first, so the second
/// would be silently ignored).
YAML::Node load_yaml_file(const std::filesystem::path& file);

}  // namespace vifault
