#pragma once
// Estimators: any VIO that reads a EuRoC ASL folder and writes a trajectory, described by a
// small JSON file (docs/estimators.md), run as a child process on the (faulted) sequence and
// scored like our own MSCKF. The built-in `internal` estimator is our MSCKF in process.
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "vifault/core/config.hpp"
#include "vifault/core/sequence.hpp"

namespace vifault::app {

/// Where our filter's features come from: the KLT frontend on the images, tracks simulated from
/// the ground truth, or images when the sequence has them (`auto`, resolved before a run).
enum class FrontendMode { kImages, kSimulated, kAuto };
/// "images", "simulated", "auto".
const char* to_string(FrontendMode m);
/// The mode of its name; InputError "<source> '<s>': expected images, simulated or auto".
FrontendMode parse_frontend_mode(const std::string& s, const std::string& source);

/// One estimator file (strict: unknown keys are errors naming the key).
struct EstimatorSpec {
  std::string name;                  ///< shown in results; [A-Za-z0-9._-]
  std::vector<std::string> command;  ///< argv with {sequence} {out} {calib} {vifault} {dir}
  std::string trajectory;            ///< the file it writes, relative to {out}
  std::string format = "tum";        ///< tum | euroc
  std::string frame = "body";        ///< body (IMU) | cam0 (the sequence's extrinsic applied)
  double timeout_s = 600.0;          ///< wall-clock limit; the process group is killed past it
  double memory_mb = 0.0;            ///< address-space limit of the process (0: none)
  std::map<std::string, std::string> env;  ///< extra environment variables
  std::filesystem::path file;        ///< where it was read from (empty: built in)
  bool internal = false;             ///< our MSCKF in process (the name "internal")
};

/// Bounds of an estimator file's numbers: the wall-clock limit [s], and the address-space
/// limit [MiB] (2^40 MiB = 2^60 bytes: its rlim_t of bytes cannot overflow).
inline constexpr double kMaxTimeoutS = 1e7;
inline constexpr double kMaxMemoryMb = 1099511627776.0;

/// The name of the built-in estimator (our MSCKF, run in process by `vifault run`).
inline constexpr const char* kInternalEstimator = "internal";

/// Parses an estimator description; `source` names it in errors.
EstimatorSpec parse_estimator(const Json& j, const std::string& source);
/// An estimator by file path, or by name: "internal", or NAME.json / NAME/NAME.json in the
/// shipped estimators/ folder (find_resource). InputError naming what was looked for.
EstimatorSpec load_estimator(const std::string& file_or_name);
Json to_json(const EstimatorSpec& e);

/// How one external run ended.
struct EstimatorOutcome {
  std::string status = "ok";  ///< ok | crashed | timeout | no_output | bad_output
  std::string detail;         ///< one line: exit status, signal, the unparsable line, ...
  int exit_code = -1;         ///< exit status, or -1 when killed by a signal
  int signal = 0;             ///< the signal that ended it, 0 if none
  double wall_s = 0.0;
  double cpu_s = 0.0;         ///< user + system of the process and its waited-for children
  std::vector<StampedPose> poses;  ///< body (IMU) poses in the estimator's world frame
  std::string log_tail;       ///< its last output lines (20)
  std::string log_kept;       ///< its last 200 output lines, what estimator.log keeps
  int left_behind = 0;        ///< processes it left running, killed when it ended
};

/// Runs `e` on the EuRoC folder `sequence` with empty folder `out` and calibration folder
/// `calib`, writing its output to `log`. Never throws for what the estimator does (crash,
/// hang, garbage); throws RuntimeFailure if it cannot be started or this process is told to
/// stop (SIGINT / SIGTERM: the estimator and every process it started are killed first).
/// Nothing it starts outlives it (app/process.hpp). Its trajectory must be a regular file
/// (not a link) of at most 256 MiB whose poses overlap the sequence's camera times.
EstimatorOutcome run_estimator(const EstimatorSpec& e, const std::filesystem::path& sequence,
                               const std::filesystem::path& out,
                               const std::filesystem::path& calib,
                               const std::filesystem::path& log, const Sequence& seq);

/// Reads the trajectory `e` wrote into `out` (also after a crash or a timeout: what it had by
/// then) into o.poses, or gives `o` a status (no_output, bad_output) and a detail when the
/// status is still ok; the detail grows either way. The file must be a regular file, not a
/// link (the estimator is gone when this runs, so it cannot swap it), of at most 256 MiB, and
/// at least one pose must lie within one frame period of a camera time of `seq`.
void read_estimator_output(const EstimatorSpec& e, const std::filesystem::path& out,
                           const Sequence& seq, EstimatorOutcome& o);

/// Fraction of `cam_t_ns` with a pose within one frame period (their mean spacing; nearest
/// pose), and the time from the first camera time to the first pose [s] (NaN without poses).
struct PoseCoverage {
  double coverage = 0.0;
  double time_to_first_pose_s = 0.0;
  std::size_t poses = 0;
};
PoseCoverage pose_coverage(const std::vector<StampedPose>& poses,
                           const std::vector<TimeNs>& cam_t_ns);

struct ExternalRunOptions {
  std::filesystem::path faults;  ///< fault plan (empty: the sequence as it is)
  bool eval = false;
  bool force = false;
};

/// `vifault run --estimator`: builds the faulted folder (hard links for unchanged files) and
/// the Kalibr calibration in temporary folders, runs the estimator, writes OUT atomically
/// (estimate.tum, estimator.json, estimator.log, fault files, metrics.json with --eval) and
/// removes the temporary folders whatever happens. Returns 0 when the estimator ran ok, 3 when
/// it failed (its status recorded in OUT).
int run_external_command(const std::filesystem::path& in, const std::filesystem::path& out,
                         const EstimatorSpec& e, const ExternalRunOptions& opt);

}  // namespace vifault::app
