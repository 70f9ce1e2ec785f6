#include <doctest/doctest.h>

#include <cmath>
#include <limits>

#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/config_keys.hpp"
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

namespace {

enum class Mode { kA, kB };
const char* to_string(Mode m) { return m == Mode::kA ? "a" : "b"; }
struct Demo {
  double sigma_px = 1.0;
  int clones = 10;
  bool fej = true;
  Mode mode = Mode::kA;
  std::string name = "x";
};

const ConfigKeys<Demo>& demo_keys() {
  static const ConfigKeys<Demo> k = ConfigKeys<Demo>()
                                        .number("sigma_px", &Demo::sigma_px, Bounds::positive(), "px")
                                        .integer("clones", &Demo::clones, Bounds::in(3, 40))
                                        .flag("fej", &Demo::fej)
                                        .choice("mode", &Demo::mode, {Mode::kA, Mode::kB})
                                        .text("name", &Demo::name, {"x", "y"});
  return k;
}

Demo read_demo(const std::string& text) {
  const Json j = parse_json_text(text, "demo.json");
  JsonReader r(j, "demo.json");
  Demo d;
  demo_keys().read(r, d);
  r.finish();
  std::vector<std::string> p;
  demo_keys().check(d, p);
  throw_if_invalid(p, "demo.json", "demo config");
  return d;
}

}  // namespace

TEST_CASE("config keys: one list reads, writes and checks every key") {
  // Defaults stay for absent keys; the list's order is the written order.
  const Demo def = read_demo("{}");
  CHECK(def.sigma_px == 1.0);
  Json j;
  demo_keys().write(def, j);
  CHECK(j.dump() == R"({"sigma_px":1.0,"clones":10,"fej":true,"mode":"a","name":"x"})");
  CHECK(demo_keys().keys() == std::vector<std::string>{"sigma_px", "clones", "fej", "mode", "name"});
  // Round trip.
  const Demo d = read_demo(R"({"sigma_px": 0.5, "clones": 12, "fej": false, "mode": "b", "name": "y"})");
  CHECK(d.sigma_px == 0.5);
  CHECK(d.clones == 12);
  CHECK_FALSE(d.fej);
  CHECK(d.mode == Mode::kB);
  CHECK(d.name == "y");
  Json back;
  demo_keys().write(d, back);
  const Demo again = read_demo(back.dump());
  CHECK(again.mode == Mode::kB);
  CHECK(again.sigma_px == 0.5);
  // Errors: an integer out of its bounds where it is read, a bad choice naming the choices,
  // every number problem listed on one line.
  std::string e = error_of([] { read_demo(R"({"clones": 2})"); });
  CHECK(e.find("demo.json") != std::string::npos);
  CHECK(e.find("'clones'") != std::string::npos);
  CHECK(e.find("out of range, expected in [3, 40]") != std::string::npos);
  e = error_of([] { read_demo(R"({"mode": "c"})"); });
  CHECK(e.find("'mode'") != std::string::npos);
  CHECK(e.find("a, b") != std::string::npos);
  e = error_of([] { read_demo(R"({"sigma_px": -1, "fej": 3})"); });
  CHECK(e.find("'fej'") != std::string::npos);  // the type error first
  e = error_of([] { read_demo(R"({"sigma_px": -1})"); });
  CHECK(e == "demo.json: invalid demo config: sigma_px must be > 0 px");
  CHECK(e.find('\n') == std::string::npos);
  // A config built in code is checked by the same list.
  Demo bad;
  bad.sigma_px = std::nan("");
  bad.clones = 99;
  bad.name = "z";
  std::vector<std::string> p;
  demo_keys().check(bad, p);
  REQUIRE(p.size() == 3);
  CHECK(p[0] == "sigma_px must be > 0 px");
  CHECK(p[1] == "clones must be in [3, 40]");
  CHECK(p[2] == "name must be one of x, y, got 'z'");
}

TEST_CASE("config keys: bounds and their text") {
  CHECK(Bounds::positive().holds(1e-300));
  CHECK_FALSE(Bounds::positive().holds(0.0));
  CHECK(Bounds::positive().holds(std::numeric_limits<double>::infinity()));
  CHECK_FALSE(Bounds::positive().finite_only().holds(std::numeric_limits<double>::infinity()));
  CHECK_FALSE(Bounds::any().holds(std::nan("")));
  CHECK(Bounds::above_to(0.0, 1.0).holds(1.0));
  CHECK_FALSE(Bounds::above_to(0.0, 1.0).holds(0.0));
  CHECK_FALSE(Bounds::from_below(0.0, 255.0).holds(255.0));
  CHECK(Bounds::in(0.0, 1e9).with_note("0: off").text("s") == "in [0, 1e9] s (0: off)");
  CHECK(Bounds::above_to(0.0, 0.5).text("s") == "in (0, 0.5] s");
  CHECK(Bounds::at_least(3).text() == ">= 3");
  CHECK(Bounds::below(1.0).text() == "< 1");
  CHECK(Bounds::positive().finite_only().text() == "> 0 and finite");
  CHECK(bound_number(0.003) == "0.003");
  CHECK(bound_number(-1) == "-1");
}
