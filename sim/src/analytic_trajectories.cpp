// Analytic trajectories for tests: a circle with pitch oscillation, and a static pose.
#include <cmath>
#include <numbers>

#include "motion_util.hpp"
#include "vifault/core/error.hpp"
#include "vifault/sim/generators.hpp"

namespace vifault::sim {
namespace {

class Circle final : public Trajectory {
 public:
  explicit Circle(const CircleParams& p) : p_(p) {}
  Kinematics at(TimeNs t_ns) const override {
    const double t = ns_to_s(t_ns);
    const double w = 2.0 * std::numbers::pi / p_.period_s;
    const double th = w * t, r = p_.radius_m;
    Kinematics k;
    const Vec3 p = p_.center_m + r * Vec3(std::cos(th), std::sin(th), 0.0);
    k.v_W = r * w * Vec3(-std::sin(th), std::cos(th), 0.0);
    k.a_W = -r * w * w * Vec3(std::cos(th), std::sin(th), 0.0);
    const detail::D2 yaw{th + 0.5 * std::numbers::pi, w, 0.0};  // along the tangent
    const detail::D2 pitch = detail::sinusoid(p_.pitch_amplitude_deg * std::numbers::pi / 180.0,
                                              2.0 * std::numbers::pi / p_.pitch_period_s, 0.0, t);
    Mat3 R;
    detail::head_orientation(yaw, pitch, detail::D2{}, R, k.omega_B, k.alpha_B);
    k.T_W_B = Pose(R, p);
    return k;
  }
  TimeNs t_begin_ns() const override { return 0; }
  TimeNs t_end_ns() const override { return s_to_ns(p_.duration_s); }
  std::string name() const override { return "circle"; }

 private:
  CircleParams p_;
};

class Static final : public Trajectory {
 public:
  Static(const Pose& T, double duration_s) : T_(T), duration_s_(duration_s) {}
  Kinematics at(TimeNs) const override {
    Kinematics k;
    k.T_W_B = T_;
    return k;
  }
  TimeNs t_begin_ns() const override { return 0; }
  TimeNs t_end_ns() const override { return s_to_ns(duration_s_); }
  std::string name() const override { return "static"; }

 private:
  Pose T_;
  double duration_s_;
};

}  // namespace

std::unique_ptr<Trajectory> make_circle(const CircleParams& p) {
  if (!(p.radius_m > 0.0) || !(p.period_s > 0.0) || !(p.pitch_period_s > 0.0) ||
      !(p.duration_s > 0.0))
    throw InputError("circle: radius_m, period_s, pitch_period_s and duration_s must be > 0");
  return std::make_unique<Circle>(p);
}

std::unique_ptr<Trajectory> make_static(const Pose& T_W_B, double duration_s) {
  if (!(duration_s > 0.0)) throw InputError("static: duration_s must be > 0");
  return std::make_unique<Static>(T_W_B, duration_s);
}

}  // namespace vifault::sim

namespace vifault::sim {

namespace {

class TimeShifted final : public Trajectory {
 public:
  TimeShifted(std::unique_ptr<Trajectory> inner, TimeNs shift_ns)
      : inner_(std::move(inner)), shift_ns_(shift_ns) {}
  Kinematics at(TimeNs t_ns) const override { return inner_->at(t_ns); }
  TimeNs t_begin_ns() const override { return inner_->t_begin_ns() + shift_ns_; }
  TimeNs t_end_ns() const override { return inner_->t_end_ns(); }
  std::string name() const override { return inner_->name(); }

 private:
  std::unique_ptr<Trajectory> inner_;
  TimeNs shift_ns_;
};

// The same motion of a body frame turned by a constant R_B_Bn about its origin.
class BodyRotated final : public Trajectory {
 public:
  BodyRotated(std::unique_ptr<Trajectory> inner, const Mat3& R_B_Bn)
      : inner_(std::move(inner)), R_B_Bn_(R_B_Bn), q_B_Bn_(R_B_Bn) {
    q_B_Bn_.normalize();
  }
  Kinematics at(TimeNs t_ns) const override {
    Kinematics k = inner_->at(t_ns);
    k.T_W_B = Pose(k.T_W_B.q * q_B_Bn_, k.T_W_B.p);
    k.omega_B = R_B_Bn_.transpose() * k.omega_B;
    k.alpha_B = R_B_Bn_.transpose() * k.alpha_B;
    return k;
  }
  TimeNs t_begin_ns() const override { return inner_->t_begin_ns(); }
  TimeNs t_end_ns() const override { return inner_->t_end_ns(); }
  std::string name() const override { return inner_->name(); }

 private:
  std::unique_ptr<Trajectory> inner_;
  Mat3 R_B_Bn_;
  Quat q_B_Bn_;
};

}  // namespace

std::unique_ptr<Trajectory> make_time_shifted(std::unique_ptr<Trajectory> inner, double start_s) {
  if (!inner) throw InputError("make_time_shifted: no trajectory");
  const TimeNs shift = s_to_ns(start_s);
  if (!(start_s >= 0.0) || inner->t_begin_ns() + shift >= inner->t_end_ns())
    throw InputError("key 'trajectory.start_s' = " + std::to_string(start_s) +
                     " s is not within the trajectory's " +
                     std::to_string(ns_to_s(inner->t_end_ns() - inner->t_begin_ns())) + " s");
  return std::make_unique<TimeShifted>(std::move(inner), shift);
}

std::unique_ptr<Trajectory> make_body_rotated(std::unique_ptr<Trajectory> inner, const Mat3& R_B_Bn) {
  if (!inner) throw InputError("make_body_rotated: no trajectory");
  return std::make_unique<BodyRotated>(std::move(inner), R_B_Bn);
}

Mat3 R_level_of(const CameraCalib& cam0, const CameraCalib& cam1) {
  const Mat3 R0 = cam0.T_B_C.q.toRotationMatrix(), R1 = cam1.T_B_C.q.toRotationMatrix();
  const Vec3 f = (R0.col(2) + R1.col(2)).normalized();  // mean optical axis, in B
  const Vec3 d = R0.col(1) + R1.col(1);                  // mean image-down direction, in B
  const Vec3 down = (d - d.dot(f) * f).normalized();
  const Vec3 up = -down, left = up.cross(f);
  Mat3 M;  // columns: forward, left, up, in B
  M.col(0) = f;
  M.col(1) = left;
  M.col(2) = up;
  return M.transpose();
}

}  // namespace vifault::sim
