#pragma once
// Alignment of an estimated trajectory to the reference: p_ref ~= s R p_est + t.
#include <string>
#include <vector>

#include "vifault/core/lie.hpp"

namespace vifault::metrics {

enum class AlignMethod {
  none,    ///< identity
  se3,     ///< rotation + translation (Umeyama, s = 1)
  sim3,    ///< rotation + translation + scale (Umeyama)
  posyaw,  ///< rotation about the gravity axis z + translation (rpg_trajectory_evaluation)
  origin,  ///< the rigid motion that puts the first estimate pose on the first reference pose
           ///< (evo's --align_origin)
};

std::string to_string(AlignMethod m);
/// "none" | "origin" | "se3" | "sim3" | "posyaw"; throws InputError naming `where` otherwise.
AlignMethod parse_align_method(const std::string& s, const std::string& where);

/// The similarity that maps estimate world coordinates into the reference world.
struct Alignment {
  AlignMethod method = AlignMethod::none;
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  double scale = 1.0;
  std::size_t n_fit = 0;  ///< number of point pairs the fit used

  /// T_ref_est applied to an estimate pose: (R q, s R p + t).
  Pose apply(const Pose& T_W_B_est) const;
};

/// Umeyama (1991) least squares: minimises sum |ref_i - (s R est_i + t)|^2 with the reflection
/// fix (det(U) det(V) < 0 -> flip the last singular direction). with_scale = false fixes s = 1.
/// Needs >= 3 points; with_scale needs a non-zero spread of `est`. Throws InputError otherwise.
Alignment umeyama(const std::vector<Vec3>& est, const std::vector<Vec3>& ref, bool with_scale);

/// Yaw-only alignment: R = Rz(theta) maximising trace(Rz sum est_c ref_c^T), t = mu_ref - R mu_est,
/// s = 1 (rpg_trajectory_evaluation's posyaw). Needs >= 2 points.
Alignment align_posyaw(const std::vector<Vec3>& est, const std::vector<Vec3>& ref);

/// evo's origin alignment: T = T_ref0 T_est0^-1 (s = 1, n_fit = 1), so that the aligned first
/// estimate pose is the first reference pose.
Alignment align_origin(const Pose& T_W_B_est0, const Pose& T_W_B_ref0);

/// Dispatches on `method` (none returns the identity with n_fit = est.size()). Positions only:
/// throws InputError for origin, which needs orientations (use the Pose overload).
Alignment fit_alignment(AlignMethod method, const std::vector<Vec3>& est,
                        const std::vector<Vec3>& ref);
/// The same on matched poses; origin uses the first pair (at least one).
Alignment fit_alignment(AlignMethod method, const std::vector<Pose>& est,
                        const std::vector<Pose>& ref);

}  // namespace vifault::metrics
