// Hardening of the campaign commands against hostile or careless use: run folder names that
// would collide, --shard and --jobs values that overflow, output folders that are not the
// campaign's own, shards of another campaign, a merge that fails half-way, damaged campaign
// folders given to `vifault report`, and `vifault demo` into a missing folder or without
// ffmpeg. Each refused case checks the contract of docs/inputs.md (exit status, one
// `vifault: error:` line naming the file or key, nothing written).
#include <doctest/doctest.h>

#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "hardening_util.hpp"
#include "vifault/app/campaign.hpp"
#include "vifault/core/error.hpp"

using namespace vifault;
using namespace vifault::hardening;

namespace {

const char* kDrop5 =
    R"({"id": "d", "type": "camera_drop", "start": {"time_s": 1}, "duration": {"frames": 5}})";
const char* kDrop10 =
    R"({"id": "d", "type": "camera_drop", "start": {"time_s": 1}, "duration": {"frames": 10}})";

/// A campaign on the shared 3 s sequence (simulated tracks, initialized from the truth) with
/// the given families (JSON array text).
std::string campaign_text(const std::string& name, const std::string& families) {
  return R"({"name": ")" + name + R"(", "sequence": {"path": ")" + shared_sequence().string() +
         R"("}, "frontend": "simulated", "init": "truth", "families": )" + families + "}";
}

/// Two camera drops: the baseline and two faulted runs.
std::string two_drops(const std::string& name = "hostile") {
  return campaign_text(name, std::string(R"([{"family": "camera_drop", "runs": [)") +
                                 R"({"label": "5 frames", "faults": [)" + kDrop5 + "]}, " +
                                 R"({"label": "10 frames", "faults": [)" + kDrop10 + "]}]}]");
}

