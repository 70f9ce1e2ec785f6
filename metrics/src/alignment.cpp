#include "vifault/metrics/alignment.hpp"

#include <cmath>

#include <Eigen/SVD>

#include "vifault/core/error.hpp"

namespace vifault::metrics {

std::string to_string(AlignMethod m) {
  switch (m) {
    case AlignMethod::none: return "none";
    case AlignMethod::se3: return "se3";
    case AlignMethod::sim3: return "sim3";
    case AlignMethod::posyaw: return "posyaw";
    case AlignMethod::origin: return "origin";
  }
  return "none";
}

AlignMethod parse_align_method(const std::string& s, const std::string& where) {
  if (s == "none") return AlignMethod::none;
  if (s == "se3") return AlignMethod::se3;
  if (s == "sim3") return AlignMethod::sim3;
  if (s == "posyaw") return AlignMethod::posyaw;
  if (s == "origin") return AlignMethod::origin;
  throw InputError(where + ": alignment '" + s +
                   "' is not valid, expected none|origin|se3|sim3|posyaw");
}

Pose Alignment::apply(const Pose& T) const {
  Pose out;
  out.q = (Quat(R) * T.q).normalized();
  out.p = scale * (R * T.p) + t;
  return out;
}

namespace {

void check_sizes(const std::vector<Vec3>& est, const std::vector<Vec3>& ref, std::size_t min_n,
                 const char* what) {
  if (est.size() != ref.size())
    throw InputError(std::string(what) + " alignment: point sets differ in size");
  if (est.size() < min_n)
    throw InputError(std::string(what) + " alignment needs at least " + std::to_string(min_n) +
                     " matched poses, got " + std::to_string(est.size()));
}

void check_sizes_poses(std::size_t n_est, std::size_t n_ref) {
  if (n_est != n_ref) throw InputError("origin alignment: pose sets differ in size");
  if (n_est == 0) throw InputError("origin alignment needs at least 1 matched pose, got 0");
}

void means(const std::vector<Vec3>& est, const std::vector<Vec3>& ref, Vec3& mu_e, Vec3& mu_r) {
  mu_e.setZero();
  mu_r.setZero();
  for (std::size_t i = 0; i < est.size(); ++i) {
    mu_e += est[i];
    mu_r += ref[i];
  }
  mu_e /= static_cast<double>(est.size());
  mu_r /= static_cast<double>(est.size());
}

}  // namespace

Alignment umeyama(const std::vector<Vec3>& est, const std::vector<Vec3>& ref, bool with_scale) {
  const char* what = with_scale ? "sim3" : "se3";
  check_sizes(est, ref, 3, what);
  Vec3 mu_e, mu_r;
  means(est, ref, mu_e, mu_r);
  Mat3 C = Mat3::Zero();  // (1/n) sum (r - mu_r)(e - mu_e)^T
  double var_e = 0.0;     // (1/n) sum |e - mu_e|^2
  for (std::size_t i = 0; i < est.size(); ++i) {
    const Vec3 de = est[i] - mu_e;
    C += (ref[i] - mu_r) * de.transpose();
    var_e += de.squaredNorm();
  }
  const double n = static_cast<double>(est.size());
  C /= n;
  var_e /= n;
  if (!C.allFinite()) throw InputError(std::string(what) + " alignment: non-finite positions");
  Eigen::JacobiSVD<Mat3> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 S = Mat3::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
  Alignment a;
  a.method = with_scale ? AlignMethod::sim3 : AlignMethod::se3;
  a.R = svd.matrixU() * S * svd.matrixV().transpose();
  if (with_scale) {
    if (!(var_e > 1e-24))
      throw InputError("sim3 alignment: the estimate positions have no spread, scale undefined");
    a.scale = (svd.singularValues().asDiagonal() * S).trace() / var_e;
  }
  a.t = mu_r - a.scale * a.R * mu_e;
  a.n_fit = est.size();
  return a;
}

Alignment align_posyaw(const std::vector<Vec3>& est, const std::vector<Vec3>& ref) {
  check_sizes(est, ref, 2, "posyaw");
  Vec3 mu_e, mu_r;
  means(est, ref, mu_e, mu_r);
  Mat3 M = Mat3::Zero();  // sum e_c r_c^T; maximise trace(Rz M)
  for (std::size_t i = 0; i < est.size(); ++i) M += (est[i] - mu_e) * (ref[i] - mu_r).transpose();
  // trace(Rz(th) M) = cos(th) (M00 + M11) + sin(th) (M01 - M10) + M22.
  const double theta = std::atan2(M(0, 1) - M(1, 0), M(0, 0) + M(1, 1));
  Alignment a;
  a.method = AlignMethod::posyaw;
  a.R = Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
  a.t = mu_r - a.R * mu_e;
  a.n_fit = est.size();
  return a;
}

Alignment align_origin(const Pose& T_W_B_est0, const Pose& T_W_B_ref0) {
  const Pose T_ref_est = T_W_B_ref0 * T_W_B_est0.inverse();
  Alignment a;
  a.method = AlignMethod::origin;
  a.R = T_ref_est.q.toRotationMatrix();
  a.t = T_ref_est.p;
  a.n_fit = 1;
  return a;
}

Alignment fit_alignment(AlignMethod method, const std::vector<Vec3>& est,
                        const std::vector<Vec3>& ref) {
  switch (method) {
    case AlignMethod::se3: return umeyama(est, ref, false);
    case AlignMethod::sim3: return umeyama(est, ref, true);
    case AlignMethod::posyaw: return align_posyaw(est, ref);
    case AlignMethod::origin:
      throw InputError("origin alignment needs the first poses' orientations, not positions only");
    case AlignMethod::none: break;
  }
  Alignment a;
  a.n_fit = est.size();
  return a;
}

Alignment fit_alignment(AlignMethod method, const std::vector<Pose>& est,
                        const std::vector<Pose>& ref) {
  if (method == AlignMethod::origin) {
    check_sizes_poses(est.size(), ref.size());
    return align_origin(est.front(), ref.front());
  }
  std::vector<Vec3> p_est(est.size()), p_ref(ref.size());
  for (std::size_t i = 0; i < est.size(); ++i) p_est[i] = est[i].p;
  for (std::size_t i = 0; i < ref.size(); ++i) p_ref[i] = ref[i].p;
  return fit_alignment(method, p_est, p_ref);
}

}  // namespace vifault::metrics
