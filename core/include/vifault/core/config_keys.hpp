#pragma once
// One list of a config struct's keys: each key once, with its member, its bounds or choices and
// its unit. Reading (strict, through JsonReader), writing (the effective config, in the
// list's order) and the bound checks of validate() all come from that list, so a key cannot be
// read but not written, or written under another name.
//
//   const ConfigKeys<FooConfig>& foo_keys() {
//     static const ConfigKeys<FooConfig> k = ConfigKeys<FooConfig>()
//         .number("sigma_px", &FooConfig::sigma_px, Bounds::positive(), "px")
//         .integer("max_clones", &FooConfig::max_clones, Bounds::in(3, 40))
//         .choice("policy", &FooConfig::policy, {Policy::kA, Policy::kB});  // names: to_string
//     return k;
//   }
//
// Cross-field rules stay in validate(), after the list's checks.
#include <cmath>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "vifault/core/config.hpp"

namespace vifault {

/// The values a number key accepts: lo and hi (each open or closed, infinite when absent),
/// finiteness, and a note for the message ("0: off").
struct Bounds {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  bool finite = false;  ///< infinity is refused too (NaN always is)
  std::string note;

  static Bounds any() { return {}; }
  static Bounds positive() { return above(0.0); }
  static Bounds above(double lo) { return range(lo, kInf, true, false); }        ///< > lo
  static Bounds at_least(double lo) { return range(lo, kInf, false, false); }    ///< >= lo
  static Bounds below(double hi) { return range(-kInf, hi, false, true); }       ///< < hi
  static Bounds at_most(double hi) { return range(-kInf, hi, false, false); }    ///< <= hi
  static Bounds in(double lo, double hi) { return range(lo, hi, false, false); }       ///< [lo, hi]
  static Bounds in_open(double lo, double hi) { return range(lo, hi, true, true); }    ///< (lo, hi)
  static Bounds above_to(double lo, double hi) { return range(lo, hi, true, false); }  ///< (lo, hi]
  static Bounds from_below(double lo, double hi) { return range(lo, hi, false, true); }  ///< [lo, hi)
  static Bounds range(double lo, double hi, bool lo_open, bool hi_open) {
    Bounds b;
    b.lo = lo;
    b.hi = hi;
    b.lo_open = lo_open;
    b.hi_open = hi_open;
    return b;
  }
  Bounds finite_only() const {
    Bounds b = *this;
    b.finite = true;
    return b;
  }
  Bounds with_note(std::string n) const {
    Bounds b = *this;
    b.note = std::move(n);
    return b;
  }

  bool holds(double v) const;
  /// "> 0", ">= 3", "< 1", "in [3, 40]", "in (0, 1] s", with the unit and the note.
  std::string text(const std::string& unit = {}) const;
};

/// A bound number in a message: integers as integers, powers of ten from 1e6 as "1eN".
std::string bound_number(double v);

template <class S>
class ConfigKeys {
 public:
  using Problems = std::vector<std::string>;