/// The message of the InputError that load_campaign throws on `text`, or "" if it accepts it.
std::string campaign_error(const fs::path& dir, const std::string& text) {
  write_text_file(dir / "c.json", text);
  try {
    app::load_campaign(dir / "c.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

/// write_text_file, making the folders above `file` first.
void put(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  write_text_file(file, text);
}

/// Runs vifault and requires success.
Result must_run(const std::string& args, const fs::path& where, const std::string& tag) {
  const Result r = run_vifault(args, where, 300, tag);
  REQUIRE_MESSAGE(r.rc == 0, "vifault " << args << "\n" << r.err);
  return r;
}

/// A finished campaign of two_drops() (`full`) and its two shards in separate folders (`s0`
/// with the baseline and "10 frames", `s1` with "5 frames"), made once per test process.
struct Finished {
  test::TempDir dir{"hostile_done"};
  fs::path campaign, full, s0, s1;
};
const Finished& finished() {
  static Finished f;
  static bool made = false;
  if (!made) {
    f.campaign = f.dir.path / "hostile.json";
    write_text_file(f.campaign, two_drops());
    f.full = f.dir.path / "full";
    f.s0 = f.dir.path / "s0";
    f.s1 = f.dir.path / "s1";
    const std::string c = "campaign " + q(f.campaign.string()) + " --jobs 2 --out ";
    must_run(c + q(f.full.string()), f.dir.path, "full");
    must_run(c + q(f.s0.string()) + " --shard 0/2", f.dir.path, "s0");
    must_run(c + q(f.s1.string()) + " --shard 1/2", f.dir.path, "s1");
    REQUIRE(fs::exists(f.full / "results.csv"));
    REQUIRE_FALSE(fs::exists(f.s0 / "results.csv"));
    watched_roots().push_back(f.dir.path);
    made = true;
  }
  return f;
}

}  // namespace

TEST_CASE("hardening: campaign runs whose folder names would collide are refused") {
  test::TempDir d("hostile_names");
  auto families = [](const std::string& f1, const std::string& l1, const std::string& f2,
                     const std::string& l2) {
    return std::string(R"([{"family": ")") + f1 + R"(", "runs": [{"label": ")" + l1 +
           R"(", "faults": [)" + kDrop5 + R"(]}]}, {"family": ")" + f2 +
           R"(", "runs": [{"label": ")" + l2 + R"(", "faults": [)" + kDrop10 + "]}]}]";
  };
  // Ids that differ only in characters a folder name cannot hold map to one folder: refused,
  // naming both runs (their keys in the file) and the file.
  struct Collision {
    std::string f1, l1, f2, l2, folder;
  };
  for (const Collision& c : std::vector<Collision>{{"a b", "r", "a_b", "r", "a_b_r"},
                                                   {"f", "x y", "f", "x_y", "f_x_y"},
                                                   {"f", "x/y", "f", "x?y", "f_x_y"},
                                                   {"f", "g h", "f_g", "h", "f_g_h"}}) {
    const std::string msg =
        campaign_error(d.path, campaign_text("n", families(c.f1, c.l1, c.f2, c.l2)));
    INFO(msg);
    CHECK(msg.find((d.path / "c.json").string()) != std::string::npos);
    CHECK(msg.find("'" + c.f1 + "/" + c.l1 + "'") != std::string::npos);
    CHECK(msg.find("'" + c.f2 + "/" + c.l2 + "'") != std::string::npos);
    CHECK(msg.find("families[0].runs[0].label") != std::string::npos);
    CHECK(msg.find("families[1].runs[0].label") != std::string::npos);
    CHECK(msg.find("'" + c.folder + "'") != std::string::npos);
  }
  // Stochastic repeats get "-s<seed>": a plain label spelled like one collides as well.
  {
    const std::string text = campaign_text(
        "n", std::string(
                 R"([{"family": "a b", "stochastic": true, "runs": [{"label": "r", "faults": [)") +
                 kDrop5 + R"(]}]}, {"family": "a_b", "runs": [{"label": "r-s1", "faults": [)" +
                 kDrop10 + "]}]}]");
    const std::string msg = campaign_error(d.path, text);
    CHECK_MESSAGE(msg.find("'a_b_r-s1'") != std::string::npos, msg);
  }
  // A folder name starting with '.' (hidden; the runner's temporary folders start so) and one
  // too long for a file name with the runner's suffixes.
  CHECK(campaign_error(d.path, campaign_text("n", families(".git", "r", "g", "r")))
            .find("starts with '.'") != std::string::npos);
  const std::string msg_long =
      campaign_error(d.path, campaign_text("n", families("f", std::string(240, 'x'), "g", "r")));
  CHECK_MESSAGE(msg_long.find("characters") != std::string::npos, msg_long);
  // Distinct folder names still pass, the shipped campaigns too.
  CHECK(campaign_error(d.path, campaign_text("n", families("a b", "r", "a_c", "r"))).empty());
  for (const auto& e : fs::directory_iterator(fs::path(VIFAULT_SOURCE_DIR) / "campaigns"))
    if (e.path().extension() == ".json") CHECK_NOTHROW(app::load_campaign(e.path()));

  // The binary: exit 2, one line, and nothing written (the collision used to share one run
  // folder: the faulted run reported the fault-free numbers, exit 0).
  Batch b(d.path);
  const fs::path c = d.path / "collide.json";
  write_text_file(c, campaign_text("n", families("a b", "r", "a_b", "r")));
  b.expect_failure("run folder collision", "campaign " + q(c.string()) + " --out @OUT@",
                   {c.string(), "'a b/r'", "'a_b/r'", "share the run folder"});
}

