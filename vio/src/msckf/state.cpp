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
  for (std::size_t i = 0; i < s.clones.size(); ++i) {
    const int o = FilterState::clone_offset(static_cast<int>(i));
    Clone& c = s.clones[i];
    c.q_W_B = (quat_exp(dx.segment<3>(o)) * c.q_W_B).normalized();
    c.p_W_B += dx.segment<3>(o + 3);
  }
}

bool condition_covariance(Eigen::MatrixXd& P, double min_var) {
  P = 0.5 * (P + P.transpose()).eval();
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
  return s.P.allFinite();
}

}  // namespace vifault::vio
