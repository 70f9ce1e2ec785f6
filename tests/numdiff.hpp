#pragma once
// Central-difference Jacobians for the tests of analytic derivatives.
#include <Eigen/Core>

namespace vifault::test {

/// The central-difference Jacobian of a function at a point: column k is
/// (f(h e_k) - f(-h e_k)) / (2 h), where f(d) evaluates the function at the point moved by the
/// n-vector d (the caller applies it: an addition, a boxplus, a rotation) and returns an
/// Eigen vector (the value, or its difference from a fixed reference).
template <class F>
Eigen::MatrixXd central_difference(F&& f, int n, double h) {
  Eigen::MatrixXd J;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(n);
    d[k] = h;
    const Eigen::VectorXd fp = f(d);
    const Eigen::VectorXd fm = f(Eigen::VectorXd(-d));
    if (k == 0) J.resize(fp.size(), n);
    J.col(k) = (fp - fm) / (2 * h);
  }
  return J;
}

}  // namespace vifault::test
