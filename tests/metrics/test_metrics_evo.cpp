// vifault's metrics against numbers evo v1.36.5 computed on the same files (tests/data/evo,
// README.md there). Where docs/metrics.md says vifault computes what evo computes, every
// statistic must agree to 1e-9 relative; where vifault differs by design, the difference is
// pinned and the evo convention (--convention evo) must agree to 1e-9 relative.
#include <doctest/doctest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "cli_util.hpp"
#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/metrics/evaluate.hpp"

using namespace vifault;
using namespace vifault::metrics;
namespace fs = std::filesystem;

namespace {

const fs::path kEvoDir = VIFAULT_EVO_DATA_DIR;
const char* const kCases[] = {"est_rigid", "est_sim",     "est_gap",
                              "est_yaw",   "vio_vifault", "vio_openvins"};
const char* const kStats[] = {"rmse", "mean", "median", "std", "min", "max", "sse"};

// The agreement asked of every statistic. Over the 1942 compared values the largest measured
// difference is 1.2e-10 relative, on the smallest 1-frame RPE of vio_vifault's static start
// (2.7e-6 m, where evo's own unaligned and se3 values differ by 3.9e-11); all others are below
// 8e-11. That is float rounding of the same operations in another order (numpy's pairwise sums,
// 4x4 matrices against quaternions); 1e-9 leaves room for it and still catches any change of
// definition, a pair chosen differently or a radians/degrees slip.
constexpr double kRel = 1e-9;

const Json& evo_results() {
  static const Json j = load_json_file(kEvoDir / "evo_results.json");
  return j;
}

struct Pair {
  std::vector<StampedPose> est, ref;
  const Json* evo = nullptr;
};

const Pair& load_case(const std::string& name) {
  static std::map<std::string, Pair> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  const Json& c = evo_results().at("cases").at(name);
  Pair p;
  p.est = read_trajectory(kEvoDir / c.at("est").get<std::string>());
  p.ref = read_trajectory(kEvoDir / c.at("ref").get<std::string>());
  p.evo = &c;
  return cache.emplace(name, std::move(p)).first->second;
}

double value_of(const Stats& s, const std::string& key) {
  if (key == "rmse") return s.rmse;
  if (key == "mean") return s.mean;
  if (key == "median") return s.median;
  if (key == "std") return s.std;
  if (key == "min") return s.min;
  if (key == "max") return s.max;
  if (key == "sse") return s.sse;
  return std::nan("");
}

// evo's value of a quantity that is zero by construction (the first pose after origin
// alignment: min APE of 0 to 2.3e-15 m and 1.3e-17 to 4.8e-15 deg here) is rounding noise of
// its 4x4 products, with no relative precision to compare; below this floor both sides must
// only be that small.
constexpr double kZeroFloor = 1e-12;

bool close(double ours, double evo) {
  if (std::abs(evo) < kZeroFloor) return std::abs(ours) < kZeroFloor;
  return std::abs(ours - evo) <= kRel * std::abs(evo);
}

std::string describe(const std::string& what, double ours, double evo) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: vifault %.17g evo %.17g (rel. diff %.3g)", what.c_str(), ours,
                evo, std::abs(ours - evo) / std::abs(evo));
  return buf;
}

/// Every statistic of `s` equals evo's `e` to kRel, and the counts are equal.
void check_stats(const Stats& s, const Json& e, const std::string& what) {
  CHECK_MESSAGE(s.count == e.at("n").get<std::size_t>(), what, " count ", s.count, " evo ",
                e.at("n").get<std::size_t>());
  for (const char* k : kStats) {
    const double ours = value_of(s, k), evo = e.at(k).get<double>();
    CHECK_MESSAGE(close(ours, evo), describe(what + "." + k, ours, evo));
  }
}

/// The same for a metrics.json statistics object (no sse there).
void check_stats_json(const Json& s, const Json& e, const std::string& what) {
  CHECK_MESSAGE(s.at("count") == e.at("n"), what, " count");
  for (const char* k : kStats) {
    if (std::string(k) == "sse") continue;
    const double ours = s.at(k).get<double>(), evo = e.at(k).get<double>();
    CHECK_MESSAGE(close(ours, evo), describe(what + "." + k, ours, evo));
  }
}

