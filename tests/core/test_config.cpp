#include <doctest/doctest.h>

#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

using namespace vifault;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("strict JSON reader: defaults, unknown keys, wrong types, ranges") {
  const Json j = parse_json_text(R"({"rate_hz": 200, "name": "x", "sub": {"k": true}, "typo": 1})",
                                 "cfg.json");
  JsonReader r(j, "cfg.json");
  double rate = 0;
  std::string name;
  int missing = 5;
  r.get_in("rate_hz", rate, 1, 1000);
  r.get("name", name);
  r.get("missing", missing);
  CHECK(rate == 200);
  CHECK(name == "x");
  CHECK(missing == 5);
  auto sub = r.child("sub");
  bool k = false;
  sub.get("k", k);
  sub.finish();
  CHECK(k);
  const std::string e = error_of([&] { r.finish(); });
  CHECK(e.find("cfg.json") != std::string::npos);
  CHECK(e.find("'typo'") != std::string::npos);
  CHECK(e.find("unknown key") != std::string::npos);

  JsonReader r2(j, "cfg.json");
  int as_int = 0;
  CHECK(error_of([&] { r2.get("name", as_int); }).find("expected an integer") != std::string::npos);
  double low = 0;
  CHECK(error_of([&] { r2.get_in("rate_hz", low, 0, 100); }).find("out of range") != std::string::npos);
  CHECK(error_of([&] { r2.child("name"); }).find("expected an object") != std::string::npos);
}

TEST_CASE("JSON syntax errors name file, line and column") {
  const std::string e = error_of([] { parse_json_text("{\n  \"a\": 1,\n  oops\n}", "p.json"); });
  CHECK(e.find("p.json:3:") != std::string::npos);
}

TEST_CASE("empty or missing JSON files are input errors") {
  test::TempDir d;
  write_text_file(d.path / "empty.json", "  \n");
  CHECK(error_of([&] { load_json_file(d.path / "empty.json"); }).find("empty") != std::string::npos);
  CHECK(error_of([&] { load_json_file(d.path / "nope.json"); }).find("cannot open") != std::string::npos);
}

TEST_CASE("number parsing is strict") {
  CHECK(parse_double("1.5e-3", "w") == doctest::Approx(1.5e-3));
  CHECK_THROWS_AS(parse_double("nan", "w"), InputError);
  CHECK_THROWS_AS(parse_double("inf", "w"), InputError);
  CHECK_THROWS_AS(parse_double("1.0x", "w"), InputError);
  CHECK_THROWS_AS(parse_double("", "w"), InputError);
  CHECK(parse_int64("1403715273262142976", "w") == 1403715273262142976LL);
  CHECK_THROWS_AS(parse_int64("12.5", "w"), InputError);
}

TEST_CASE("AtomicOutputDir: refuses existing output, leaves nothing on failure, commits") {
  test::TempDir d;
  const auto target = d.path / "out";
  {
    AtomicOutputDir o(target, false);
    write_text_file(o.path() / "a.txt", "x");
  }  // not committed
  CHECK_FALSE(std::filesystem::exists(target));
  CHECK(std::filesystem::is_empty(d.path));
  {
    AtomicOutputDir o(target, false);
    write_text_file(o.path() / "a.txt", "x");
    o.commit();
  }
  CHECK(read_text_file(target / "a.txt") == "x");
  CHECK_THROWS_AS(AtomicOutputDir(target, false), InputError);
  {
    AtomicOutputDir o(target, true);
    write_text_file(o.path() / "b.txt", "y");
    o.commit();
  }
  CHECK_FALSE(std::filesystem::exists(target / "a.txt"));
  CHECK(read_text_file(target / "b.txt") == "y");
}
