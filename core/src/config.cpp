#include "vifault/core/config.hpp"

#include <cmath>
#include <limits>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace vifault {

Json parse_json_text(const std::string& text, const std::string& source) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    // Translate the byte offset into line:column.
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    const auto p = what.find("syntax error");
    if (p != std::string::npos) what = what.substr(p);
    throw InputError(source + ":" + std::to_string(line) + ":" + std::to_string(col) +
                     ": invalid JSON: " + what);
  } catch (const Json::exception& e) {
    // nlohmann throws out_of_range (406) for a number that does not fit a double (1e400).
    std::string what = e.what();
    const auto p = what.find("] ");
    if (p != std::string::npos) what = what.substr(p + 2);
    throw InputError(source + ": invalid JSON: " + what + " (numbers must fit a double)");
  }
}

Json load_json_file(const std::filesystem::path& file) {
  const std::string text = read_text_file(file);
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw InputError(file.string() + ": file is empty, expected JSON");
  return parse_json_text(text, file.string());
}

JsonReader::JsonReader(const Json& j, std::string source, std::string path)
    : j_(j), source_(std::move(source)), path_(std::move(path)) {
  if (!j_.is_object())
    throw InputError(source_ + ": " + (path_.empty() ? std::string("top level") : "key '" + path_ + "'") +
                     ": expected a JSON object");
}

std::string JsonReader::key_path(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void JsonReader::fail(const std::string& key, const std::string& what) const {
  throw InputError(source_ + ": key '" + key_path(key) + "': " + what);
}

bool JsonReader::has(const std::string& key) const { return j_.contains(key); }

const Json& JsonReader::at(const std::string& key) {
  used_.insert(key);
  return j_.at(key);
}

const Json* JsonReader::raw(const std::string& key) {
  if (!has(key)) return nullptr;
  return &at(key);
}

void JsonReader::get(const std::string& key, double& out) {
  if (!has(key)) return;
  const Json& v = at(key);
  if (!v.is_number()) fail(key, "expected a number, got " + v.dump());
  out = v.get<double>();
  if (!std::isfinite(out)) fail(key, "expected a finite number");
}

void JsonReader::get(const std::string& key, long long& out) {
  if (!has(key)) return;
  const Json& v = at(key);
  if (v.is_number_integer()) {
    out = v.get<long long>();
  } else if (v.is_number_float() && std::floor(v.get<double>()) == v.get<double>() &&
             std::abs(v.get<double>()) < 9e15) {
    out = static_cast<long long>(v.get<double>());
  } else {
    fail(key, "expected an integer, got " + v.dump());
  }
}

void JsonReader::get(const std::string& key, int& out) {
  if (!has(key)) return;
  long long x = out;
  get(key, x);
  if (x < std::numeric_limits<int>::min() || x > std::numeric_limits<int>::max())
    fail(key, "integer out of range");
  out = static_cast<int>(x);
}

void JsonReader::get(const std::string& key, unsigned long long& out) {
  if (!has(key)) return;
  const Json& v = at(key);
  if (v.is_number_unsigned()) {
    out = v.get<unsigned long long>();
  } else if (v.is_number_integer()) {
    fail(key, "expected a non-negative integer, got " + v.dump());
  } else {
    fail(key, "expected a non-negative integer, got " + v.dump());
  }
}

void JsonReader::get(const std::string& key, unsigned long& out) {
  unsigned long long x = out;
  get(key, x);
  out = static_cast<unsigned long>(x);
}

void JsonReader::get(const std::string& key, bool& out) {
  if (!has(key)) return;
  const Json& v = at(key);
  if (!v.is_boolean()) fail(key, "expected true or false, got " + v.dump());
  out = v.get<bool>();
}

void JsonReader::get(const std::string& key, std::string& out) {
  if (!has(key)) return;
  const Json& v = at(key);
  if (!v.is_string()) fail(key, "expected a string, got " + v.dump());
  out = v.get<std::string>();
}

void JsonReader::get(const std::string& key, std::vector<double>& out) {
  if (!has(key)) return;
  const Json& v = at(key);
  if (!v.is_array()) fail(key, "expected an array of numbers, got " + v.dump());
  std::vector<double> r;
  for (const auto& e : v) {
    if (!e.is_number()) fail(key, "expected an array of numbers, got element " + e.dump());
    r.push_back(e.get<double>());
  }
  out = std::move(r);
}

void JsonReader::get_in(const std::string& key, double& out, double lo, double hi) {
  get(key, out);
  if (has(key) && !(out >= lo && out <= hi))
    fail(key, "value " + std::to_string(out) + " out of range, expected " + std::to_string(lo) +
                  " .. " + std::to_string(hi));
}

void JsonReader::get_in(const std::string& key, int& out, int lo, int hi) {
  get(key, out);
  if (has(key) && !(out >= lo && out <= hi))
    fail(key, "value " + std::to_string(out) + " out of range, expected " + std::to_string(lo) +
                  " .. " + std::to_string(hi));
}

void JsonReader::get_enum(const std::string& key, std::string& out,
                          const std::set<std::string>& allowed) {
  get(key, out);
  if (has(key) && !allowed.count(out)) {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    fail(key, "'" + out + "' is not one of: " + list);
  }
}

JsonReader JsonReader::child(const std::string& key) {
  static const Json kEmpty = Json::object();
  if (!has(key)) return JsonReader(kEmpty, source_, key_path(key));
  const Json& v = at(key);
  if (!v.is_object()) fail(key, "expected an object, got " + v.dump());
  return JsonReader(v, source_, key_path(key));
}

void JsonReader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (!used_.count(it.key())) fail(it.key(), "unknown key");
  }
}

}  // namespace vifault
