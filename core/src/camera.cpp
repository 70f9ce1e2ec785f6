#include "vifault/core/camera.hpp"

#include <algorithm>
#include <cmath>

#include "vifault/core/error.hpp"

namespace vifault {

std::string to_string(DistortionModel m) {
  return m == DistortionModel::kRadTan ? "radial-tangential" : "equidistant";
}

DistortionModel distortion_model_from_string(const std::string& s) {
  if (s == "radial-tangential" || s == "radtan") return DistortionModel::kRadTan;
  if (s == "equidistant" || s == "equi") return DistortionModel::kEquidistant;
  throw InputError("unknown distortion model '" + s +
                   "', expected radial-tangential or equidistant");
}

namespace {
// Equidistant theta_d(theta) = theta (1 + k1 th^2 + k2 th^4 + k3 th^6 + k4 th^8) and its slope.
double theta_d_of(const Vec4& d, double th, double* slope) {
  const double th2 = th * th;
  if (slope) {
    *slope = 1.0 + th2 * (3.0 * d[0] + th2 * (5.0 * d[1] + th2 * (7.0 * d[2] + th2 * 9.0 * d[3])));
  }
  return th * (1.0 + th2 * (d[0] + th2 * (d[1] + th2 * (d[2] + th2 * d[3]))));
}
}  // namespace

CameraModel::CameraModel(int width, int height, const Vec4& fxfycxcy, DistortionModel model,
                         const Vec4& dist)
    : width_(width), height_(height), k_(fxfycxcy), model_(model), d_(dist) {
  if (model_ != DistortionModel::kEquidistant) return;
  // The largest angle up to which theta_d increases (in 1 mrad steps, at most 180 degrees).
  for (double th = 1e-3; th < M_PI; th += 1e-3) {
    double slope = 0.0;
    theta_d_of(d_, th, &slope);
    if (!(slope > 0.0)) {
      theta_max_ = th - 1e-3;
      return;
    }
  }
}

Vec2 CameraModel::distort(const Vec2& m, Mat22* J) const {
  const double x = m.x(), y = m.y();
  if (model_ == DistortionModel::kRadTan) {
    const double k1 = d_[0], k2 = d_[1], p1 = d_[2], p2 = d_[3];
    const double r2 = x * x + y * y;
    const double rad = 1.0 + k1 * r2 + k2 * r2 * r2;
    const double xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    if (J) {
      const double drad_dr2 = k1 + 2.0 * k2 * r2;
      (*J)(0, 0) = rad + x * drad_dr2 * 2.0 * x + 2.0 * p1 * y + p2 * 6.0 * x;
      (*J)(0, 1) = x * drad_dr2 * 2.0 * y + 2.0 * p1 * x + p2 * 2.0 * y;
      (*J)(1, 0) = y * drad_dr2 * 2.0 * x + p1 * 2.0 * x + 2.0 * p2 * y;
      (*J)(1, 1) = rad + y * drad_dr2 * 2.0 * y + p1 * 6.0 * y + 2.0 * p2 * x;
    }
    return {xd, yd};
  }
  // Equidistant: theta_d = theta (1 + k1 th^2 + k2 th^4 + k3 th^6 + k4 th^8), m_d = theta_d/r m.
  const double r = std::sqrt(x * x + y * y);
  if (r < 1e-9) {
    if (J) J->setIdentity();
    return m;
  }
  const double th = std::atan(r);
  const double th2 = th * th;
  const double poly =
      1.0 + th2 * (d_[0] + th2 * (d_[1] + th2 * (d_[2] + th2 * d_[3])));
  const double thd = th * poly;
  const double s = thd / r;
  if (J) {
    const double dthd_dth =
        1.0 + th2 * (3.0 * d_[0] + th2 * (5.0 * d_[1] + th2 * (7.0 * d_[2] + th2 * 9.0 * d_[3])));
    const double dth_dr = 1.0 / (1.0 + r * r);
    const double ds_dr = (dthd_dth * dth_dr * r - thd) / (r * r);
    const Vec2 dr_dm(x / r, y / r);
    *J = s * Mat22::Identity() + m * (ds_dr * dr_dm.transpose());
  }
  return s * m;
}

bool CameraModel::undistort(const Vec2& md, Vec2& m) const {
  m = md;
  for (int it = 0; it < 30; ++it) {
    Mat22 J;
    const Vec2 r = distort(m, &J) - md;
    if (r.squaredNorm() < 1e-24) return true;
    const double det = J.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-12) return false;
    m -= J.inverse() * r;
    if (!m.allFinite()) return false;
  }
  Vec2 r = distort(m) - md;
  return r.norm() < 1e-9;
}

bool CameraModel::project(const Vec3& p_C, Vec2& uv, Mat23* J) const {
  const double z = p_C.z();
  if (!(z > 1e-6)) return false;
  const double iz = 1.0 / z;
  const Vec2 m(p_C.x() * iz, p_C.y() * iz);
  Mat22 Jd;
  const Vec2 md = distort(m, J ? &Jd : nullptr);
  uv = Vec2(k_[0] * md.x() + k_[2], k_[1] * md.y() + k_[3]);
  if (J) {
    Mat23 Jm;
    Jm << iz, 0.0, -p_C.x() * iz * iz, 0.0, iz, -p_C.y() * iz * iz;
    Mat22 Jk = Mat22::Zero();
    Jk(0, 0) = k_[0];
    Jk(1, 1) = k_[1];
    *J = Jk * Jd * Jm;
  }
  return uv.allFinite();
}