TEST_CASE("hardening: --shard and --jobs are parsed strictly, before anything is written") {
  using app::parse_shard;
  CHECK(parse_shard("0/1") == std::pair<int, int>{0, 1});
  CHECK(parse_shard("3/4") == std::pair<int, int>{3, 4});
  CHECK(parse_shard("999999/1000000") == std::pair<int, int>{999999, 1000000});
  for (const char* bad : {"0/4294967296",
                          "0/4294967297",
                          "4294967296/4294967297",
                          "0/0",
                          "1/1",
                          "4/4",
                          "-1/4",
                          "0/-4",
                          "0/1000001",
                          "0/99999999999999999999",
                          "a/b",
                          "1",
                          "",
                          "/",
                          "0/",
                          "/4",
                          "0/1/2",
                          " 0/4",
                          "0/4 ",
                          "+0/4",
                          "0x1/4",
                          "1.0/4",
                          "0/4e3"})
    CHECK_THROWS_AS_MESSAGE(parse_shard(bad), InputError, bad);

  test::TempDir d("hostile_shard");
  const fs::path c = d.path / "c.json";
  write_text_file(c, two_drops());
  Batch b(d.path);
  // 0/4294967296 died of SIGFPE after making the output folder; 0/4294967297 ran as 0/1.
  for (const char* s : {"0/4294967296", "0/4294967297", "0/0", "5/4", "-1/4", "x/4", "0/1/2"})
    b.expect_failure(std::string("--shard ") + s,
                     "campaign " + q(c.string()) + " --out @OUT@ --shard " + q(s),
                     {"--shard", "'" + std::string(s) + "'", "0 <= I < N <= 1000000"});
  for (const char* j : {"-1", "-2147483648", "100000"})
    b.expect_failure(std::string("--jobs ") + j,
                     "campaign " + q(c.string()) + " --out @OUT@ --jobs " + q(j), {"--jobs"});
}

TEST_CASE("hardening: vifault campaign writes only into an absent, empty or its own folder") {
  test::TempDir d("hostile_out");
  const fs::path c = d.path / "c.json";
  write_text_file(c, two_drops());
  {
    Batch b(d.path);
    // A folder of other files, a file, another campaign's folder: refused, left as they were.
    const fs::path mine = d.path / "mine";
    put(mine / "thesis.tex", "mine");
    b.expect_failure("--out holds other files",
                     "campaign " + q(c.string()) + " --out " + q(mine.string()),
                     {mine.string(), "not a campaign output folder", "thesis.tex", "--force"}, 2,
                     d.path / "none0");
    const fs::path file = d.path / "file.txt";
    write_text_file(file, "mine");
    b.expect_failure("--out is a file", "campaign " + q(c.string()) + " --out " + q(file.string()),
                     {file.string(), "not a folder"}, 2, d.path / "none1");
    const fs::path other = d.path / "other";
    put(other / "campaign.json", two_drops("another"));
    b.expect_failure(
        "--out holds another campaign", "campaign " + q(c.string()) + " --out " + q(other.string()),
        {other.string(), "different campaign", "'another'", "--force"}, 2, d.path / "none2");
    // A sequence folder that is not one: refused before the output folder is made (it used to
    // be left behind with campaign.json in it).
    const fs::path bad_seq = d.path / "bad_seq.json";
    std::string text = two_drops();
    text.replace(text.find(shared_sequence().string()), shared_sequence().string().size(),
                 (d.path / "nowhere").string());
    write_text_file(bad_seq, text);
    b.expect_failure("sequence folder missing", "campaign " + q(bad_seq.string()) + " --out @OUT@",
                     {(d.path / "nowhere").string(), "EuRoC"});
    // --force starts over, but never by deleting the campaign file or its sequence.
    const fs::path holder = d.path / "holder";
    put(holder / "c.json", two_drops());
    b.expect_failure(
        "--force would delete the campaign file",
        "campaign " + q((holder / "c.json").string()) + " --out " + q(holder.string()) + " --force",
        {holder.string(), (holder / "c.json").string(), "--force would delete"}, 2,
        d.path / "none3");
    b.expect_failure(
        "--force would delete the sequence",
        "campaign " + q(c.string()) + " --out " + q(shared_sequence().string()) + " --force",
        {shared_sequence().string(), "--force would delete"}, 2, d.path / "none4");
    const fs::path cache_file = d.path / "cache_file";
    write_text_file(cache_file, "mine");
    const fs::path sim = d.path / "sim.json";
    write_text_file(
        sim,
        R"({"name": "s", "frontend": "simulated", "families": [{"family": "f", "runs": [{"label": "r", "faults": []}]}]})");
    b.expect_failure(
        "--cache is a file",
        "campaign " + q(sim.string()) + " --out @OUT@ --cache " + q(cache_file.string()),
        {cache_file.string(), "--cache", "not a folder"});
  }
  // An empty folder is written into, and the same campaign's folder resumed (nothing to do).
  const fs::path empty = d.path / "empty";
  fs::create_directories(empty);
  must_run("campaign " + q(c.string()) + " --out " + q(empty.string()), d.path, "empty");
  CHECK(fs::exists(empty / "results.csv"));
  const std::string csv = read_text_file(empty / "results.csv");
  const Result again =
      must_run("campaign " + q(c.string()) + " --out " + q(empty.string()), d.path, "again");
  CHECK_MESSAGE(again.err.find("0 runs to do, 3 already complete") != std::string::npos, again.err);
  CHECK(read_text_file(empty / "results.csv") == csv);
  // With --force a foreign folder is replaced.
  const fs::path mine = d.path / "mine2";
  put(mine / "thesis.tex", "mine");
  must_run("campaign " + q(c.string()) + " --out " + q(mine.string()) + " --force", d.path,
           "force");
  CHECK_FALSE(fs::exists(mine / "thesis.tex"));
  CHECK(read_text_file(mine / "results.csv") == csv);
}