EvalOptions options(std::vector<std::string> align, const std::string& convention) {
  EvalOptions o;
  o.align = std::move(align);
  o.rpe_deltas = {"1f", "10f", "1m"};
  o.convention = convention;
  return o;
}

// evo's RPE keys in the order of options().rpe_deltas.
const char* const kEvoDeltas[] = {"1_frames", "10_frames", "1_m"};

}  // namespace

TEST_CASE("evo fixture: association matches evo's on every case") {
  for (const char* name : kCases) {
    CAPTURE(name);
    const Pair& p = load_case(name);
    for (const char* conv : {"vifault", "evo"}) {
      CAPTURE(conv);
      const Evaluation ev = evaluate(p.est, p.ref, options({"none"}, conv));
      CHECK(ev.association.matched == p.evo->at("n_matched").get<std::size_t>());
      CHECK(ev.association.nonfinite == 0);
    }
  }
}

TEST_CASE("evo fixture: APE with none, origin, se3 and sim3 alignment equals evo_ape's") {
  const std::vector<std::string> methods = {"none", "origin", "se3", "sim3"};
  for (const char* name : kCases) {
    const Pair& p = load_case(name);
    for (const char* conv : {"vifault", "evo"}) {  // APE does not depend on the convention
      const Evaluation ev = evaluate(p.est, p.ref, options(methods, conv));
      for (std::size_t m = 0; m < methods.size(); ++m) {
        const Json& e = p.evo->at("ape").at(methods[m]);
        const std::string what = std::string(name) + " " + conv + " ape." + methods[m];
        check_stats(ev.ate[m].translation_m, e.at("translation_m"), what + ".translation_m");
        check_stats(ev.ate[m].rotation_deg, e.at("rotation_deg"), what + ".rotation_deg");
      }
    }
  }
}

TEST_CASE("evo fixture: origin alignment puts the first estimate pose on the first reference") {
  const Pair& p = load_case("vio_openvins");
  const Evaluation ev = evaluate(p.est, p.ref, options({"origin"}, "vifault"));
  CHECK(ev.ate[0].alignment.n_fit == 1);
  CHECK(ev.ate[0].errors.translation_m.front() < 1e-12);
  CHECK(ev.ate[0].errors.rotation_deg.front() < 1e-9);
  CHECK(ev.ate[0].alignment.scale == 1.0);
}

TEST_CASE("evo fixture: default RPE over frames equals evo_rpe's without alignment and with -a") {
  // The default RPE is taken on the unaligned estimate: evo's "none" by definition, and its
  // "se3" because the RPE is invariant to a rigid change of the estimate's world frame.
  for (const char* name : kCases) {
    const Pair& p = load_case(name);
    const Evaluation ev = evaluate(p.est, p.ref, options({"se3"}, "vifault"));
    for (std::size_t d = 0; d < 2; ++d) {  // 1f, 10f
      for (const char* al : {"none", "se3"}) {
        const Json& e = p.evo->at("rpe").at(kEvoDeltas[d]).at(al);
        const std::string what = std::string(name) + " rpe." + kEvoDeltas[d] + "." + al;
        check_stats(ev.rpe[d].translation_m, e.at("translation_m"), what + ".translation_m");
        check_stats(ev.rpe[d].rotation_deg, e.at("rotation_deg"), what + ".rotation_deg");
      }
      // A scale does not change a rotation, so evo's -as rotation error is ours as well.
      const Json& e = p.evo->at("rpe").at(kEvoDeltas[d]).at("sim3");
      check_stats(ev.rpe[d].rotation_deg, e.at("rotation_deg"),
                  std::string(name) + " rpe." + kEvoDeltas[d] + ".sim3.rotation_deg");
    }
  }
}

TEST_CASE("evo fixture: RPE rotation is in degrees (pinned values)") {
  // evo's numbers written out: a result in radians would be 57.3 times smaller.
  const Pair& p = load_case("vio_vifault");
  const Evaluation ev = evaluate(p.est, p.ref, options({"se3"}, "vifault"));
  const double evo_1f = p.evo->at("rpe").at("1_frames").at("none").at("rotation_deg").at("rmse");
  const double evo_10f = p.evo->at("rpe").at("10_frames").at("none").at("rotation_deg").at("rmse");
  CHECK(evo_1f == doctest::Approx(0.011912547112644636).epsilon(1e-12));
  CHECK(evo_10f == doctest::Approx(0.04612131037592874).epsilon(1e-12));
  CHECK(ev.rpe[0].rotation_deg.rmse == doctest::Approx(0.011912547112644636).epsilon(kRel));
  CHECK(ev.rpe[1].rotation_deg.rmse == doctest::Approx(0.04612131037592874).epsilon(kRel));
}

