// e2e_box_sequence OUT [DURATION_S] [SEED] [TRAJECTORY_FILE]: simulates a sequence like
// `vifault simulate` (xr_walk, or the given trajectory file) and writes box-room images.
#include <cstdio>
#include <exception>
#include <string>

#include "e2e/box_room.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: e2e_box_sequence OUT [DURATION_S] [SEED] [TRAJECTORY_FILE]\n");
    return 2;
  }
  try {
    vifault::sim::SimulateConfig cfg;
    if (argc > 2) cfg.duration_s = std::stod(argv[2]);
    if (argc > 3) cfg.seed = std::stoull(argv[3]);
    if (argc > 4) {
      cfg.trajectory.type = "file";
      cfg.trajectory.file = argv[4];
    }
    vifault::sim::require_valid(cfg, "e2e_box_sequence");
    const auto seq = vifault::e2e::write_box_room_sequence(argv[1], cfg);
    std::printf("%zu frames\n", seq.cam0.t_ns.size());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "e2e_box_sequence: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