TEST_CASE("hardening: campaign merge is atomic and refuses other campaigns and foreign folders") {
  const Finished& f = finished();
  test::TempDir d("hostile_merge");
  const std::string full_csv = read_text_file(f.full / "results.csv");
  // A shard of another campaign (same runs, another name).
  const fs::path alien = d.path / "alien";
  {
    const fs::path ac = d.path / "alien.json";
    write_text_file(ac, two_drops("alien"));
    must_run("campaign " + q(ac.string()) + " --out " + q(alien.string()) + " --shard 1/2", d.path,
             "alien");
  }
  {
    Batch b(d.path);
    const std::string s0 = q(f.s0.string()), s1 = q(f.s1.string());
    b.expect_failure("shard of another campaign",
                     "campaign merge --out @OUT@ " + s0 + " " + q(alien.string()),
                     {(alien / "campaign.json").string(), (f.s0 / "campaign.json").string(),
                      "another campaign", "'alien'", "'hostile'"});
    // The runs of one shard only: the merge fails and leaves nothing (it used to leave
    // OUT/runs and OUT/logs, which a later merge then trusted).
    b.expect_failure("runs missing", "campaign merge --out @OUT@ " + s0,
                     {"not complete", "5 frames"});
    b.expect_failure("not a shard folder",
                     "campaign merge --out @OUT@ " + s0 + " " + q(d.path.string()),
                     {d.path.string(), "no campaign.json"});
    const fs::path no_runs = d.path / "no_runs";
    fs::create_directories(no_runs);
    fs::copy_file(f.s1 / "campaign.json", no_runs / "campaign.json");
    b.expect_failure("shard without runs/",
                     "campaign merge --out @OUT@ " + s0 + " " + q(no_runs.string()),
                     {no_runs.string(), "no runs/"});
    b.expect_failure("shard folder missing",
                     "campaign merge --out @OUT@ " + s0 + " " + q((d.path / "gone").string()),
                     {(d.path / "gone").string(), "no such folder"});
    const fs::path mine = d.path / "mine";
    put(mine / "thesis.tex", "mine");
    b.expect_failure(
        "--out holds other files", "campaign merge --out " + q(mine.string()) + " " + s0 + " " + s1,
        {mine.string(), "not a campaign output folder", "--force"}, 2, d.path / "none0");
    const fs::path other = d.path / "other";
    put(other / "campaign.json", two_drops("another"));
    b.expect_failure("--out holds another campaign",
                     "campaign merge --out " + q(other.string()) + " " + s0 + " " + s1,
                     {other.string(), "another campaign", "'another'", "--force"}, 2,
                     d.path / "none1");
    b.expect_failure("--out holds a shard",
                     "campaign merge --force --out " + q(d.path.string()) + " " + q(alien.string()),
                     {d.path.string(), alien.string(), "delete"}, 2, d.path / "none2");
  }
  // A failed merge leaves nothing, so the good merge after it into the same folder gives the
  // one-folder campaign's results byte for byte.
  const fs::path out = d.path / "merged";
  CHECK(
      run_vifault("campaign merge --out " + q(out.string()) + " " + q(f.s0.string()), d.path).rc ==
      2);
  CHECK_FALSE(fs::exists(out));
  CHECK_FALSE(has_partial_sibling(out));
  must_run(
      "campaign merge --out " + q(out.string()) + " " + q(f.s0.string()) + " " + q(f.s1.string()),
      d.path, "merge");
  CHECK(read_text_file(out / "results.csv") == full_csv);
  CHECK_FALSE(has_partial_sibling(out));
  // Merging again into the merged folder (in place) keeps it; --force replaces a foreign one.
  must_run(
      "campaign merge --out " + q(out.string()) + " " + q(out.string()) + " " + q(f.s1.string()),
      d.path, "again");
  CHECK(read_text_file(out / "results.csv") == full_csv);
  const fs::path mine = d.path / "mine2";
  put(mine / "thesis.tex", "mine");
  must_run("campaign merge --force --out " + q(mine.string()) + " " + q(f.s0.string()) + " " +
               q(f.s1.string()),
           d.path, "force");
  CHECK_FALSE(fs::exists(mine / "thesis.tex"));
  CHECK(read_text_file(mine / "results.csv") == full_csv);
}