TEST_CASE("evo convention: RPE equals evo_rpe's for every case, delta and alignment") {
  // --convention evo --align X: RPE after X (evo_rpe without flag / -a / -as), metre pairs
  // along that aligned estimate's path.
  for (const char* name : kCases) {
    const Pair& p = load_case(name);
    for (const char* al : {"none", "se3", "sim3"}) {
      const Evaluation ev = evaluate(p.est, p.ref, options({al}, "evo"));
      for (std::size_t d = 0; d < 3; ++d) {
        const Json& e = p.evo->at("rpe").at(kEvoDeltas[d]).at(al);
        const std::string what = std::string(name) + " evo rpe." + kEvoDeltas[d] + "." + al;
        CHECK(ev.rpe[d].pairs == e.at("translation_m").at("n").get<std::size_t>());
        check_stats(ev.rpe[d].translation_m, e.at("translation_m"), what + ".translation_m");
        check_stats(ev.rpe[d].rotation_deg, e.at("rotation_deg"), what + ".rotation_deg");
      }
    }
  }
}

TEST_CASE("evo fixture: the default RPE differs from evo_rpe -as by the scale, as measured") {
  // The default never applies the sim3 scale to the RPE (a relative error in metres of the
  // estimate as it is); evo_rpe -as scales the estimate first. The translation RPE therefore
  // differs by what the scale makes of it, here for 1 frame (ours / evo's rmse, measured; ours
  // equals evo's unscaled value to 1e-9, checked above).
  const std::map<std::string, double> ratio_1f = {
      {"est_rigid", 0.99990796565772855},   {"est_sim", 1.3651251757414864},
      {"est_gap", 0.99990518995501665},     {"est_yaw", 0.99987058647970239},
      {"vio_vifault", 0.99821307870307918}, {"vio_openvins", 0.99854138401471515}};
  for (const char* name : kCases) {
    CAPTURE(name);
    const Pair& p = load_case(name);
    const Evaluation ev = evaluate(p.est, p.ref, options({"sim3"}, "vifault"));
    const double evo =
        p.evo->at("rpe").at("1_frames").at("sim3").at("translation_m").at("rmse").get<double>();
    CHECK(ev.rpe[0].translation_m.rmse / evo == doctest::Approx(ratio_1f.at(name)).epsilon(1e-9));
  }
}

TEST_CASE("evo fixture: the default 1 m RPE walks the reference from pose 0, as measured") {
  // Default: distance along the reference path, first pair from pose 0. evo (default
  // pairs_from_reference = false): along the (aligned) estimate, first pair from the first pose
  // at which the path reaches 1 m. Measured: our pair count and rmse, and evo's pair count.
  struct Pin {
    std::size_t pairs;
    double rmse_m;
    double rot_rmse_deg;
  };
  const std::map<std::string, Pin> pins = {
      {"est_rigid", {30, 0.049345509729202944, 0.45897399618256435}},
      {"est_sim", {30, 0.31508099796987388, 0.48965083795990594}},
      {"est_gap", {29, 0.04632756136382659, 0.41988687060529778}},
      {"est_yaw", {30, 0.04880335504737951, 0.52032159489745489}},
      {"vio_vifault", {13, 0.010204843442921416, 0.11521490707727491}},
      {"vio_openvins", {13, 0.016661746682962622, 0.33747843415750034}}};
  for (const char* name : kCases) {
    CAPTURE(name);
    const Pair& p = load_case(name);
    const Evaluation ev = evaluate(p.est, p.ref, options({"none"}, "vifault"));
    const RpeResult& r = ev.rpe[2];
    const Json& e = p.evo->at("rpe").at("1_m").at("none");
    CHECK(r.pairs == pins.at(name).pairs);
    CHECK(r.translation_m.rmse == doctest::Approx(pins.at(name).rmse_m).epsilon(1e-9));
    CHECK(r.rotation_deg.rmse == doctest::Approx(pins.at(name).rot_rmse_deg).epsilon(1e-9));
    // evo: 38, 44, 36, 38, 13, 13 pairs (the noisy or scaled estimate path is longer than the
    // reference's); our rmse / evo's: 0.936, 1.484, 0.891, 0.910, 1.436, 1.208.
    const double evo_rmse = e.at("translation_m").at("rmse").get<double>();
    CHECK(std::abs(r.translation_m.rmse / evo_rmse - 1.0) > 0.05);
  }
}

