#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include "vifault/app/command.hpp"

namespace vifault::app {

static double now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)), total_(total), t0_(now_s()) {
  const char* env = std::getenv("VIFAULT_PROGRESS");
  tty_ = (env && std::string(env) == "1") || ::isatty(2);
}

void Progress::update(std::size_t done) {
  if (total_ == 0) return;
  const double t = now_s();
  const double frac = static_cast<double>(done) / static_cast<double>(total_);
  const double elapsed = t - t0_;
  const double eta = done > 0 ? elapsed * (1.0 - frac) / frac : 0.0;
  if (tty_) {
    if (t - last_print_ < 0.2 && done < total_) return;
    last_print_ = t;
    std::fprintf(stderr, "\r%s %3.0f%% (%zu/%zu) elapsed %.0f s, eta %.0f s   ", label_.c_str(),
                 100.0 * frac, done, total_, elapsed, eta);
  } else {
    const int decile = static_cast<int>(frac * 10.0);
    if (decile == last_decile_) return;
    last_decile_ = decile;
    std::fprintf(stderr, "%s %3.0f%% (%zu/%zu) elapsed %.0f s, eta %.0f s\n", label_.c_str(),
                 100.0 * frac, done, total_, elapsed, eta);
  }
}

void Progress::finish() {
  if (tty_) std::fprintf(stderr, "\r%s done in %.1f s%40s\n", label_.c_str(), now_s() - t0_, "");
}

}  // namespace vifault::app
