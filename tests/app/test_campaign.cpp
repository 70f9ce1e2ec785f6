// End-to-end campaign tests: the runner, resume after a kill, sharding through GNU parallel
// with several local processes, merge, byte-identical results, and campaign file validation.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <set>
#include <cstdlib>
#include <fstream>
#include <thread>

#include "test_util.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/core/error.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

int sh(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A small campaign: 8 s sequence, simulated feature tracks, a few fault kinds.
std::string small_campaign(const fs::path& cache) {
  (void)cache;
  return R"({
  "name": "test_small",
  "sequence": {"simulate": {"duration_s": 8}},
  "frontend": "simulated",
  "init": "truth",
  "seeds": [1, 2],
  "families": [
    {"family": "camera_drop", "runs": [
      {"label": "10 frames", "params": {"frames": 10},
       "faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 4}, "duration": {"frames": 10}}]},
      {"label": "30 frames", "params": {"frames": 30},
       "faults": [{"id": "b", "type": "camera_drop", "start": {"time_s": 4}, "duration": {"frames": 30}}]}]},
    {"family": "imu_noise", "stochastic": true, "runs": [
      {"label": "5x", "params": {"factor": 5},
       "faults": [{"id": "n", "type": "imu_noise", "start": {"time_s": 4}, "duration": {"samples": 200}, "factor": 5}]}]},
    {"family": "imu_dropout", "runs": [
      {"label": "0.5 s", "params": {"samples": 100},
       "faults": [{"id": "d", "type": "imu_dropout", "start": {"time_s": 4}, "duration": {"samples": 100}}]}]}
  ]
})";
}

std::string exe() { return VIFAULT_EXE; }

}  // namespace

TEST_CASE("campaign file validation names the key") {
  test::TempDir d;
  auto bad = [&](const std::string& text, const std::string& expect) {
    write_text_file(d.path / "c.json", text);
    try {
      app::load_campaign(d.path / "c.json");
      FAIL("accepted: " << text);
    } catch (const InputError& e) {
      CHECK_MESSAGE(std::string(e.what()).find(expect) != std::string::npos, e.what());
    }
  };
  bad(R"({"families": []})", "'name'");
  bad(R"({"name": "x", "famlies": []})", "families");
  bad(R"({"name": "x", "families": [{"family": "a", "runs": [{"label": "r", "faults": []}]}], "typo": 1})",
      "'typo'");
  bad(R"({"name": "x", "families": [{"family": "a", "runs": [{"faults": []}]}]})", "label");
  bad(R"({"name": "x", "families": [{"family": "a", "runs": [{"label": "r", "faults": []}, {"label": "r", "faults": []}]}]})",
      "duplicate");
  bad(R"({"name": "x", "frontend": "pixels", "families": []})", "frontend");
  bad(R"({"name": "x", "seeds": [-1], "families": []})", "seeds");
  CHECK(sh(exe() + " campaign " + (d.path / "c.json").string() + " --out " +
           (d.path / "o").string() + " 2>/dev/null") == 2);
  CHECK_FALSE(fs::exists(d.path / "o" / "results.csv"));
}

TEST_CASE("the shipped campaigns parse and hold every family of the paper's Table 1") {
  const fs::path src = VIFAULT_SOURCE_DIR;
  const auto spec = app::load_campaign(src / "campaigns/paper_table1.json");
  std::set<std::string> paper_families;
  for (const auto& r : spec.runs)
    if (r.params.contains("paper_family")) paper_families.insert(r.params["paper_family"]);
  for (const char* f : {"timing_camera_drop", "timing_imu_noise", "duration_camera_drop",
                        "duration_imu_dropout", "random_camera_drop", "severity_imu_noise",
                        "imu_bias_drift", "camera_noise", "combined"})
    CHECK_MESSAGE(paper_families.count(f), f);
  std::set<std::string> types;
  for (const auto& r : spec.runs)
    for (const auto& f : r.plan["faults"]) types.insert(f["type"].get<std::string>());
  CHECK(types.count("imu_noise"));
  CHECK(types.count("imu_scale"));
  CHECK(spec.runs.front().family == "baseline");
  CHECK_NOTHROW(app::load_campaign(src / "campaigns/quick.json"));
  for (const char* f : {"paper_table1_tracks.json", "demo_video.json"})
    CHECK_NOTHROW(app::load_campaign(src / "campaigns" / f));

  // all_faults.json: every fault type at x1 and x2, plans validated as the runner does.
  const auto all = app::load_campaign(src / "campaigns/all_faults.json");
  std::set<std::string> all_types;
  for (const auto& r : all.runs)
    for (const auto& f : r.plan["faults"]) all_types.insert(f["type"].get<std::string>());
  CHECK(all_types.size() == 20);
  CHECK(all.runs.size() == 1 + 2 * 20);
}

