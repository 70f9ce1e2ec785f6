#include "vifault/core/yaml.hpp"

#include <set>
#include <string>

#include "vifault/core/error.hpp"

namespace vifault {

namespace {

/// The first mapping key given twice under `n` (depth first, in file order): its dotted path
/// and line; false if none.
bool find_duplicate_key(const YAML::Node& n, const std::string& path, std::string& key, int& line) {
  if (n.IsMap()) {
    std::set<std::string> seen;
    for (const auto& kv : n) {
      // A key that is not a scalar (a list or mapping as a key) is compared as written.
      const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : YAML::Dump(kv.first);
      const std::string p = path.empty() ? k : path + "." + k;
      if (!seen.insert(k).second) {
        key = p;
        line = kv.first.Mark().line + 1;
        return true;
      }
      if (find_duplicate_key(kv.second, p, key, line)) return true;
    }
  } else if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i)
      if (find_duplicate_key(n[i], path + "[" + std::to_string(i) + "]", key, line)) return true;
  }
  return false;
}

}  // namespace

YAML::Node load_yaml_file(const std::filesystem::path& file) {
  if (!std::filesystem::exists(file)) throw InputError(file.string() + ": file not found");
  YAML::Node y;
  try {
    y = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw InputError(file.string() + ": cannot open for reading");
  } catch (const YAML::Exception& e) {
    throw InputError(file.string() + ":" + std::to_string(e.mark.line + 1) +
                     ": invalid YAML: " + e.msg);
  }
  std::string key;
  int line = 0;
  if (find_duplicate_key(y, "", key, line))
    throw InputError(file.string() + ":" + std::to_string(line) + ": key '" + key +
                     "' given twice (a key may appear once per mapping)");
  return y;
}

}  // namespace vifault
