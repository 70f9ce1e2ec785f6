#pragma once
// Strict JSON config reading on nlohmann::json. Every config struct is parsed with a
// JsonReader that knows the file and key path; unknown keys, wrong types and out-of-range
// values throw InputError naming "<file>: key '<path>': <what is wrong>, expected <valid>".
#include <filesystem>
#include <functional>
#include <optional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

namespace vifault {

using Json = nlohmann::ordered_json;

/// Parses a JSON file; syntax errors are reported as "<file>:<line>:<col>: ...".
Json load_json_file(const std::filesystem::path& file);
Json parse_json_text(const std::string& text, const std::string& source);

class JsonReader {
 public:
  /// `source` names the file (or "--config"), `path` the key prefix ("" for the top level).
  JsonReader(const Json& j, std::string source, std::string path = "");

  bool has(const std::string& key) const;
  /// Reads key into `out` if present (keeps the default otherwise); type errors throw.
  void get(const std::string& key, double& out);
  void get(const std::string& key, int& out);
  void get(const std::string& key, long long& out);
  void get(const std::string& key, unsigned long long& out);
  void get(const std::string& key, unsigned long& out);  ///< std::uint64_t on LP64
  void get(const std::string& key, bool& out);
  void get(const std::string& key, std::string& out);
  void get(const std::string& key, std::vector<double>& out);
  /// Reads a number and checks lo <= x <= hi.
  void get_in(const std::string& key, double& out, double lo, double hi);
  void get_in(const std::string& key, int& out, int lo, int hi);
  /// Reads a string that must be one of `allowed`.
  void get_enum(const std::string& key, std::string& out, const std::set<std::string>& allowed);
  /// A child object reader (throws if key present and not an object). Marks key as used.
  JsonReader child(const std::string& key);
  const Json* raw(const std::string& key);  ///< marks used; nullptr if absent

  /// Throws for the first key that was never read (a typo is never silently ignored).
  void finish() const;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
  std::string key_path(const std::string& key) const;
  const std::string& source() const { return source_; }
  const Json& json() const { return j_; }

 private:
  const Json& at(const std::string& key);
  const Json& j_;
  std::string source_;
  std::string path_;
  std::set<std::string> used_;
};

}  // namespace vifault
