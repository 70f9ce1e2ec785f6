// Hardening against hostile inputs and estimators: no write outside the output folder, no
// process that outlives a run, no raw control byte on the terminal, no silent wrong result.
// Every case watches a decoy folder beside the scratch folder (snapshot before and after), and
// every estimator carries a marker in its environment, so that any process it left behind
// (whatever its parent, group or session) is found in /proc afterwards.
#include <doctest/doctest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "hardening_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/sequence.hpp"

using namespace vifault;
using namespace vifault::hardening;

namespace {

/// The pids of the live processes (not zombies) whose environment holds `marker`.
std::vector<int> processes_with(const std::string& marker) {
  std::vector<int> pids;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream env(e.path() / "environ", std::ios::binary);
    const std::string s((std::istreambuf_iterator<char>(env)), std::istreambuf_iterator<char>());
    if (s.find(marker) == std::string::npos) continue;
    std::ifstream st(e.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(st)), std::istreambuf_iterator<char>());
    const auto paren = stat.rfind(')');
    if (paren != std::string::npos && paren + 2 < stat.size() && stat[paren + 2] == 'Z') continue;
    pids.push_back(std::stoi(name));
  }
  return pids;
}

/// Waits up to `s` seconds for at least `n` live processes with `marker` (a background child
/// of a shell starts a moment after the shell's next command may have run).
std::vector<int> wait_for_processes(const std::string& marker, std::size_t n, double s = 10.0) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<int> p = processes_with(marker);
  while (p.size() < n && std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    p = processes_with(marker);
  }
  return p;
}

/// Waits up to `s` seconds for no process with `marker` (a SIGKILLed one takes a moment).
std::vector<int> survivors(const std::string& marker, double s = 3.0) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<int> p = processes_with(marker);
  while (!p.empty() && std::chrono::steady_clock::now() - t0 < std::chrono::duration<double>(s)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    p = processes_with(marker);
  }
  return p;
}

std::string marker_of(const std::string& tag) {
  return "VIFAULT_TEST_MARK=" + tag + "_" + std::to_string(::getpid());
}

/// An estimator file running `script` under /bin/sh, writing the EuRoC CSV `est.csv`.
fs::path estimator_file(const fs::path& dir, const std::string& name, const std::string& script,
                        double timeout_s = 30) {
  const std::string mark = marker_of(name);
  Json j = {{"name", name},
            {"command", {"/bin/sh", "-c", script}},
            {"trajectory", "est.csv"},
            {"format", "euroc"},
            {"timeout_s", timeout_s},
            {"env", {{"VIFAULT_TEST_MARK", mark.substr(mark.find('=') + 1)}}}};
  const fs::path f = dir / (name + ".json");
  write_text_file(f, j.dump());
  return f;
}

// The shell line that copies the sequence's ground truth as the estimate (a perfect one).
const std::string kTruth = "cp {sequence}/mav0/state_groundtruth_estimate0/data.csv est.csv";

}  // namespace

TEST_CASE("hostile: data.csv file names are file names, never paths") {
  test::TempDir d("hostile_names");
  test::TempDir decoy("hostile_decoy");
  write_text_file(decoy.path / "victim.png", "keep me");
  watched_roots().push_back(decoy.path);
  Batch b(d.path);
  const std::string cam = "mav0/cam0/data.csv";
  int k = 0;
  auto name_case = [&](const std::string& what, const std::string& name, const std::string& expect) {
    const fs::path seq = copy_sequence(d.path, ("s" + std::to_string(k++)));
    replace_text(seq / cam, line_of(seq / cam, 3).substr(line_of(seq / cam, 3).find(',') + 1), name);
    const fs::path plan = d.path / "plan.json";
    if (!fs::exists(plan))
      write_text_file(plan, R"({"seed": 1, "faults": [{"id": "d", "type": "camera_drop",
        "start": {"time_s": 0.5}, "duration": {"frames": 2}}]})");
    b.expect_failure(what + " (inject)",
                     "inject --in " + q(seq.string()) + " --faults " + q(plan.string()) + " --out @OUT@",
                     {(seq / cam).string() + ":3", expect});
    b.expect_failure(what + " (run)",
                     "run --in " + q(seq.string()) + " --out @OUT@ --frontend simulated --init truth",
                     {(seq / cam).string() + ":3", expect});
  };
  name_case("absolute file name", (decoy.path / "victim.png").string(), "not a plain file name");
  name_case("file name climbing out", "../../../../victim.png", "not a plain file name");
  name_case("file name '..'", "..", "not a plain file name");
  name_case("file name that is a folder path", "sub/f.png", "not a plain file name");
  b.run();
  watched_roots().erase(std::find(watched_roots().begin(), watched_roots().end(), decoy.path));
}