TEST_CASE("hardening: vifault report on a damaged campaign folder gives one error line") {
  const Finished& f = finished();
  test::TempDir d("hostile_report");
  Batch b(d.path);
  int n = 0;
  // A copy of the finished campaign folder, damaged by `edit`; the report must name `file`
  // (and `more`), exit 2, print no traceback and write nothing.
  auto damaged = [&](const std::string& what, const std::string& file,
                     const std::function<void(const fs::path&)>& edit,
                     std::vector<std::string> more = {}) {
    const fs::path dir = d.path / ("camp" + std::to_string(n++));
    fs::copy(f.full, dir, fs::copy_options::recursive);
    edit(dir);
    more.push_back((dir / file).string());
    b.expect_failure(what, "report " + q(dir.string()), more);
  };
  const std::string base = "runs/baseline/";
  const std::string run5 = "runs/camera_drop_5_frames/";
  auto truncate = [](const fs::path& p) {
    const std::string s = read_text_file(p);
    write_text_file(p, s.substr(0, s.size() / 2));
  };
  damaged("results.json truncated", "results.json",
          [&](const fs::path& c) { truncate(c / "results.json"); }, {"invalid JSON"});
  damaged("results.json missing", "results.json",
          [](const fs::path& c) { fs::remove(c / "results.json"); });
  damaged("results.json not an object", "results.json",
          [](const fs::path& c) { write_text_file(c / "results.json", "[1, 2]\n"); }, {"object"});
  damaged("results.json runs not an array", "results.json",
          [](const fs::path& c) { write_text_file(c / "results.json", R"({"runs": 3})"); },
          {"'runs'"});
  damaged("results.json run without id", "results.json",
          [](const fs::path& c) {
            replace_text(c / "results.json", "\"id\": \"baseline\"", "\"id\": 7");
          },
          {"runs[0].id"});
  damaged(
      "results.json not UTF-8", "results.json",
      [](const fs::path& c) { replace_text(c / "results.json", "camera_drop", "camera\xff\xfe"); },
      {"UTF-8"});
  damaged("sequence.txt missing", "sequence.txt",
          [](const fs::path& c) { fs::remove(c / "sequence.txt"); });
  damaged("sequence.txt empty", "sequence.txt",
          [](const fs::path& c) { write_text_file(c / "sequence.txt", "\n"); }, {"empty"});
  damaged("sequence folder gone", "nowhere/mav0/state_groundtruth_estimate0/data.csv",
          [](const fs::path& c) {
            write_text_file(c / "sequence.txt", (c / "nowhere").string() + "\n");
          },
          {"not found"});
  damaged("ground truth garbage", "seq/mav0/state_groundtruth_estimate0/data.csv:3",
          [](const fs::path& c) {
            fs::copy(shared_sequence(), c / "seq", fs::copy_options::recursive);
            replace_line(c / "seq/mav0/state_groundtruth_estimate0/data.csv", 3, "12a,garbage,,");
            write_text_file(c / "sequence.txt", (c / "seq").string() + "\n");
          });
  damaged("estimate.tum missing", base + "estimate.tum",
          [&](const fs::path& c) { fs::remove(c / base / "estimate.tum"); }, {"not found"});
  damaged("estimate.tum garbage", run5 + "estimate.tum:2", [&](const fs::path& c) {
    replace_line(c / run5 / "estimate.tum", 2, "1.5 x y z 0 0 0 1");
  });
  damaged("estimate.tum short line", run5 + "estimate.tum:4",
          [&](const fs::path& c) { replace_line(c / run5 / "estimate.tum", 4, "1.5 2 3"); },
          {"8 fields"});
  damaged("estimate.tum is a folder", run5 + "estimate.tum",
          [&](const fs::path& c) {
            fs::remove(c / run5 / "estimate.tum");
            fs::create_directories(c / run5 / "estimate.tum");
          },
          {"folder"});
  damaged("metrics.json truncated", run5 + "metrics.json",
          [&](const fs::path& c) { truncate(c / run5 / "metrics.json"); }, {"invalid JSON"});
  damaged("plan truncated", "plans/camera_drop_5_frames.json",
          [&](const fs::path& c) { truncate(c / "plans/camera_drop_5_frames.json"); });
  damaged("plan faults not an array", "plans/camera_drop_5_frames.json",
          [](const fs::path& c) {
            write_text_file(c / "plans/camera_drop_5_frames.json", R"({"faults": 1})");
          },
          {"'faults'"});
  damaged("plan fault start garbage", "plans/camera_drop_5_frames.json",
          [](const fs::path& c) {
            write_text_file(c / "plans/camera_drop_5_frames.json",
                            R"({"faults": [{"start": {"frame": "soon"}}]})");
          },
          {"faults[0]"});
  damaged("campaign.json truncated", "campaign.json",
          [&](const fs::path& c) { truncate(c / "campaign.json"); });
  // The paper's numbers (--paper) are an input too.
  const fs::path paper = d.path / "paper.json";
  write_text_file(paper, R"({"families": [{"family": "x", "runs": [{"ate_m": "big"}]}]})");
  b.expect_failure("--paper wrong shape",
                   "report " + q(f.full.string()) + " --paper " + q(paper.string()),
                   {paper.string(), "ate_m"});
  const fs::path paper2 = d.path / "paper2.json";
  write_text_file(paper2, "{\"families\": [");
  b.expect_failure("--paper truncated",
                   "report " + q(f.full.string()) + " --paper " + q(paper2.string()),
                   {paper2.string(), "invalid JSON"});
  b.expect_failure("report of a missing folder", "report " + q((d.path / "gone").string()),
                   {(d.path / "gone").string()});
  b.run();
  for (int i = 0; i < n; ++i)
    CHECK_FALSE(fs::exists(d.path / ("camp" + std::to_string(i)) / "report"));
}

