// libFuzzer harness: what an external estimator writes as its trajectory
// (app::read_estimator_output, TUM or EuRoC CSV, body or cam0 frame, against the camera times
// of a small sequence). It never throws: a bad file is a status.
#include "fuzz_sequence_util.hpp"
#include "vifault/app/estimator.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static vifault::fuzz::InputFile file("traj");
  if (size < 1) return 0;
  // The first byte picks the format and the frame.
  vifault::app::EstimatorSpec e;
  e.trajectory = "vifault_fuzz_" + std::to_string(::getpid()) + "_traj";
  e.format = (data[0] & 1) ? "euroc" : "tum";
  e.frame = (data[0] & 2) ? "cam0" : "body";
  const auto& p = file.write(data + 1, size - 1);
  vifault::app::EstimatorOutcome o;
  vifault::app::read_estimator_output(e, p.parent_path(), vifault::fuzz::small_sequence(), o);
  if (o.status == "ok" && o.poses.empty()) __builtin_trap();
  if (o.status != "ok" && !o.poses.empty()) __builtin_trap();
  return 0;
}
