#pragma once
// A small EuRoC ASL folder for the harnesses that fuzz one file of a sequence: the
// default simulation (2.5 s: IMU, camera times, ground truth, sensor files), written once per
// process.
#include <filesystem>

#include "fuzz_util.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/sim/simulate.hpp"

namespace vifault::fuzz {

inline const Sequence& small_sequence() {
  static const Sequence seq = [] {
    sim::SimulateConfig cfg;
    cfg.duration_s = 2.5;
    cfg.trajectory.xr_walk.rest_s = 2.0;  // the least xr_walk takes
    return sim::simulate_sequence(cfg);
  }();
  return seq;
}

/// The folder of small_sequence() (metadata only, no images), made once.
inline const std::filesystem::path& sequence_folder() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = std::filesystem::temp_directory_path() /
                                    ("vifault_fuzz_seq_" + std::to_string(::getpid()));
    std::filesystem::remove_all(d);
    write_euroc_metadata(d, small_sequence());
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(std::filesystem::temp_directory_path() /
                                      ("vifault_fuzz_seq_" + std::to_string(::getpid())),
                                  ec);
    });
    return d;
  }();
  return dir;
}

}  // namespace vifault::fuzz