TEST_CASE("evo convention: the shorter trajectory is matched into the longer, as evo") {
  // vio_vifault with the roles swapped: the 200 Hz ground truth as the "estimate", the 20 Hz
  // VIO output as the "reference". evo matches the 1185 VIO stamps into the ground truth as
  // before, and the APE without alignment or with se3 and the RPE over frames are symmetric
  // under the swap (the same distances and angles: se3 Umeyama's inverse is the inverse's fit,
  // E becomes E^-1), so evo's numbers for the original case apply.
  const Pair& p = load_case("vio_vifault");
  const Evaluation ev = evaluate(p.ref, p.est, options({"none", "se3"}, "evo"));
  CHECK(ev.association.matched == 1185);
  const Json& ape = p.evo->at("ape");
  check_stats(ev.ate[0].translation_m, ape.at("none").at("translation_m"), "swapped none trans");
  check_stats(ev.ate[0].rotation_deg, ape.at("none").at("rotation_deg"), "swapped none rot");
  check_stats(ev.ate[1].translation_m, ape.at("se3").at("translation_m"), "swapped se3 trans");
  check_stats(ev.ate[1].rotation_deg, ape.at("se3").at("rotation_deg"), "swapped se3 rot");
  for (std::size_t d = 0; d < 2; ++d) {
    const Json& e = p.evo->at("rpe").at(kEvoDeltas[d]).at("none");
    check_stats(ev.rpe[d].translation_m, e.at("translation_m"), "swapped rpe trans");
    check_stats(ev.rpe[d].rotation_deg, e.at("rotation_deg"), "swapped rpe rot");
  }
  // The default always matches estimate stamps into the reference: every ground-truth pose
  // within 10 ms of a VIO stamp, 4916 of the 12000 (measured).
  const Evaluation def = evaluate(p.ref, p.est, options({"none"}, "vifault"));
  CHECK(def.association.matched == 4916);
}

TEST_CASE("evo convention: metre pairs follow evo's filter_pairs_by_path") {
  // A straight path in steps of 0.25 m (exact in binary), with a rest of three poses at 1.5 m.
  std::vector<Vec3> p;
  for (int k = 0; k <= 6; ++k) p.emplace_back(0.25 * k, 0.0, 0.0);        // 0 .. 1.5 m
  for (int k = 0; k < 2; ++k) p.emplace_back(1.5, 0.0, 0.0);              // rest: indices 7, 8
  for (int k = 1; k <= 6; ++k) p.emplace_back(1.5 + 0.25 * k, 0.0, 0.0);  // 9 .. 14
  std::vector<TimeNs> t(p.size());
  for (std::size_t k = 0; k < t.size(); ++k) t[k] = static_cast<TimeNs>(k) * 50'000'000;
  const RpeDelta one = parse_rpe_delta("1m", "test");
  using Pairs = std::vector<std::pair<std::size_t, std::size_t>>;
  // Consecutive: evo records the poses where the summed path reaches 1 m (>=): 4, 10, 14 and
  // pairs them; vifault starts at pose 0.
  CHECK(select_rpe_pairs(t, p, one, false, Convention::evo) == Pairs{{4, 10}, {10, 14}});
  CHECK(select_rpe_pairs(t, p, one, false, Convention::vifault) ==
        Pairs{{0, 4}, {4, 10}, {10, 14}});
  // All pairs, 1.1 m: from pose 2 (0.5 m) the target 1.6 m is nearest to 1.5 m, held by poses
  // 6, 7 and 8; evo's argmin takes the first, vifault the last (the one next to the target).
  const RpeDelta d11 = parse_rpe_delta("1.1m", "test");
  auto from = [](const Pairs& v, std::size_t i) {
    for (const auto& pr : v)
      if (pr.first == i) return pr.second;
    return std::size_t{0};
  };
  CHECK(from(select_rpe_pairs(t, p, d11, true, Convention::evo), 2) == 6);
  CHECK(from(select_rpe_pairs(t, p, d11, true, Convention::vifault), 2) == 8);
  CHECK(from(select_rpe_pairs(t, p, d11, true, Convention::evo), 0) == 4);
}