  /// A double member (or one reached through `ref`, e.g. a nested struct's).
  ConfigKeys& number(const std::string& key, double S::*m, Bounds b = {}, std::string unit = {}) {
    return number(key, [m](S& s) -> double& { return s.*m; }, std::move(b), std::move(unit));
  }
  ConfigKeys& number(const std::string& key, std::function<double&(S&)> ref, Bounds b,
                     std::string unit = {}) {
    Entry e;
    e.key = key;
    e.read = [key, ref](JsonReader& r, S& s) { r.get(key, ref(s)); };
    e.write = [key, ref](const S& s, Json& j) { j[key] = ref(const_cast<S&>(s)); };
    e.check = [key, ref, b, unit](const S& s, Problems& p) {
      if (!b.holds(ref(const_cast<S&>(s)))) p.push_back(key + " must be " + b.text(unit));
    };
    entries_.push_back(std::move(e));
    return *this;
  }
  /// An integer member of type I (int, std::uint64_t, ...); checked as it is read and in
  /// check().
  template <class I>
  ConfigKeys& integer(const std::string& key, I S::*m, Bounds b = {}) {
    Entry e;
    e.key = key;
    // Out of its bounds an integer is refused where it is read, naming the file and the key.
    e.read = [key, m, b](JsonReader& r, S& s) {
      r.get(key, s.*m);
      if (r.has(key) && !b.holds(static_cast<double>(s.*m)))
        r.fail(key, "value " + std::to_string(s.*m) + " out of range, expected " + b.text());
    };
    e.write = [key, m](const S& s, Json& j) { j[key] = s.*m; };
    e.check = [key, m, b](const S& s, Problems& p) {
      if (!b.holds(static_cast<double>(s.*m))) p.push_back(key + " must be " + b.text());
    };
    entries_.push_back(std::move(e));
    return *this;
  }
  ConfigKeys& flag(const std::string& key, bool S::*m) {
    Entry e;
    e.key = key;
    e.read = [key, m](JsonReader& r, S& s) { r.get(key, s.*m); };
    e.write = [key, m](const S& s, Json& j) { j[key] = s.*m; };
    entries_.push_back(std::move(e));
    return *this;
  }
  /// A string member; `allowed` empty: any string.
  ConfigKeys& text(const std::string& key, std::string S::*m, std::set<std::string> allowed = {}) {
    Entry e;
    e.key = key;
    e.read = [key, m, allowed](JsonReader& r, S& s) {
      if (allowed.empty())
        r.get(key, s.*m);
      else
        r.get_enum(key, s.*m, allowed);
    };
    e.write = [key, m](const S& s, Json& j) { j[key] = s.*m; };
    e.check = [key, m, allowed](const S& s, Problems& p) {
      if (!allowed.empty() && !allowed.count(s.*m))
        p.push_back(key + " must be one of " + join(allowed) + ", got '" + s.*m + "'");
    };
    entries_.push_back(std::move(e));
    return *this;
  }
  /// An enum member taking one of `values`, each named in JSON by its `to_string` (found by
  /// argument-dependent lookup; parsed at this boundary, an enum after it).
  template <class E>
  ConfigKeys& choice(const std::string& key, E S::*m, const std::vector<E>& values) {
    std::vector<std::pair<E, std::string>> names;
    std::set<std::string> allowed;
    for (const E v : values) {
      names.emplace_back(v, to_string(v));
      allowed.insert(names.back().second);
    }
    Entry e;
    e.key = key;
    e.read = [key, m, names, allowed](JsonReader& r, S& s) {
      if (!r.has(key)) return;
      std::string v;
      r.get_enum(key, v, allowed);
      for (const auto& [value, name] : names)
        if (name == v) s.*m = value;
    };
    e.write = [key, m, names](const S& s, Json& j) {
      for (const auto& [value, name] : names)
        if (value == s.*m) j[key] = name;
    };
    entries_.push_back(std::move(e));
    return *this;
  }

  /// Reads every listed key present in `r` (the defaults stay for the others).
  void read(JsonReader& r, S& s) const {
    for (const Entry& e : entries_) e.read(r, s);
  }
  /// Writes every listed key, in the list's order.
  void write(const S& s, Json& j) const {
    for (const Entry& e : entries_) e.write(s, j);
  }
  /// The bound and choice problems of `s`, one message per key, in the list's order.
  void check(const S& s, Problems& out) const {
    for (const Entry& e : entries_)
      if (e.check) e.check(s, out);
  }
  /// The keys, in order.
  std::vector<std::string> keys() const {
    std::vector<std::string> k;
    for (const Entry& e : entries_) k.push_back(e.key);
    return k;
  }

 private:
  struct Entry {
    std::string key;
    std::function<void(JsonReader&, S&)> read;
    std::function<void(const S&, Json&)> write;
    std::function<void(const S&, Problems&)> check;
  };
  static std::string join(const std::set<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  }
  std::vector<Entry> entries_;
};

/// Throws one InputError "<source>: invalid <what>: <problem>; <problem>" if `problems` is not
/// empty (the one message format of every config's validation).
void throw_if_invalid(const std::vector<std::string>& problems, const std::string& source,
                      const std::string& what);

}  // namespace vifault