TEST_CASE("hostile: duplicate data.csv file names and control bytes in them") {
  test::TempDir d("hostile_dup");
  Batch b(d.path);
  const std::string cam = "mav0/cam1/data.csv";
  const fs::path seq = copy_sequence(d.path, "dup");
  const std::string second = line_of(seq / cam, 2).substr(line_of(seq / cam, 2).find(',') + 1);
  replace_text(seq / cam, line_of(seq / cam, 4).substr(line_of(seq / cam, 4).find(',') + 1), second);
  b.expect_failure("two frames, one file", "run --in " + q(seq.string()) + " --out @OUT@ --frontend simulated --init truth",
                   {(seq / cam).string() + ":4", "also that of", ":2"});
  const fs::path esc = copy_sequence(d.path, "esc");
  replace_text(esc / cam, line_of(esc / cam, 3).substr(line_of(esc / cam, 3).find(',') + 1),
               "x\x1b[2Jy.png");
  b.expect_failure("escape sequence in a file name",
                   "run --in " + q(esc.string()) + " --out @OUT@ --frontend simulated --init truth",
                   {(esc / cam).string() + ":3", "x\\x1b[2Jy.png"});
  b.run();
}

TEST_CASE("hostile: the error line stays one line whatever the path holds") {
  test::TempDir d("hostile_nl");
  const fs::path weird = d.path / "a\nvifault: error: forged\n\x1b[31mred";
  const Result r = run_vifault("run --in " + q(weird.string()) + " --out " + q((d.path / "o").string()),
                               d.path);
  CHECK(r.rc == 2);
  CHECK(count_error_lines(r.err) == 1);
  CHECK(r.err.find('\x1b') == std::string::npos);
  CHECK(r.err.find("a\\nvifault: error: forged\\n\\x1b[31mred") != std::string::npos);
  // A path with control bytes is still a path: a sequence there is read and exported, and the
  // Kalibr files stay the YAML they should be (the path is only in a comment, escaped).
  const fs::path seq = copy_sequence(d.path, "s\nT_cam_imu: injected");
  const Result k = run_vifault("export kalibr --in " + q(seq.string()) + " --out " +
                                   q((d.path / "kal").string()), d.path);
  REQUIRE_MESSAGE(k.rc == 0, k.err);
  const YAML::Node chain = YAML::LoadFile((d.path / "kal" / "camchain-imucam.yaml").string());
  CHECK(chain.size() == 2);  // cam0 and cam1 only
  CHECK_FALSE(chain["T_cam_imu"]);
}

