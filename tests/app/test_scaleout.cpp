// Scale-out as docs/campaigns.md describes it, run for real: the quick campaign split into
// shards through scripts/parallel_campaign.sh (GNU parallel, local processes and two "hosts"
// reached through a stand-in for ssh) and through scripts/slurm_campaign.sh (a Slurm job array
// on a one-node cluster started for the test), merged, gives the one-machine run byte for byte.
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "vifault/core/config.hpp"
#include "vifault/core/io.hpp"

namespace fs = std::filesystem;
using namespace vifault;

namespace {

int sh(const std::string& cmd) { return test::shell_status(cmd); }

bool have(const std::string& tool) {
  return sh("command -v " + tool + " >/dev/null 2>&1 || test -x /usr/sbin/" + tool) == 0;
}

std::string exe() { return VIFAULT_EXE; }
const fs::path kSource = VIFAULT_SOURCE_DIR;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string tail_of(const fs::path& p) {
  std::error_code ec;
  if (!fs::exists(p, ec)) return "(no " + p.string() + ")";
  const std::string s = read_text_file(p);
  return s.size() > 2000 ? s.substr(s.size() - 2000) : s;
}

// The shipped quick campaign copied into `work` (relative paths below resolve against it), and
// the one-machine run of it into work/ref with its own sequence cache.
fs::path one_machine_run(const fs::path& work) {
  fs::copy_file(kSource / "campaigns" / "quick.json", work / "quick.json");
  const fs::path ref = work / "ref";
  const int rc = sh("VIFAULT_CACHE=" + (work / "cache").string() + " " + exe() + " campaign " +
                    (work / "quick.json").string() + " --out " + ref.string() +
                    " --jobs 2 >/dev/null 2>" + (work / "ref.err").string());
  REQUIRE_MESSAGE(rc == 0, tail_of(work / "ref.err"));
  REQUIRE(fs::exists(ref / "results.csv"));
  return ref;
}

// A sharded, merged output equals the one-machine run: results.csv byte for byte, every run's
// estimate and metrics byte for byte, and its score against the baseline.
void check_same_results(const fs::path& ref, const fs::path& got) {
  REQUIRE(fs::exists(got / "results.csv"));
  CHECK(read_text_file(got / "results.csv") == read_text_file(ref / "results.csv"));
  std::size_t runs = 0;
  for (const auto& e : fs::directory_iterator(ref / "runs")) {
    const std::string name = e.path().filename().string();
    for (const char* f : {"estimate.tum", "metrics.json"})
      CHECK_MESSAGE(read_text_file(got / "runs" / name / f) == read_text_file(e.path() / f),
                    name << "/" << f);
    // Scored against the baseline: the same numbers (the file also names its inputs' paths).
    Json got_vs = load_json_file(got / "vs_baseline" / (name + ".json"));
    Json ref_vs = load_json_file(ref / "vs_baseline" / (name + ".json"));
    got_vs.erase("inputs");
    ref_vs.erase("inputs");
    CHECK_MESSAGE(got_vs == ref_vs, name);
    ++runs;
  }
  CHECK(runs == 5);  // quick.json: the baseline and 4 faulted runs
}

bool alive(const std::string& pid) {
  // A zombie no longer runs (an orphan may stay unreaped in a container).
  std::ifstream in("/proc/" + pid + "/stat");
  std::string line;
  if (!std::getline(in, line)) return false;
  const auto close = line.rfind(')');
  return close != std::string::npos && close + 2 < line.size() && line[close + 2] != 'Z';
}

}  // namespace

