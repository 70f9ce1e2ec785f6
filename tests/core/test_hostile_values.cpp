// Values a careless or hostile input may carry to the core readers and writers: keys given
// twice (JSON and YAML), times at the edges of int64 nanoseconds, negative times.
#include <doctest/doctest.h>

#include <functional>
#include <limits>

#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/core/yaml.hpp"

using namespace vifault;
namespace fs = std::filesystem;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}
}  // namespace

TEST_CASE("JSON: a key given twice in one object is an error naming file, line and key path") {
  // nlohmann alone keeps one of the two values without a word.
  const std::string top = error_of([] { parse_json_text(R"({"a": 1, "a": 2})", "c.json"); });
  CHECK(has(top, "c.json:1: key 'a' given twice"));
  const std::string nested = error_of([] {
    parse_json_text(
        "{\"msckf\": {\n  \"max_clones\": 10,\n  \"sigma_px\": 1,\n  \"max_clones\": 20}}",
        "vio.json");
  });
  CHECK(has(nested, "vio.json:4: key 'msckf.max_clones' given twice"));
  const std::string in_array = error_of([] {
    parse_json_text(R"({"faults": [{"id": "a"}, {"id": "b", "type": "x",
  "type": "y"}]})",
                    "plan.json");
  });
  CHECK(has(in_array, "plan.json:2: key 'faults[1].type' given twice"));
  // A key named like a value, or escaped quotes inside strings, do not confuse the line.
  const std::string tricky = error_of(
      [] { parse_json_text("{\"s\": \"k\\\": \",\n \"k\": [\"k\"],\n \"k\": 1}", "t.json"); });
  CHECK(has(tricky, "t.json:3: key 'k' given twice"));
  // The same key in different objects, in sibling array elements, or as a value is fine.
  CHECK_NOTHROW(parse_json_text(
      R"({"a": {"x": 1}, "b": {"x": 2}, "l": [{"x": 1}, {"x": 2}], "v": "a"})", "ok.json"));
  // The parse itself is unchanged (order kept, numbers exact).
  const Json j = parse_json_text(R"({"z": 1, "a": [1.5, {"b": null}]})", "ok.json");
  CHECK(j.dump() == R"({"z":1,"a":[1.5,{"b":null}]})");
}

TEST_CASE("YAML: a key given twice in one mapping is an error naming file, line and key path") {
  test::TempDir d("yaml_dup");
  const fs::path f = d.path / "sensor.yaml";
  write_text_file(f, "rate_hz: 20\nresolution: [752, 480]\nrate_hz: 200\n");
  // yaml-cpp keeps both pairs; a lookup returns the first, so the second would be ignored.
  CHECK(has(error_of([&] { load_yaml_file(f); }), f.string() + ":3: key 'rate_hz' given twice"));
  write_text_file(f, "T_BS:\n  cols: 4\n  rows: 4\n  cols: 4\n  data: [1]\n");
  CHECK(has(error_of([&] { load_yaml_file(f); }), f.string() + ":4: key 'T_BS.cols' given twice"));
  write_text_file(f, "cams:\n  - {a: 1, b: 2}\n  - {a: 1, a: 2}\n");
  CHECK(has(error_of([&] { load_yaml_file(f); }), ":3: key 'cams[1].a' given twice"));
  write_text_file(f, "a: {x: 1}\nb: {x: 2}\nl: [x, x]\n");
  CHECK_NOTHROW(load_yaml_file(f));
  // Syntax errors and missing files keep their messages.
  write_text_file(f, "rate_hz: [1, 2\n");
  CHECK(has(error_of([&] { load_yaml_file(f); }), "invalid YAML"));
  CHECK(has(error_of([&] { load_yaml_file(d.path / "none.yaml"); }), "none.yaml: file not found"));
}

TEST_CASE("times in seconds: every int64 nanosecond time is written so that it reads back") {
  const long long kMin = std::numeric_limits<long long>::min();
  const long long kMax = std::numeric_limits<long long>::max();
  CHECK(format_seconds(0) == "0.000000000");
  CHECK(format_seconds(1403715273262142976LL) == "1403715273.262142976");
  // Sign first: "-1.-500000000" and "0.-500000000" (sign lost) were written before.
  CHECK(format_seconds(-1500000000LL) == "-1.500000000");
  CHECK(format_seconds(-500000000LL) == "-0.500000000");
  CHECK(format_seconds(-1LL) == "-0.000000001");
  CHECK(format_seconds(kMax) == "9223372036.854775807");
  CHECK(format_seconds(kMin) == "-9223372036.854775808");
  for (long long t :
       {0LL, 1LL, -1LL, -500000000LL, -1500000000LL, 999999999LL, -999999999LL,
        1403715273262142976LL, -1403715273262142976LL, kMax, kMin, kMax - 1, kMin + 1})
    CHECK(parse_seconds_to_ns(format_seconds(t), "t") == t);
  // One past either end is refused.
  CHECK(has(error_of([] { parse_seconds_to_ns("9223372036.854775808", "x:1"); }), "not a time"));
  CHECK(has(error_of([] { parse_seconds_to_ns("-9223372036.854775809", "x:1"); }), "not a time"));
  CHECK(has(error_of([] { parse_seconds_to_ns("9223372037", "x:1"); }), "not a time"));

  // write_tum / read_tum round trip with negative and extreme stamps.
  test::TempDir d("tum_times");
  std::vector<StampedPose> poses;
  for (long long t : {kMin, -1500000000LL, -500000000LL, 0LL, 1LL, kMax}) {
    StampedPose p;
    p.t_ns = t;
    poses.push_back(p);
  }
  write_tum(d.path / "t.tum", poses);
  const auto back = read_tum(d.path / "t.tum");
  REQUIRE(back.size() == poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) CHECK(back[i].t_ns == poses[i].t_ns);
}