TEST_CASE("hostile: an estimator's links never take vifault's writes or reads out of {out}") {
  test::TempDir d("hostile_links");
  test::TempDir decoy("hostile_ldecoy");
  write_text_file(decoy.path / "passwd", "root:x:0:0\n");
  fs::create_directories(decoy.path / "dir");
  const Snapshot before = snapshot({decoy.path});
  const std::string dp = decoy.path.string();
  struct Case {
    std::string name, script;
    int rc;
    std::string status;
  };
  const std::vector<Case> cases = {
      // The output folder's estimator_out/ planted as a link to the decoy folder.
      {"plant_dir", kTruth + "; ln -s '" + dp + "/dir' ../../estimator_out", 0, "ok"},
      // An output that is a link to a file and one to a folder outside {out}.
      {"link_out", kTruth + "; ln -s '" + dp + "/passwd' passwd; ln -s '" + dp + "' tree", 0, "ok"},
      // The log planted as a link (vifault's own file, rewritten by rename, never through it).
      {"plant_log", kTruth + "; rm -f ../../estimator.log; ln -s '" + dp + "/passwd' ../../estimator.log", 0, "ok"},
      // The trajectory a link to a file outside, to /dev/zero, a FIFO.
      {"traj_link", "ln -s '" + dp + "/passwd' est.csv", 3, "bad_output"},
      {"traj_zero", "ln -s /dev/zero est.csv", 3, "bad_output"},
      {"traj_fifo", "mkfifo est.csv", 3, "bad_output"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const fs::path est = estimator_file(d.path, c.name, c.script, 20);
    const fs::path out = d.path / ("o_" + c.name);
    const Result r = run_vifault("run --estimator " + q(est.string()) + " --in " +
                                     q(shared_sequence().string()) + " --out " + q(out.string()),
                                 d.path, 60, c.name);
    CHECK_MESSAGE(r.rc == c.rc, r.err);
    const Json ej = load_json_file(out / "estimator.json");
    CHECK(ej["status"] == c.status);
    CHECK(fs::symlink_status(out / "estimator.log").type() == fs::file_type::regular);
    if (fs::exists(fs::symlink_status(out / "estimator_out")))
      CHECK(fs::symlink_status(out / "estimator_out").type() == fs::file_type::directory);
    CHECK_FALSE(fs::exists(out / "estimator_out" / "passwd"));
    CHECK_FALSE(fs::exists(out / "estimator_out" / "tree"));
    CHECK(survivors(marker_of(c.name)).empty());
  }
  const fs::path plant = d.path / "o_plant_dir";
  CHECK(load_json_file(plant / "estimator.json")["detail"].get<std::string>().find(
            "outside {out}") != std::string::npos);
  CHECK(load_json_file(d.path / "o_traj_fifo" / "estimator.json")["detail"].get<std::string>().find(
            "not a regular file") != std::string::npos);
  const std::vector<Change> diff = snapshot_diff(before, snapshot({decoy.path}));
  CHECK_MESSAGE(diff.empty(), "decoy changed:" << join_lines(diff));
}

TEST_CASE("hostile: nothing an estimator starts outlives the run") {
  test::TempDir d("hostile_procs");
  const fs::path seq = shared_sequence();
  struct Case {
    std::string name, script;
    double timeout;
    std::string status;
  };
  // A child in its own session (setsid) and a double-forked daemon leave the process group;
  // the loops would run for minutes.
  const std::string escape =
      "setsid sh -c 'while :; do sleep 0.05; done' </dev/null >/dev/null 2>&1 & "
      "( ( while :; do sleep 0.05; done ) & ) ; ";
  const std::vector<Case> cases = {
      {"leave", escape + kTruth, 30, "ok"},
      {"hang", escape + kTruth + "; sleep 600", 1.5, "timeout"},
      {"ignore_term", "trap '' TERM; " + escape + kTruth + "; while :; do sleep 0.05; done", 1.0, "timeout"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const fs::path est = estimator_file(d.path, c.name, c.script, c.timeout);
    const fs::path out = d.path / ("o_" + c.name);
    const Result r = run_vifault("run --estimator " + q(est.string()) + " --in " + q(seq.string()) +
                                     " --out " + q(out.string()), d.path, 60, c.name);
    CHECK_MESSAGE(r.rc == (c.status == "ok" ? 0 : 3), r.err);
    const Json ej = load_json_file(out / "estimator.json");
    CHECK(ej["status"] == c.status);
    // Gone when vifault returns (no waiting here beyond a SIGKILL's delivery).
    CHECK_MESSAGE(survivors(marker_of(c.name), 0.5).empty(), c.name);
    CHECK(ej["detail"].get<std::string>().find("left running") != std::string::npos);
  }
}

TEST_CASE("hostile: killing vifault (SIGKILL) takes its estimator and all it started along") {
  test::TempDir d("hostile_kill");
  const fs::path seq = shared_sequence();
  const std::string started = (d.path / "started").string();
  const fs::path est = estimator_file(
      d.path, "victim",
      "setsid sh -c 'while :; do sleep 0.05; done' </dev/null >/dev/null 2>&1 & "
      "touch '" + started + "'; while :; do sleep 0.05; done", 120);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const std::string out = (d.path / "o").string();
    const std::string ex = exe();
    ::execl(ex.c_str(), ex.c_str(), "run", "--estimator", est.c_str(), "--in", seq.c_str(),
            "--out", out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(started) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  REQUIRE(fs::exists(started));
  REQUIRE(wait_for_processes(marker_of("victim"), 2).size() >= 2);  // the estimator and its child
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  const std::vector<int> left = survivors(marker_of("victim"), 5.0);
  CHECK_MESSAGE(left.empty(), left.size() << " process(es) outlived vifault");
  for (int p : left) ::kill(p, SIGKILL);  // not to leave them to the next test
}

TEST_CASE("hostile: placeholders in a shell script are words, expanded once") {
  test::TempDir d("hostile_subst");
  // A sequence folder whose name holds shell syntax and a placeholder.
  const fs::path seq = copy_sequence(d.path, "s $(touch PWNED) `touch PWNED2` ' \" {out}");
  const fs::path est = estimator_file(
      d.path, "subst",
      "printf '%s' {sequence} > seen.txt; cp {sequence}/mav0/state_groundtruth_estimate0/data.csv est.csv");
  const fs::path out = d.path / "o";
  const Result r = run_vifault("run --estimator " + q(est.string()) + " --in " + q(seq.string()) +
                                   " --out " + q(out.string()), d.path);
  CHECK_MESSAGE(r.rc == 0, r.err);
  CHECK_FALSE(fs::exists(d.path / "PWNED"));
  CHECK_FALSE(fs::exists(d.path / "PWNED2"));
  CHECK_FALSE(fs::exists(out / "estimator_out" / "PWNED"));
  CHECK(read_text_file(out / "estimator_out" / "seen.txt") == fs::absolute(seq).string());
  CHECK(load_json_file(out / "estimator.json")["status"] == "ok");
}

TEST_CASE("hostile: an estimator's text reaches the terminal escaped") {
  test::TempDir d("hostile_term");
  const fs::path est = estimator_file(
      d.path, "term",
      "printf '1000,\\033[2J\\033]0;owned\\007,0,0,1,0,0,0\\n' > est.csv; printf '\\033[31m\\n'");
  const Result r = run_vifault("run --estimator " + q(est.string()) + " --in " +
                                   q(shared_sequence().string()) + " --out " + q((d.path / "o").string()),
                               d.path);
  CHECK(r.rc == 3);
  CHECK(r.err.find('\x1b') == std::string::npos);
  CHECK(r.err.find('\x07') == std::string::npos);
  CHECK(r.err.find("\\x1b") != std::string::npos);
}

TEST_CASE("hostile: a trajectory that shares no time with the sequence is not a result") {
  test::TempDir d("hostile_time");
  // The ground truth shifted by 1e18 ns (a leading 1 of the 19-digit times made a 2): every
  // pose valid, none at a camera time.
  const fs::path est = estimator_file(
      d.path, "shifted",
      "sed -E 's/^1([0-9]{18}),/2\\1,/' {sequence}/mav0/state_groundtruth_estimate0/data.csv > est.csv");
  const fs::path out = d.path / "o";
  const Result r = run_vifault("run --estimator " + q(est.string()) + " --in " +
                                   q(shared_sequence().string()) + " --eval --out " + q(out.string()),
                               d.path);
  CHECK_MESSAGE(r.rc == 3, r.err);
  const Json ej = load_json_file(out / "estimator.json");
  CHECK(ej["status"] == "bad_output");
  CHECK(ej["detail"].get<std::string>().find("within the sequence's camera times") != std::string::npos);
  // Control: the same poses unshifted are a result.
  const fs::path ok = estimator_file(d.path, "truth", kTruth);
  const Result r2 = run_vifault("run --estimator " + q(ok.string()) + " --in " +
                                    q(shared_sequence().string()) + " --eval --out " +
                                    q((d.path / "o2").string()), d.path);
  CHECK_MESSAGE(r2.rc == 0, r2.err);
  CHECK(load_json_file(d.path / "o2" / "estimator.json")["status"] == "ok");
}

TEST_CASE("hostile: killing a campaign (SIGKILL) ends its runs and their estimators") {
  test::TempDir d("hostile_camp");
  const std::string started = (d.path / "started").string();
  const fs::path est = estimator_file(
      d.path, "slow",
      "setsid sh -c 'while :; do sleep 0.05; done' </dev/null >/dev/null 2>&1 & "
      "touch '" + started + "'; while :; do sleep 0.05; done", 120);
  const Json camp = {
      {"name", "tie"},
      {"sequence", {{"path", shared_sequence().string()}}},
      {"frontend", "simulated"},
      {"estimators", {est.string()}},
      {"families",
       {{{"family", "camera_drop"},
         {"runs",
          {{{"label", "a"},
            {"faults",
             {{{"id", "d"}, {"type", "camera_drop"}, {"start", {{"time_s", 1}}},
               {"duration", {{"frames", 2}}}}}}}}}}}}};
  write_text_file(d.path / "tie.json", camp.dump());
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const std::string ex = exe(), file = (d.path / "tie.json").string(),
                      out = (d.path / "camp").string(), cache = (d.path / "cache").string();
    ::execl(ex.c_str(), ex.c_str(), "campaign", file.c_str(), "--out", out.c_str(), "--cache",
            cache.c_str(), "--jobs", "1", static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(started) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  REQUIRE(fs::exists(started));
  REQUIRE(wait_for_processes(marker_of("slow"), 2).size() >= 2);
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  const std::vector<int> left = survivors(marker_of("slow"), 5.0);
  CHECK_MESSAGE(left.empty(), left.size() << " process(es) outlived the campaign");
  for (int p : left) ::kill(p, SIGKILL);
}