TEST_CASE(
    "slow: scale-out: GNU parallel shards, local and over two hosts, equal the one-machine run") {
  if (!have("parallel"))
    VIFAULT_SKIP("GNU parallel is not installed (scripts/install_deps.sh installs it)");
  test::TempDir d("par");
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path ref = one_machine_run(d.path);
  MESSAGE("one-machine run: " << seconds_since(t0) << " s");

  // 1. Three shards as local processes, sharing the reference run's sequence cache.
  const auto t1 = std::chrono::steady_clock::now();
  const fs::path local = d.path / "local";
  REQUIRE_MESSAGE(sh("VIFAULT=" + exe() + " VIFAULT_CACHE=" + (d.path / "cache").string() + " " +
                     (kSource / "scripts/parallel_campaign.sh").string() + " " +
                     (d.path / "quick.json").string() + " " + local.string() + " 3 -j3 >" +
                     (d.path / "local.log").string() + " 2>&1") == 0,
                  tail_of(d.path / "local.log"));
  check_same_results(ref, local);
  MESSAGE("GNU parallel, 3 local shards: " << seconds_since(t1) << " s");

  // 2. Four shards over two hosts, as across machines with a shared folder: `-S` with two host
  // names that the stand-in for ssh runs here, in $HOME with a clean environment, so the shards
  // see only what parallel passes on (the command line, --workdir). Relative paths, and no
  // VIFAULT_CACHE: the shards simulate the sequence into OUT/.cache, the first one under its
  // lock while the others wait for it.
  const auto t2 = std::chrono::steady_clock::now();
  const fs::path home = d.path / "home";
  fs::create_directories(home);
  const fs::path hosts_log = d.path / "hosts.log";
  const std::string cmd = "cd " + d.path.string() + " && HOME=" + home.string() +
                          " LOOPBACK_SSH_LOG=" + hosts_log.string() + " VIFAULT=" + exe() + " " +
                          (kSource / "scripts/parallel_campaign.sh").string() +
                          " quick.json hosts 4 --ssh " +
                          (kSource / "tests/app/loopback_ssh.sh").string() +
                          " -S 1/hostA,1/hostB --workdir " + d.path.string() + " >hosts.out 2>&1";
  REQUIRE_MESSAGE(sh(cmd) == 0, tail_of(d.path / "hosts.out"));
  check_same_results(ref, d.path / "hosts");
  std::multiset<std::string> hosts;
  {
    std::istringstream in(read_text_file(hosts_log));
    for (std::string h; std::getline(in, h);) hosts.insert(h);
  }
  CHECK(hosts.count("hostA") >= 1);
  CHECK(hosts.count("hostB") >= 1);
  CHECK(hosts.size() == 4);  // one call per shard
  CHECK(fs::is_directory(d.path / "hosts" / ".cache"));
  MESSAGE("GNU parallel, 4 shards over 2 hosts: " << seconds_since(t2) << " s");
}

namespace {
// The throwaway cluster of tests/app/slurm_cluster.sh, stopped (daemons, job steps, files)
// when the test case ends however it ends; the script's watchdog covers a killed test.
struct SlurmCluster {
  fs::path dir;
  fs::path script = kSource / "tests/app/slurm_cluster.sh";
  bool up = false;
  explicit SlurmCluster(fs::path d) : dir(std::move(d)) {}
  bool start(const fs::path& log) {
    up = true;
    return sh("bash " + script.string() + " start " + dir.string() + " " +
              std::to_string(::getpid()) + " >" + log.string() + " 2>&1") == 0;
  }
  void stop() {
    if (up) sh("bash " + script.string() + " stop " + dir.string() + " >/dev/null 2>&1");
    up = false;
  }
  ~SlurmCluster() { stop(); }
};
}  // namespace

