#include "vifault/vio/state.hpp"

#include <cmath>

namespace vifault::vio {

void apply_correction(FilterState& s, const Eigen::VectorXd& dx) {
  ImuState& x = s.imu;
  x.q_W_B = (quat_exp(dx.segment<3>(0)) * x.q_W_B).normalized();
  x.p_W_B += dx.segment<3>(3);
  x.v_W_B += dx.segment<3>(6);
  x.bg += dx.segment<3>(9);
  x.ba += dx.segment<3>(12);
  for (int j = 0; j < s.n_landmarks(); ++j)
    s.landmarks[static_cast<std::size_t>(j)].p_W += dx.segment<3>(FilterState::landmark_offset(j));
  for (std::size_t i = 0; i < s.clones.size(); ++i) {
    const int o = s.clone_offset(static_cast<int>(i));
    Clone& c = s.clones[i];
    c.q_W_B = (quat_exp(dx.segment<3>(o)) * c.q_W_B).normalized();
    c.p_W_B += dx.segment<3>(o + 3);
  }
}

int FilterState::landmark_index(std::uint64_t id) const {
  for (std::size_t j = 0; j < landmarks.size(); ++j)
    if (landmarks[j].id == id) return static_cast<int>(j);
  return -1;
}

void symmetrize(Eigen::MatrixXd& P) {
  const Eigen::Index n = P.rows();
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j + 1; i < n; ++i) P(i, j) = P(j, i) = 0.5 * (P(i, j) + P(j, i));
}

bool condition_covariance(Eigen::MatrixXd& P, double min_var) {
  symmetrize(P);
  bool fixed = false;
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    if (!(P(i, i) >= min_var)) {
      P(i, i) = min_var;
      fixed = true;
    }
  }
  return fixed;
}

bool is_finite(const FilterState& s) {
  const ImuState& x = s.imu;
  if (!x.q_W_B.coeffs().allFinite() || !x.p_W_B.allFinite() || !x.v_W_B.allFinite() ||
      !x.bg.allFinite() || !x.ba.allFinite())
    return false;
  for (const Clone& c : s.clones)
    if (!c.q_W_B.coeffs().allFinite() || !c.p_W_B.allFinite()) return false;
  for (const Landmark& l : s.landmarks)
    if (!l.p_W.allFinite()) return false;
  return s.P.allFinite();
}

}  // namespace vifault::vio
