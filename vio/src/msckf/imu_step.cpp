#include "imu_step.hpp"

namespace vifault::vio {

namespace {

void process_noise(const Mat3& R, double dt, double sg2, double sa2, double sbg2, double sba2,
                   Mat15& Qd) {
  // Qd = G Qc G^T dt with noise entering through -R (rotation, velocity), -R dt/2 (position).
  Qd.setZero();
  const double q_th = sg2 * dt;
  const double q_v = sa2 * dt;
  Qd.block<3, 3>(kErrTheta, kErrTheta) = q_th * Mat3::Identity();
  Qd.block<3, 3>(kErrVel, kErrVel) = q_v * Mat3::Identity();
  Qd.block<3, 3>(kErrPos, kErrPos) = (q_v * dt * dt / 3.0) * Mat3::Identity();
  Qd.block<3, 3>(kErrPos, kErrVel) = (q_v * dt / 2.0) * Mat3::Identity();
  Qd.block<3, 3>(kErrVel, kErrPos) = (q_v * dt / 2.0) * Mat3::Identity();
  Qd.block<3, 3>(kErrBg, kErrBg) = sbg2 * dt * Mat3::Identity();
  Qd.block<3, 3>(kErrBa, kErrBa) = sba2 * dt * Mat3::Identity();
  (void)R;  // isotropic noise: R G R^T = G
}

}  // namespace

ImuState imu_step_mean(const ImuState& x, const Vec3& w0, const Vec3& w1, const Vec3& a0,
                       const Vec3& a1, double dt) {
  ImuState y = x;
  const Mat3 R0 = x.q_W_B.toRotationMatrix();
  const Vec3 w = 0.5 * (w0 + w1) - x.bg;
  y.q_W_B = (x.q_W_B * quat_exp(w * dt)).normalized();
  const Mat3 R1 = y.q_W_B.toRotationMatrix();
  const Vec3 A0 = R0 * (a0 - x.ba);
  const Vec3 A1 = R1 * (a1 - x.ba);
  const Vec3 g = gravity_W();
  y.v_W_B = x.v_W_B + g * dt + 0.5 * dt * (A0 + A1);
  y.p_W_B = x.p_W_B + x.v_W_B * dt + 0.5 * g * dt * dt + dt * dt / 6.0 * (2.0 * A0 + A1);
  return y;
}

void imu_step(ImuState& x, const Vec3& w0, const Vec3& w1, const Vec3& a0, const Vec3& a1,
              double dt, const ImuNoise& n, Mat15* Phi, Mat15* Qd, const FejStart* fej) {
  const ImuState y = imu_step_mean(x, w0, w1, a0, a1, dt);
  if (Phi) {
    const Vec3 w = 0.5 * (w0 + w1) - x.bg;
    const Mat3 R0 = fej ? fej->q_W_B.toRotationMatrix() : x.q_W_B.toRotationMatrix();
    const Mat3 R1 = y.q_W_B.toRotationMatrix();
    const Vec3 A0 = R0 * (a0 - x.ba);
    const Vec3 A1 = R1 * (a1 - x.ba);
    const Mat3 RJ = R1 * so3_right_jacobian(w * dt) * dt;
    const Mat3 SA0 = skew(A0), SA1 = skew(A1);
    const double d2 = dt * dt / 6.0;
    Mat15& F = *Phi;
    F.setIdentity();
    F.block<3, 3>(kErrTheta, kErrBg) = -RJ;
    F.block<3, 3>(kErrVel, kErrTheta) = -0.5 * dt * (SA0 + SA1);
    F.block<3, 3>(kErrVel, kErrBg) = 0.5 * dt * SA1 * RJ;
    F.block<3, 3>(kErrVel, kErrBa) = -0.5 * dt * (R0 + R1);
    F.block<3, 3>(kErrPos, kErrTheta) = -d2 * (2.0 * SA0 + SA1);
    F.block<3, 3>(kErrPos, kErrVel) = dt * Mat3::Identity();
    F.block<3, 3>(kErrPos, kErrBg) = d2 * SA1 * RJ;
    F.block<3, 3>(kErrPos, kErrBa) = -d2 * (2.0 * R0 + R1);
    if (fej) {
      F.block<3, 3>(kErrPos, kErrTheta) -= skew(fej->dp + fej->dv * dt);
      F.block<3, 3>(kErrVel, kErrTheta) -= skew(fej->dv);
    }
  }
  if (Qd) {
    process_noise(Mat3::Identity(), dt, n.gyro_noise_density * n.gyro_noise_density,
                  n.accel_noise_density * n.accel_noise_density,
                  n.gyro_random_walk * n.gyro_random_walk,
                  n.accel_random_walk * n.accel_random_walk, *Qd);
  }
  x.q_W_B = y.q_W_B;
  x.p_W_B = y.p_W_B;
  x.v_W_B = y.v_W_B;
}

void fallback_step(ImuState& x, const Vec3& w_meas, double dt, double sigma_acc,
                   double sigma_gyro, const ImuNoise& n, Mat15* Phi, Mat15* Qd) {
  const Vec3 w = w_meas - x.bg;
  x.q_W_B = (x.q_W_B * quat_exp(w * dt)).normalized();
  x.p_W_B += x.v_W_B * dt;
  if (Phi) {
    Phi->setIdentity();
    Phi->block<3, 3>(kErrTheta, kErrBg) = -x.q_W_B.toRotationMatrix() * so3_right_jacobian(w * dt) * dt;
    Phi->block<3, 3>(kErrPos, kErrVel) = dt * Mat3::Identity();
  }
  if (Qd) {
    process_noise(Mat3::Identity(), dt, sigma_gyro * sigma_gyro, sigma_acc * sigma_acc,
                  n.gyro_random_walk * n.gyro_random_walk,
                  n.accel_random_walk * n.accel_random_walk, *Qd);
  }
}

}  // namespace vifault::vio