TEST_CASE("evo convention: option parsing and the default layout") {
  EvalOptions o;
  CHECK(to_json(o).contains("convention") == false);  // default outputs keep their layout
  o.convention = "evo";
  CHECK(to_json(o).at("convention") == "evo");
  CHECK(parse_eval_options(to_json(o), "t").convention == "evo");
  o.convention = "evo3";
  CHECK_THROWS_AS(require_valid(o, "t"), InputError);
  CHECK(parse_align_method("origin", "t") == AlignMethod::origin);
}

#ifdef VIFAULT_BIN
TEST_CASE("vifault eval (the binary) reproduces evo_ape and evo_rpe") {
  test::TempDir dir("metrics_evo_cli");
  const fs::path err = dir.path / "cli.stderr.txt";
  test::CliOptions cli;
  cli.capture = dir.path;  // stderr in err
  auto run_eval = [&](const std::string& args) {
    return test::run_cli(VIFAULT_BIN, "eval " + args, cli).rc;
  };
  const Json& c = evo_results().at("cases").at("vio_openvins");
  const std::string io = "--est " + (kEvoDir / c.at("est").get<std::string>()).string() +
                         " --ref " + (kEvoDir / c.at("ref").get<std::string>()).string();
  const std::string deltas = " --rpe-delta 1f --rpe-delta 10f --rpe-delta 1m";
  const std::map<std::string, std::string> label = {
      {"1_frames", "1f"}, {"10_frames", "10f"}, {"1_m", "1m"}};

  // evo_ape with each alignment, and evo_rpe -as.
  const fs::path evo_json = dir.path / "evo.json";
  REQUIRE(run_eval(io + " --convention evo --align sim3 --align none --align origin --align se3" +
                       deltas + " --out " + evo_json.string()) == 0);
  const Json m = load_json_file(evo_json);
  CHECK(m.at("options").at("convention") == "evo");
  for (const char* al : {"none", "origin", "se3", "sim3"})
    for (const char* part : {"translation_m", "rotation_deg"})
      check_stats_json(m.at("ate").at(al).at(part), c.at("ape").at(al).at(part),
                       std::string("cli ape.") + al + "." + part);
  for (const auto& [evo_key, ours] : label) {
    CHECK(m.at("rpe").at(ours).at("alignment") == "sim3");
    for (const char* part : {"translation_m", "rotation_deg"})
      check_stats_json(m.at("rpe").at(ours).at(part), c.at("rpe").at(evo_key).at("sim3").at(part),
                       "cli evo rpe." + evo_key + ".sim3." + part);
  }

  // The default: RPE over frames is evo's unaligned RPE; no convention key, no RPE alignment.
  const fs::path def_json = dir.path / "default.json";
  REQUIRE(run_eval(io + " --align se3" + deltas + " --out " + def_json.string()) == 0);
  const Json d = load_json_file(def_json);
  CHECK_FALSE(d.at("options").contains("convention"));
  for (const char* part : {"translation_m", "rotation_deg"})
    check_stats_json(d.at("ate").at("se3").at(part), c.at("ape").at("se3").at(part),
                     std::string("cli default ape.se3.") + part);
  for (const char* evo_key : {"1_frames", "10_frames"}) {
    CHECK_FALSE(d.at("rpe").at(label.at(evo_key)).contains("alignment"));
    for (const char* part : {"translation_m", "rotation_deg"})
      check_stats_json(d.at("rpe").at(label.at(evo_key)).at(part),
                       c.at("rpe").at(evo_key).at("none").at(part),
                       std::string("cli default rpe.") + evo_key + "." + part);
  }

  CHECK(run_eval(io + " --convention evo2 --out " + (dir.path / "x.json").string()) == 2);
  CHECK(read_text_file(err).find("evo2") != std::string::npos);
  CHECK_FALSE(fs::exists(dir.path / "x.json"));
}
#endif