TEST_CASE("hardening: vifault report: no traceback, no half-written page") {
  const Finished& f = finished();
  test::TempDir d("hostile_report_ok");
  const fs::path camp = d.path / "camp";
  fs::copy(f.full, camp, fs::copy_options::recursive);
  // A python that cannot be started: one line, exit 1.
  {
    test::CliOptions opt;
    opt.prefix = "VIFAULT_PYTHON=" + q((d.path / "no-python").string()) + " ";
    const test::CliResult r = test::run_cli(exe(), "report " + q(camp.string()), opt);
    CHECK(r.rc == 1);
    CHECK_MESSAGE(count_error_lines(r.err) == 1, r.err);
    CHECK(r.err.find("no-python") != std::string::npos);
    CHECK_FALSE(fs::exists(camp / "report"));
  }
  // The report, with its stdout closed early: no traceback (BrokenPipeError), the page whole.
  const int rc = test::shell_status(q(exe()) + " report " + q(camp.string()) + " 2>" +
                                    q((d.path / "err.txt").string()) + " | head -c 0");
  CHECK(rc == 0);
  const std::string err = read_text_file(d.path / "err.txt");
  CHECK_MESSAGE(err.find("Traceback") == std::string::npos, err);
  CHECK_MESSAGE(err.find("Error") == std::string::npos, err);
  CHECK(fs::exists(camp / "report/index.html"));
  for (const auto& e : fs::directory_iterator(camp))
    CHECK_MESSAGE(e.path().filename().string().rfind(".report.partial", 0) != 0, e.path());
  // An earlier report is replaced (a stale figure goes with it); a report/ that holds anything
  // else, or is a file, is refused and left as it was.
  write_text_file(camp / "report/traj_gone.png", "stale");
  const Result again = run_vifault("report " + q(camp.string()), d.path, 120, "again");
  CHECK_MESSAGE(again.rc == 0, again.err);
  CHECK(fs::is_regular_file(camp / "report/index.html"));
  CHECK_FALSE(fs::exists(camp / "report/traj_gone.png"));
  Batch b(d.path);
  write_text_file(camp / "report/notes.txt", "mine");
  b.expect_failure("report/ holds other files", "report " + q(camp.string()),
                   {(camp / "report").string(), "'notes.txt'"});
  const fs::path camp2 = d.path / "camp2";
  fs::copy(f.full, camp2, fs::copy_options::recursive);
  write_text_file(camp2 / "report", "mine");
  b.expect_failure("report is a file", "report " + q(camp2.string()),
                   {(camp2 / "report").string(), "not a folder"});
}

