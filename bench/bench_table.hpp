#pragma once
// The stage table of bench_pipeline: order statistics of the timings, one row per stage, the
// machine a table was measured on.
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "vifault/core/config.hpp"

namespace vifault::bench {

inline double wall_ms() {
  using namespace std::chrono;
  return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

struct Stats {
  double median = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
  std::size_t n = 0;
};
inline Stats stats(std::vector<double> v) {
  Stats s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5))]; };
  s.n = v.size();
  s.median = q(0.5);
  s.p90 = q(0.9);
  s.p99 = q(0.99);
  s.max = v.back();
  for (double x : v) s.mean += x / v.size();
  return s;
}

struct Row {
  std::string stage, unit;
  Stats cpu, wall;
  double budget_ms = 0;  ///< real-time budget per unit (0: none)
};

inline Json row_json(const Row& r) {
  Json j;
  j["stage"] = r.stage;
  j["unit"] = r.unit;
  for (auto [name, s] : {std::pair<const char*, const Stats*>{"cpu_ms", &r.cpu}, {"wall_ms", &r.wall}}) {
    j[name] = {{"median", s->median}, {"p90", s->p90}, {"p99", s->p99}, {"max", s->max},
               {"mean", s->mean}, {"count", s->n}};
  }
  if (r.budget_ms > 0) j["real_time_factor"] = r.budget_ms / r.cpu.median;
  return j;
}

inline std::string sh_out(const std::string& cmd) {
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[256];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

inline Json machine_json() {
  utsname u{};
  uname(&u);
  Json m;
  m["host"] = u.nodename;
  m["kernel"] = std::string(u.sysname) + " " + u.release;
  m["cpu"] = sh_out("grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'");
  m["cores"] = sh_out("nproc");
  m["load_average"] = sh_out("cut -d' ' -f1-3 /proc/loadavg");
  m["compiler"] = std::string("g++ ") + __VERSION__;
  m["build_type"] = VIFAULT_BUILD_TYPE;
  m["commit"] = sh_out(std::string("git -C ") + VIFAULT_SOURCE_DIR + " rev-parse --short HEAD 2>/dev/null");
  m["opencv_threads"] = cv::getNumThreads();
  return m;
}

}  // namespace vifault::bench
