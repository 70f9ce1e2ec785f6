#pragma once
// Trajectory generators: xr_walk (a person wearing a headset), a C2 spline through recorded
// poses (TUM / EuRoC ground truth), and analytic circle / static ones for tests.
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include "vifault/core/sequence.hpp"
#include "vifault/sim/trajectory.hpp"

namespace vifault::sim {

/// R_level: the headset looking horizontally along world +x, level. In EuRoC's rig the
/// cameras look along body +z and image-down is body -x, so body z -> forward (W +x),
/// body x -> up (W +z), body y -> right-hand completion (W -y).
Mat3 R_level();

/// Parameters of the xr_walk generator. All ranges are [min, max].
struct XrWalkParams {
  Vec3 box_min_m = Vec3(-2.5, -2.8, 0.5);  ///< free space of the room (EuRoC Vicon Room 1)
  Vec3 box_max_m = Vec3(2.5, 3.7, 2.3);
  double margin_m = 0.4;                   ///< work spots keep this far from the box walls
  double duration_s = 60.0;                ///< the trajectory covers [0, duration_s]
  double rest_s = 3.0;                     ///< motionless at the start [s] (>= 2 s)
  double eye_height_min_m = 1.55;          ///< eye height is drawn in this range [m]
  double eye_height_max_m = 1.75;
  double speed_min_m_s = 0.4;              ///< cruise walking speed range [m/s]
  double speed_max_m_s = 1.1;
  double pause_min_s = 1.0;                ///< pause at a work spot [s]
  double pause_max_s = 4.0;
  double yaw_max_deg = 60.0;               ///< look-around yaw relative to the heading [deg]
  double pitch_max_deg = 25.0;             ///< look-around pitch [deg]
  double roll_max_deg = 5.0;               ///< head roll [deg]
  double bob_amplitude_m = 0.02;           ///< vertical head bob while walking [m]
  double step_frequency_hz = 1.8;          ///< step frequency (vertical bob) [Hz]
  double sway_amplitude_m = 0.015;         ///< lateral sway at half the step frequency [m]
  std::uint64_t seed = 7;                  ///< trajectory seed (its own stream)
};

/// A person wearing a headset: rest, then walks between random work spots with pauses, turning
/// to face the next spot, looking around (yaw, pitch, roll as chains of minimum-jerk segments),
/// with head bob and sway while walking. Piecewise polynomial plus sinusoids: C2, exact.
std::unique_ptr<Trajectory> make_xr_walk(const XrWalkParams& p);

/// Uniform-knot cumulative cubic B-spline on SO(3) x R3 (C2), with analytic derivatives.
/// Control poses are the input poses resampled to a uniform grid (the spline approximates
/// them, smoothing at the scale of the knot spacing).
class SplineTrajectory final : public Trajectory {
 public:
  /// `poses` must be increasing in time, at least 4 of them. `knot_dt_ns` 0 = median spacing.
  explicit SplineTrajectory(const std::vector<StampedPose>& poses, TimeNs knot_dt_ns = 0,
                            std::string source = "poses");
  Kinematics at(TimeNs t_ns) const override;
  TimeNs t_begin_ns() const override { return t0_ns_; }
  TimeNs t_end_ns() const override;
  std::string name() const override { return "file:" + source_; }
  TimeNs knot_dt_ns() const { return dt_ns_; }

 private:
  TimeNs t0_ns_ = 0;   ///< time of control point 1 (index 0 is a padding point)
  TimeNs dt_ns_ = 0;
  std::vector<Quat> q_;     ///< control rotations R_W_B
  std::vector<Vec3> p_;     ///< control positions p_W_B
  std::vector<Vec3> dq_;    ///< Log(R_{i-1}^-1 R_i), dq_[0] unused
  std::string source_;
};

/// Reads a TUM file or EuRoC ground-truth CSV and fits a SplineTrajectory; InputError on a
/// missing, malformed, non-finite or too short file.
std::unique_ptr<Trajectory> make_file_trajectory(const std::filesystem::path& file);

/// Horizontal circle of radius r around `center` at constant speed, headset looking along the
/// tangent, with a pitch oscillation so every derivative is exercised.
struct CircleParams {
  Vec3 center_m = Vec3(0.0, 0.5, 1.6);
  double radius_m = 1.5;
  double period_s = 10.0;
  double pitch_amplitude_deg = 10.0;
  double pitch_period_s = 3.0;
  double duration_s = 60.0;
};
std::unique_ptr<Trajectory> make_circle(const CircleParams& p);

/// Motionless headset at `T_W_B` for [0, duration_s].
std::unique_ptr<Trajectory> make_static(const Pose& T_W_B, double duration_s);

}  // namespace vifault::sim