bool CameraModel::unproject(const Vec2& uv, Vec2& m) const {
  const Vec2 md((uv.x() - k_[2]) / k_[0], (uv.y() - k_[3]) / k_[1]);
  return undistort(md, m);
}

bool CameraModel::bearing(const Vec2& uv, Vec3& f) const {
  Vec2 m;
  if (!unproject(uv, m)) return false;
  f = Vec3(m.x(), m.y(), 1.0).normalized();
  return true;
}


bool CameraModel::ray(const Vec2& uv, Vec3& f) const {
  if (model_ != DistortionModel::kEquidistant) return bearing(uv, f);
  const Vec2 md((uv.x() - k_[2]) / k_[0], (uv.y() - k_[3]) / k_[1]);
  const double thd = md.norm();
  if (!std::isfinite(thd)) return false;
  if (thd < 1e-12) {
    f = Vec3(0.0, 0.0, 1.0);
    return true;
  }
  // theta_d increases on [0, theta_max_]: the root is bracketed there. Newton's steps, falling
  // back to bisection when a step leaves the bracket.
  double lo = 0.0, hi = theta_max_;
  if (!(theta_d_of(d_, hi, nullptr) >= thd)) return false;
  double th = std::min(thd, hi);
  for (int it = 0; it < 100; ++it) {
    double slope = 0.0;
    const double r = theta_d_of(d_, th, &slope) - thd;
    (r > 0.0 ? hi : lo) = th;
    double next = slope > 0.0 ? th - r / slope : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const bool done = std::abs(next - th) < 1e-15 || hi - lo < 1e-15;
    th = next;
    if (done) break;
  }
  if (!(std::abs(theta_d_of(d_, th, nullptr) - thd) < 1e-12) || th >= M_PI) return false;
  const double sn = std::sin(th) / thd;
  f = Vec3(sn * md.x(), sn * md.y(), std::cos(th));
  return f.allFinite();
}

bool CameraModel::project_ray(const Vec3& f, Vec2& uv) const {
  if (model_ != DistortionModel::kEquidistant) return project(f, uv);
  const double rxy = std::hypot(f.x(), f.y());
  const double th = std::atan2(rxy, f.z());
  if (!(th < M_PI - 1e-9) || th > theta_max_) return false;
  const double thd = theta_d_of(d_, th, nullptr);
  const Vec2 md = rxy < 1e-15 ? Vec2(0.0, 0.0) : Vec2(f.x(), f.y()) * (thd / rxy);
  uv = Vec2(k_[0] * md.x() + k_[2], k_[1] * md.y() + k_[3]);
  return uv.allFinite();
}

bool CameraModel::in_image(const Vec2& uv, double margin) const {
  return uv.x() >= -0.5 + margin && uv.y() >= -0.5 + margin && uv.x() <= width_ - 0.5 - margin &&
         uv.y() <= height_ - 0.5 - margin;
}

void check_timeshift(double shift_s, const std::string& where) {
  if (!(std::abs(shift_s) <= kMaxTimeshift_s))
    throw InputError(where + ": key 'timeshift_cam_imu' must be finite, at most 0.1 s in "
                     "magnitude");
}

TimeNs timeshift_ns(const CameraCalib& c) {
  return static_cast<TimeNs>(std::llround(c.timeshift_cam_imu_s * 1e9));
}

static Pose pose_from_row_major(const double* d) {
  Mat4 T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = d[4 * r + c];
  return Pose::from_matrix(T);
}

CameraCalib euroc_cam0() {
  static constexpr double T[16] = {
      0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
      0.999557249008,  0.0149672133247, 0.025715529948,   -0.064676986768,
      -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
      0.0, 0.0, 0.0, 1.0};
  CameraCalib c;
  c.comment = "VI-Sensor cam0 (MT9M034)";
  c.T_B_C = pose_from_row_major(T);
  c.rate_hz = 20.0;
  c.model = CameraModel(752, 480, Vec4(458.654, 457.296, 367.215, 248.375),
                        DistortionModel::kRadTan,
                        Vec4(-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05));
  return c;
}

CameraCalib euroc_cam1() {
  static constexpr double T[16] = {
      0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
      0.999598781151,  0.0130119051815, 0.0251588363115, 0.0453689425024,
      -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,
      0.0, 0.0, 0.0, 1.0};
  CameraCalib c;
  c.comment = "VI-Sensor cam1 (MT9M034)";
  c.T_B_C = pose_from_row_major(T);
  c.rate_hz = 20.0;
  c.model = CameraModel(752, 480, Vec4(457.587, 456.134, 379.999, 255.238),
                        DistortionModel::kRadTan,
                        Vec4(-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05));
  return c;
}

}  // namespace vifault