TEST_CASE("slow: scale-out: a Slurm job array of shards, merged, equals the one-machine run") {
  if (::geteuid() != 0)
    VIFAULT_SKIP(
        "the one-node Slurm cluster needs root (munged, slurmctld and slurmd run as root)");
  for (const char* t : {"munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scancel"})
    if (!have(t))
      VIFAULT_SKIP(t << " is not installed (scripts/install_deps.sh installs slurm-wlm and munge)");
  test::TempDir d("slurmwork");
  test::TempDir cluster_dir("slurm");  // short: the munge socket's path must fit a sockaddr_un
  const auto t0 = std::chrono::steady_clock::now();
  SlurmCluster cluster(cluster_dir.path / "c");
  REQUIRE_MESSAGE(cluster.start(d.path / "cluster.log"), tail_of(d.path / "cluster.log"));
  MESSAGE("cluster up (node idle): " << seconds_since(t0) << " s");
  std::vector<std::string> daemons;
  for (const char* p : {"munged.pid", "slurmctld.pid", "slurmd.pid"}) {
    REQUIRE(fs::exists(cluster.dir / p));
    std::string pid = read_text_file(cluster.dir / p);
    pid.erase(std::remove(pid.begin(), pid.end(), '\n'), pid.end());
    CHECK(alive(pid));
    daemons.push_back(pid);
  }

  const auto t1 = std::chrono::steady_clock::now();
  const fs::path ref = one_machine_run(d.path);
  MESSAGE("one-machine run: " << seconds_since(t1) << " s");

  // The array as docs/campaigns.md gives it, with ids 1, 3, 5 (the script counts shards from the
  // lowest id, in steps), every task writing into the same folder; no VIFAULT_CACHE, so the
  // first task simulates the sequence into OUT/.cache while the others wait on its lock.
  // sbatch exports the environment: VIFAULT names the binary, VIFAULT_TEST_CLUSTER lets the
  // cluster's stop find the tasks should one be left.
  const auto t2 = std::chrono::steady_clock::now();
  const std::string env = "SLURM_CONF=" + (cluster.dir / "slurm.conf").string() +
                          " VIFAULT_TEST_CLUSTER=" + cluster.dir.string() + " VIFAULT=" + exe() +
                          " PATH=$PATH:/usr/sbin ";
  const std::string script = (kSource / "scripts/slurm_campaign.sh").string();
  const int rc = sh("cd " + d.path.string() + " && " + env + "sbatch --wait --array=1-5:2 " +
                    script + " quick.json slurm >sbatch.out 2>&1");
  std::string logs;
  std::size_t n_logs = 0;
  for (const auto& e : fs::directory_iterator(d.path))
    if (e.path().filename().string().rfind("vifault-", 0) == 0) {
      ++n_logs;
      logs += e.path().filename().string() + ":\n" + tail_of(e.path()) + "\n";
    }
  REQUIRE_MESSAGE(rc == 0, tail_of(d.path / "sbatch.out")
                               << logs << tail_of(cluster.dir / "slurmctld.log"));
  CHECK_MESSAGE(n_logs == 3, logs);  // one log per array task (#SBATCH --output)
  CHECK(fs::is_directory(d.path / "slurm" / ".cache"));
  MESSAGE("Slurm array of 3 shards (sbatch --wait): " << seconds_since(t2) << " s");

  // An array of listed ids would leave shards out: every task refuses to start (exit 2).
  CHECK_MESSAGE(sh("cd " + d.path.string() + " && " + env +
                   "sbatch --wait --array=1,4,5 --output=" + "list-%a.log " + script +
                   " quick.json list >list.out 2>&1") != 0,
                tail_of(d.path / "list.out"));
  CHECK_FALSE(fs::exists(d.path / "list"));
  CHECK(read_text_file(d.path / "list-4.log").find("must be a range") != std::string::npos);
  REQUIRE(sh("cd " + d.path.string() + " && " + exe() +
             " campaign merge --out slurm slurm >merge.out 2>&1") == 0);
  check_same_results(ref, d.path / "slurm");

  // Stopping leaves no daemon and no file behind.
  const auto t3 = std::chrono::steady_clock::now();
  cluster.stop();
  MESSAGE("cluster stopped: " << seconds_since(t3) << " s");
  for (const auto& pid : daemons) CHECK_MESSAGE(!alive(pid), "daemon " << pid << " still runs");
  CHECK_FALSE(fs::exists(cluster.dir));
}
