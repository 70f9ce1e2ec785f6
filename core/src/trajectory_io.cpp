// TUM trajectories (`t_s tx ty tz qx qy qz qw`) and the reader that takes TUM or a EuRoC
// ground-truth CSV.
#include <cmath>
#include <cstdio>

#include "csv_rows.hpp"
#include "vifault/core/sequence.hpp"

namespace fs = std::filesystem;

namespace vifault {

std::vector<StampedPose> read_tum(const fs::path& file) {
  std::vector<StampedPose> out;
  detail::for_each_csv_row(file, ' ', [&](const auto& f, const std::string& where) {
    if (f.size() != 8)
      throw InputError(where + ": expected 8 fields (t tx ty tz qx qy qz qw), got " +
                       std::to_string(f.size()));
    double v[8];
    for (int i = 1; i < 8; ++i) v[i] = parse_double(f[i], where, true);
    StampedPose sp;
    sp.t_ns = parse_seconds_to_ns(f[0], where);
    detail::check_increasing(out.empty() ? 0 : out.back().t_ns, sp.t_ns, out.empty(), where);
    const Quat q(v[7], v[4], v[5], v[6]);  // TUM order x y z w
    const bool finite = std::isfinite(q.norm()) && Vec3(v[1], v[2], v[3]).allFinite();
    if (finite && std::abs(q.norm() - 1.0) > 1e-2)
      throw InputError(where + ": quaternion (qx qy qz qw) does not have unit norm");
    // Non-finite poses (a diverged estimate) are kept as they are, so metrics can flag them.
    sp.T.q = finite ? q.normalized() : q;
    sp.T.p = Vec3(v[1], v[2], v[3]);
    out.push_back(sp);
  });
  return out;
}

void write_tum(const fs::path& file, const std::vector<StampedPose>& poses) {
  std::string s = "# timestamp tx ty tz qx qy qz qw\n";
  char buf[256];
  for (const auto& sp : poses) {
    const Quat& q = sp.T.q;
    std::snprintf(buf, sizeof buf, " %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", sp.T.p.x(), sp.T.p.y(),
                  sp.T.p.z(), q.x(), q.y(), q.z(), q.w());
    s += format_seconds(sp.t_ns);
    s += buf;
  }
  write_text_file(file, s);
}

std::vector<StampedPose> read_trajectory(const fs::path& file) {
  // The first data line tells the format: a comma makes it a EuRoC ground-truth CSV.
  bool euroc = false;
  detail::for_each_data_line(read_text_file(file), [&](std::string_view t, std::size_t) {
    euroc = t.find(',') != std::string_view::npos;
    return false;
  });
  if (!euroc) return read_tum(file);
  std::vector<StampedPose> out;
  for (const auto& g : read_groundtruth_csv(file)) out.push_back({g.t_ns, g.T_W_B});
  return out;
}

}  // namespace vifault
