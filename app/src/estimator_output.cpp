// What an external estimator wrote: its trajectory read, converted to the body frame and
// checked against the sequence (app::read_estimator_output).
#include <cstdio>

#include "vifault/app/estimator.hpp"
#include "vifault/core/error.hpp"

namespace fs = std::filesystem;

namespace vifault::app {

namespace {

std::vector<StampedPose> read_poses(const EstimatorSpec& e, const fs::path& file,
                                    const Sequence& seq) {
  std::vector<StampedPose> poses;
  if (e.format == "tum") {
    poses = read_tum(file);
  } else {
    for (const auto& g : read_groundtruth_csv(file)) poses.push_back({g.t_ns, g.T_W_B});
  }
  if (e.frame == "cam0") {
    // T_W_B = T_W_C0 * T_C0_B.
    const Pose T_C_B = seq.cam0.calib.T_B_C.inverse();
    for (auto& p : poses) p.T = p.T * T_C_B;
  }
  return poses;
}

}  // namespace

void read_estimator_output(const EstimatorSpec& e, const fs::path& out, const Sequence& seq,
                        EstimatorOutcome& o) {
  const auto fail = [&](const std::string& status, const std::string& why) {
    o.poses.clear();
    if (o.status == "ok") o.status = status;
    o.detail += (o.detail.empty() ? "" : "; ") + why;
  };
  const fs::path traj = out / e.trajectory;
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(traj, ec);
  if (ec || !fs::exists(st)) {
    if (o.status == "ok") fail("no_output", "it wrote no " + e.trajectory);
    return;
  }
  if (!fs::is_regular_file(st))
    return fail("bad_output", e.trajectory + " is not a regular file (a link, a FIFO, ...)");
  constexpr std::uintmax_t kMaxBytes = std::uintmax_t{256} << 20;
  const std::uintmax_t size = fs::file_size(traj, ec);
  if (ec || size > kMaxBytes)
    return fail("bad_output", e.trajectory + " is over " + std::to_string(kMaxBytes >> 20) + " MiB");
  try {
    o.poses = read_poses(e, traj, seq);
  } catch (const InputError& err) {
    // Named as the estimator knows it ({out}/...), not by the temporary folder.
    std::string what = err.what();
    const std::string prefix = traj.string();
    if (what.rfind(prefix, 0) == 0) what = e.trajectory + what.substr(prefix.size());
    return fail("bad_output", what);
  }
  if (o.poses.empty()) {
    if (o.status == "ok") fail("no_output", e.trajectory + " holds no pose");
    return;
  }
  if (pose_coverage(o.poses, seq.cam0.t_ns).coverage == 0.0) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "no pose of %s lies within the sequence's camera times "
                  "(poses %.3f to %.3f s, cameras %.3f to %.3f s)", e.trajectory.c_str(),
                  1e-9 * static_cast<double>(o.poses.front().t_ns),
                  1e-9 * static_cast<double>(o.poses.back().t_ns),
                  1e-9 * static_cast<double>(seq.cam0.t_ns.front()),
                  1e-9 * static_cast<double>(seq.cam0.t_ns.back()));
    fail("bad_output", buf);
  }
}

}  // namespace vifault::app
