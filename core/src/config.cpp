#include "vifault/core/config.hpp"

#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace vifault {

namespace {

/// The line of the `ordinal`-th object key (1-based, in text order) of a JSON text: a string
/// followed by ':' is a key; strings hold no raw newline in JSON.
std::size_t line_of_key(const std::string& text, std::size_t ordinal) {
  std::size_t line = 1, n = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '\n') ++line;
    if (text[i] != '"') continue;
    std::size_t j = i + 1;
    while (j < text.size() && text[j] != '"') j += text[j] == '\\' ? 2 : 1;
    std::size_t k = j + 1;
    while (k < text.size() &&
           (text[k] == ' ' || text[k] == '\t' || text[k] == '\r' || text[k] == '\n'))
      ++k;
    if (k < text.size() && text[k] == ':' && ++n == ordinal) return line;
    i = j;
  }
  return 0;
}

/// Where the parser is: one frame per open object (its keys so far, the current one) or array
/// (the index of the current element).
struct JsonFrame {
  bool object = true;
  std::set<std::string> keys;
  std::string key;
  std::size_t index = 0;
};

std::string frame_path(const std::vector<JsonFrame>& frames, const std::string& key) {
  std::string p;
  for (std::size_t i = 0; i + 1 < frames.size(); ++i) {
    const JsonFrame& f = frames[i];
    if (f.object)
      p += (p.empty() ? "" : ".") + f.key;
    else
      p += "[" + std::to_string(f.index) + "]";
  }
  return p + (p.empty() ? "" : ".") + key;
}

}  // namespace

Json parse_json_text(const std::string& text, const std::string& source) {
  // nlohmann keeps one value of a key given twice and drops the other without a word; a
  // config whose second "max_clones" silently wins (or loses) is refused instead.
  std::vector<JsonFrame> frames;
  std::size_t keys = 0;
  std::string duplicate;  // key path of the first duplicate
  std::size_t duplicate_ordinal = 0;
  const auto element_done = [&] {
    if (!frames.empty() && !frames.back().object) ++frames.back().index;
  };
  const Json::parser_callback_t track = [&](int, Json::parse_event_t ev, Json& parsed) {
    switch (ev) {
      case Json::parse_event_t::object_start:
        frames.push_back(JsonFrame{});
        break;
      case Json::parse_event_t::array_start:
        frames.push_back(JsonFrame{false, {}, {}, 0});
        break;
      case Json::parse_event_t::key: {
        ++keys;
        JsonFrame& f = frames.back();
        f.key = parsed.get_ref<const std::string&>();
        if (!f.keys.insert(f.key).second && duplicate.empty()) {
          duplicate = frame_path(frames, f.key);
          duplicate_ordinal = keys;
        }
        break;
      }
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        frames.pop_back();
        element_done();
        break;
      case Json::parse_event_t::value:
        element_done();
        break;
    }
    return true;
  };
  try {
    Json j = Json::parse(text, track);
    if (!duplicate.empty())
      throw InputError(source + ":" + std::to_string(line_of_key(text, duplicate_ordinal)) +
                       ": key '" + duplicate + "' given twice (a key may appear once per object)");
    return j;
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