TEST_CASE("slow: campaign runs, resumes after a kill, and shards through GNU parallel give identical results") {
  test::TempDir d("camp");
  const fs::path camp = d.path / "small.json";
  write_text_file(camp, small_campaign(d.path / "cache"));
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";

  // 1. Plain run.
  const fs::path a = d.path / "a";
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + a.string() +
             " --jobs 2 >/dev/null 2>" + (d.path / "a.err").string()) == 0);
  REQUIRE(fs::exists(a / "results.csv"));
  const std::string results_a = read_text_file(a / "results.csv");
  // 1 baseline + 2 camera_drop + 2 seeds of imu_noise + 1 dropout = 6 runs (+ header).
  CHECK(std::count(results_a.begin(), results_a.end(), '\n') == 7);
  CHECK(results_a.find("baseline") != std::string::npos);

  // 2. Rerun from scratch reproduces results.csv byte for byte.
  const fs::path b = d.path / "b";
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + b.string() +
             " --jobs 1 >/dev/null 2>&1") == 0);
  CHECK(read_text_file(b / "results.csv") == results_a);

  // 3. Kill midway, then resume: same results.
  const fs::path c = d.path / "c";
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const std::string out = c.string();
    const std::string cache = "VIFAULT_CACHE=" + (d.path / "cache").string();
    putenv(const_cast<char*>(cache.c_str()));
    execl(VIFAULT_EXE, VIFAULT_EXE, "campaign", camp.c_str(), "--out", out.c_str(), "--jobs", "1",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until at least one run is complete, then interrupt.
  for (int i = 0; i < 600; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (fs::exists(c / "runs" / "baseline" / "metrics.json")) break;
  }
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  CHECK_FALSE(fs::exists(c / "results.csv"));
  for (const auto& e : fs::directory_iterator(c / "runs"))
    CHECK_MESSAGE(fs::exists(e.path() / "metrics.json"), "incomplete run folder left: " << e.path());
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + c.string() +
             " --jobs 2 >/dev/null 2>&1") == 0);
  CHECK(read_text_file(c / "results.csv") == results_a);

  // 4. Three shards as separate local processes through GNU parallel, then merge.
  if (sh("command -v parallel >/dev/null 2>&1") != 0) {
    MESSAGE("skipped the GNU parallel part: `parallel` is not installed");
    return;
  }
  const fs::path s = d.path / "s";
  const std::string cmd = "VIFAULT=" + exe() + " " + env + std::string(VIFAULT_SOURCE_DIR) +
                          "/scripts/parallel_campaign.sh " + camp.string() + " " + s.string() +
                          " 3 -j3 >/dev/null 2>&1";
  REQUIRE(sh(cmd) == 0);
  CHECK(read_text_file(s / "results.csv") == results_a);
}

namespace {
// The headless browser the report test uses: chromium-headless-shell (Debian) or chromium.
std::string find_chromium() {
  for (const char* c : {"chromium-headless-shell", "chromium", "chromium-browser"})
    if (sh(std::string("command -v ") + c + " >/dev/null 2>&1") == 0) return c;
  return {};
}
}  // namespace

TEST_CASE("slow: the report page renders in headless Chromium and every figure loads") {
  const std::string browser = find_chromium();
  if (browser.empty()) {
    MESSAGE("skipped: no headless Chromium (scripts/install_deps.sh installs chromium-headless-shell)");
    return;
  }
  test::TempDir d("report");
  const fs::path camp = d.path / "small.json";
  write_text_file(camp, small_campaign(d.path / "cache"));
  const std::string env = "VIFAULT_CACHE=" + (d.path / "cache").string() + " ";
  const fs::path out = d.path / "c";
  REQUIRE(sh(env + exe() + " campaign " + camp.string() + " --out " + out.string() +
             " --jobs 2 >/dev/null 2>&1") == 0);
  REQUIRE(sh(exe() + " report " + out.string() + " >" + (d.path / "report.log").string() + " 2>&1") == 0);
  const fs::path page = out / "report" / "index.html";
  REQUIRE(fs::exists(page));
  const std::string html = read_text_file(page);
  std::size_t n_img = 0;
  for (std::size_t p = html.find("<img "); p != std::string::npos; p = html.find("<img ", p + 1)) ++n_img;
  REQUIRE(n_img >= 4);  // trajectories, error over time, ATE and RPE bars at least
  // Every figure is also written as PNG and PDF.
  std::size_t n_png = 0, n_pdf = 0;
  for (const auto& e : fs::directory_iterator(out / "report")) {
    n_png += e.path().extension() == ".png";
    n_pdf += e.path().extension() == ".pdf";
  }
  CHECK(n_png == n_img);
  CHECK(n_pdf == n_img);

  // The browser runs the page's own check after the load event and writes the count into the DOM.
  const fs::path dom = d.path / "dom.html";
  const std::string cmd = browser + " --headless --no-sandbox --disable-gpu --virtual-time-budget=20000 "
                          "--user-data-dir=" + (d.path / "profile").string() + " --dump-dom file://" +
                          page.string() + " >" + dom.string() + " 2>" + (d.path / "chromium.log").string();
  REQUIRE_MESSAGE(sh(cmd) == 0, read_text_file(d.path / "chromium.log"));
  const std::string rendered = read_text_file(dom);
  const std::string expect = "figures loaded: " + std::to_string(n_img) + " of " + std::to_string(n_img);
  CHECK_MESSAGE(rendered.find(expect) != std::string::npos,
                "expected \"" << expect << "\" in the rendered page; got: "
                              << rendered.substr(std::min(rendered.size(), rendered.find("image-check")), 120));
}
