#pragma once
// Writes a faulted copy of a EuRoC ASL sequence that other VIOs (OpenVINS, VINS-Fusion,
// Basalt) read unchanged: kept images hard-linked (or copied), dropped frames left out of
// data.csv and data/, modified images rewritten as PNG, IMU rows removed or changed, ground
// truth and the sensor files copied byte for byte. Beside mav0/: fault_events.csv,
// fault_summary.json, fault_plan.json (the effective plan) and vifault.json.
#include <filesystem>
#include <string>

#include "vifault/core/config.hpp"
#include "vifault/core/sequence.hpp"
#include "vifault/faults/plan.hpp"

namespace vifault::faults {

struct FaultedSequence {
  std::filesystem::path out_dir;
  Json summary;  ///< as written to fault_summary.json
};

/// Applies `plan` to `seq` and writes the result into `out_dir` atomically (refused if it
/// exists unless `force`). `seq.root` may be empty for an in-memory sequence without images.
FaultedSequence write_faulted_sequence(const Sequence& seq, const FaultPlan& plan,
                                       const std::filesystem::path& out_dir, bool force,
                                       const std::string& plan_source = "fault plan");

/// Reads the sequence and the plan file, then write_faulted_sequence().
FaultedSequence write_faulted_sequence_files(const std::filesystem::path& seq_dir,
                                             const std::filesystem::path& plan_file,
                                             const std::filesystem::path& out_dir, bool force);

}  // namespace vifault::faults
