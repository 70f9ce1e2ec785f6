// A campaign's random fault study (key `random`): the plans drawn are deterministic, valid
// fault plans within the documented ranges, and a bad key is one error naming it.
#include <doctest/doctest.h>

#include <algorithm>
#include <map>
#include <set>
#include <string>

#include "../../app/src/campaign_internal.hpp"
#include "test_util.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/error.hpp"
#include "vifault/faults/plan.hpp"
#include "vifault/sim/simulate.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

Json random_campaign(const std::string& random) {
  return parse_json_text(R"({"name": "r", "sequence": {"simulate": {"duration_s": 20}},
    "frontend": "simulated", "random": )" + random + "}",
                         "c.json");
}

std::string error_of(const Json& j) {
  try {
    app::parse_campaign(j, "c.json", ".");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("campaign random: plans drawn deterministically within their ranges") {
  const Json j = random_campaign(R"({"count": 40, "seed": 3})");
  const app::CampaignSpec a = app::parse_campaign(j, "c.json", ".");
  const app::CampaignSpec b = app::parse_campaign(j, "c.json", ".");
  REQUIRE(a.runs.size() == 41);  // the baseline and 40 plans
  CHECK(a.runs.front().id == "baseline");
  std::set<std::string> types;
  int two = 0;
  for (std::size_t i = 1; i < a.runs.size(); ++i) {
    const app::CampaignRun& r = a.runs[i];
    CHECK(r.family == "random");
    CHECK(r.id == "random/" + r.label);
    CHECK(r.plan.dump() == b.runs[i].plan.dump());
    CHECK(r.params.dump() == b.runs[i].params.dump());
    // A valid fault plan whose faults lie in the default span [2, 18] s.
    const faults::FaultPlan plan = faults::parse_fault_plan(r.plan, r.id);
    const Json& f = r.plan["faults"];
    REQUIRE((f.size() == 1 || f.size() == 2));
    two += f.size() == 2 ? 1 : 0;
    for (std::size_t k = 0; k < f.size(); ++k) {
      const double start = f[k]["start"]["time_s"].get<double>();
      const double dur = f[k]["duration"]["time_s"].get<double>();
      CHECK(start >= 2.0 - 1e-9);
      CHECK(start + dur <= 18.0 + 1e-3);
      CHECK(dur > 0.0);
      CHECK(r.params["faults"][k]["type"] == f[k]["type"]);
      CHECK(r.params["faults"][k]["start_s"].get<double>() == start);
      types.insert(f[k]["type"].get<std::string>());
    }
    // A second fault is of another type and starts within the first one's window.
    if (f.size() == 2) {
      CHECK(f[0]["type"] != f[1]["type"]);
      const double a0 = f[0]["start"]["time_s"].get<double>();
      const double d0 = f[0]["duration"]["time_s"].get<double>();
      const double a1 = f[1]["start"]["time_s"].get<double>();
      CHECK(a1 >= a0 - 1e-3);
      CHECK(a1 <= a0 + d0 + 1e-3);
    }
  }
  CHECK(types.size() >= 12);  // 40 plans over 18 types
  CHECK(two >= 10);           // about half carry a second fault
  CHECK(two <= 30);
  // Another seed, other plans.
  const app::CampaignSpec c =
      app::parse_campaign(random_campaign(R"({"count": 40, "seed": 4})"), "c.json", ".");
  CHECK(c.runs[1].plan.dump() != a.runs[1].plan.dump());
}

TEST_CASE("campaign random: the default span is the simulated sequence's") {
  const sim::SimulateConfig defaults;
  CHECK(app::campaign_internal::kDefaultSimulateDurationS == defaults.duration_s);
  const app::CampaignSpec s = app::parse_campaign(
      parse_json_text(R"({"name": "r", "sequence": {"simulate": {}}, "random": {"count": 30}})",
                      "c.json"),
      "c.json", ".");
  double last_end = 0.0;
  for (std::size_t i = 1; i < s.runs.size(); ++i)
    for (const Json& f : s.runs[i].plan["faults"])
      last_end = std::max(last_end, f["start"]["time_s"].get<double>() +
                                        f["duration"]["time_s"].get<double>());
  CHECK(last_end <= defaults.duration_s - 2.0 + 1e-3);
  CHECK(last_end > 20.0);  // beyond the 20 s sequences of the other cases
}

TEST_CASE("campaign random: types, one fault at a time, the span") {
  const app::CampaignSpec s = app::parse_campaign(
      random_campaign(R"({"count": 20, "types": ["imu_dropout", "imu_freeze"], "max_faults": 1,
                          "span_s": [5, 15]})"),
      "c.json", ".");
  REQUIRE(s.runs.size() == 21);
  std::map<std::string, int> n;
  for (std::size_t i = 1; i < s.runs.size(); ++i) {
    const Json& f = s.runs[i].plan["faults"];
    REQUIRE(f.size() == 1);
    ++n[f[0]["type"].get<std::string>()];
    const double start = f[0]["start"]["time_s"].get<double>();
    const double dur = f[0]["duration"]["time_s"].get<double>();
    CHECK(start >= 5.0 - 1e-9);
    CHECK(start + dur <= 15.0 + 1e-3);
    // The documented duration ranges: dropout 0.1-2 s, freeze 0.1-1.5 s.
    CHECK(dur >= 0.1 - 1e-6);
    CHECK(dur <= (f[0]["type"] == "imu_freeze" ? 1.5 : 2.0) + 1e-6);
  }
  CHECK(n.size() == 2);
  CHECK(n["imu_dropout"] + n["imu_freeze"] == 20);
}

TEST_CASE("campaign random: a bad key is one error naming it") {
  CHECK(error_of(random_campaign(R"({"count": 0})")).find("'random.count'") != std::string::npos);
  const std::string t = error_of(random_campaign(R"({"count": 2, "types": ["imu_wobble"]})"));
  CHECK(t.find("'random.types'") != std::string::npos);
  CHECK(t.find("imu_dropout") != std::string::npos);  // the valid types are listed
  CHECK(error_of(random_campaign(R"({"count": 2, "types": ["imu_freeze", "imu_freeze"]})"))
            .find("twice") != std::string::npos);
  CHECK(error_of(random_campaign(R"({"count": 2, "span_s": [5, 5.5]})")).find("'random.span_s'") !=
        std::string::npos);
  CHECK(error_of(random_campaign(R"({"count": 2, "typo": 1})")).find("'random.typo'") !=
        std::string::npos);
  // A sequence folder has no known duration: the span must be given.
  const Json folder = parse_json_text(
      R"({"name": "r", "sequence": {"path": "seq"}, "random": {"count": 2}})", "c.json");
  CHECK(error_of(folder).find("'random.span_s'") != std::string::npos);
  // Without families and without random: the campaign has nothing to run.
  CHECK(error_of(parse_json_text(R"({"name": "r", "sequence": {"simulate": {}}})", "c.json"))
            .find("'families'") != std::string::npos);
}