TEST_CASE("hardening: vifault demo into a missing folder, and without ffmpeg") {
  test::TempDir d("hostile_demo");
  // A campaign folder reduced to what the demo reads: a 1 s sequence with grey PNGs, the
  // baseline's and one run's estimate (the truth as TUM), no plan (fault-free).
  const fs::path seq = d.path / "seq";
  must_run("simulate --no-images --duration 1 --out " + q(seq.string()), d.path, "sim");
  replace_text(seq / "vifault.json", "\"has_images\": false", "\"has_images\": true");
  const cv::Mat grey(480, 752, CV_8UC1, cv::Scalar(90));
  for (const char* cam : {"cam0", "cam1"}) {
    std::istringstream csv(read_text_file(seq / "mav0" / cam / "data.csv"));
    std::string line;
    while (std::getline(csv, line))
      if (!line.empty() && line[0] != '#')
        REQUIRE(cv::imwrite(
            (seq / "mav0" / cam / "data" / line.substr(line.find(',') + 1)).string(), grey));
  }
  const fs::path camp = d.path / "camp";
  put(camp / "sequence.txt", seq.string() + "\n");
  std::string tum;
  for (const StampedPose& p : read_trajectory(seq / "mav0/state_groundtruth_estimate0/data.csv")) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "%.9f %.6f %.6f %.6f 0 0 0 1\n", ns_to_s(p.t_ns), p.T.p.x(),
                  p.T.p.y(), p.T.p.z());
    tum += buf;
  }
  put(camp / "runs/baseline/estimate.tum", tum);
  put(camp / "runs/f_r/estimate.tum", tum);
  const std::string demo = "demo --campaign " + q(camp.string()) + " --run f/r --out ";

  // Into a folder that does not exist yet: it is made, as for every other output (this died
  // of SIGPIPE: ffmpeg could not open its file and the frames went into a closed pipe).
  const fs::path mp4 = d.path / "new/folder/demo.mp4";
  const Result ok =
      run_vifault(demo + q(mp4.string()) + " --start 0 --duration 1", d.path, 120, "demo");
  CHECK_MESSAGE(ok.rc == 0, ok.err);
  CHECK(fs::file_size(mp4) > 0);
  CHECK_FALSE(fs::exists(mp4.string() + ".partial.mp4"));
  CHECK_FALSE(fs::exists(mp4.string() + ".partial.log"));

  // A campaign with `estimators`: the run's baseline is its estimator's ("est/baseline", folder
  // est_baseline), found through results.json; a run id that is not there is refused.
  const fs::path camp2 = d.path / "camp2";
  put(camp2 / "sequence.txt", seq.string() + "\n");
  put(camp2 / "runs/est_baseline/estimate.tum", tum);
  put(camp2 / "runs/est_f_r/estimate.tum", tum);
  put(camp2 / "results.json",
      R"({"runs": [{"id": "est/baseline", "family": "baseline", "estimator": "est"},
                   {"id": "est/f/r", "family": "f", "estimator": "est"}]})");
  const fs::path mp4_2 = d.path / "two.mp4";
  const Result two = run_vifault("demo --campaign " + q(camp2.string()) + " --run est/f/r --out " +
                                     q(mp4_2.string()) + " --start 0 --duration 1",
                                 d.path, 120, "two");
  CHECK_MESSAGE(two.rc == 0, two.err);
  CHECK(fs::exists(mp4_2));

  Batch b(d.path);
  b.expect_failure("--run not in results.json",
                   "demo --campaign " + q(camp2.string()) + " --run est/f_r --out @OUT@",
                   {(camp2 / "results.json").string(), "'est/f_r'"});
  const fs::path file = d.path / "a_file";
  write_text_file(file, "mine");
  b.expect_failure("--out under a file", demo + q((file / "demo.mp4").string()),
                   {file.string(), "cannot create output folder"}, 2, file / "demo.mp4");
  b.expect_failure("--duration 0", demo + "@OUT@ --duration 0", {"--duration"});
  b.expect_failure("--duration nan", demo + "@OUT@ --duration nan", {"--duration"});
  b.expect_failure("--start past the end", demo + "@OUT@ --start 100", {"--start", "past the end"});
  b.expect_failure("--start negative", demo + "@OUT@ --start -5", {"--start"});
  b.expect_failure("--out is a folder", demo + q(d.path.string()) + " --force",
                   {d.path.string(), "folder"}, 2, d.path / "none");
  // Without ffmpeg on the PATH the write into the pipe fails: exit 1 with one line, not a
  // signal, and no temporary file left.
  const fs::path bin = d.path / "bin";
  fs::create_directories(bin);
  fs::create_symlink("/usr/bin/timeout", bin / "timeout");
  Batch nb(d.path, RunEnv{d.path, "", "PATH=" + q(bin.string())});
  nb.expect_failure("no ffmpeg", demo + "@OUT@", {"ffmpeg failed", "not found"}, 1);
}

TEST_CASE("hardening: vifault report with run and family names that are not file names") {
  // Families "a b" and "a_b" (distinct run folders, one figure name), one with '/', '..' in it,
  // and a label outside ASCII (its run folder "x_.._up_caf__": the C++ maps every byte).
  test::TempDir d("hostile_names_report");
  const fs::path c = d.path / "c.json";
  auto fam = [](const std::string& f, const std::string& l, const char* fault) {
    return std::string(R"({"family": ")") + f + R"(", "runs": [{"label": ")" + l +
           R"(", "faults": [)" + fault + "]}]}";
  };
  write_text_file(
      c, campaign_text("names", "[" + fam("a b", "r", kDrop5) + ", " + fam("a_b", "s", kDrop10) +
                                    ", " + fam("x/../up", "caf\xc3\xa9", kDrop5) + "]"));
  const fs::path out = d.path / "out";
  must_run("campaign " + q(c.string()) + " --out " + q(out.string()), d.path, "camp");
  CHECK(fs::exists(out / "runs/x_.._up_caf__/estimate.tum"));
  const Result r = run_vifault("report " + q(out.string()), d.path, 120, "report");
  CHECK_MESSAGE(r.rc == 0, r.err);
  CHECK(r.err.find("Traceback") == std::string::npos);
  for (const char* f :
       {"traj_a_b.png", "traj_a_b-2.png", "error_a_b.png", "error_a_b-2.png", "traj_x_.._up.png"})
    CHECK_MESSAGE(fs::exists(out / "report" / f), f);
  CHECK_FALSE(fs::exists(d.path / "up"));
  CHECK_FALSE(fs::exists(out / "up"));
  // Every figure of the page is its own (two families, one file name: each got one).
  const std::string html = read_text_file(out / "report/index.html");
  CHECK(html.find("alt=\"traj_a_b.png\"") != std::string::npos);
  CHECK(html.find("alt=\"traj_a_b-2.png\"") != std::string::npos);
}
