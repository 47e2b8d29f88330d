// One sample's step of the IMU pre-integration (imu/preintegrated_imu.hpp),
// apart from PreintegratedImu so that the dense kernel modules compile the
// same math for their instruction sets (graph/dense_kernels.hpp:
// preintegrate, the planner's future factors). Internal linkage: each
// translation unit keeps its own code.
#pragma once

#include <Eigen/Core>

#include "geometry/so3.hpp"
#include "imu/preintegrated_imu.hpp"

namespace cobsp::imu {
namespace {

// One sample's Jacobians, in the structure integrate() uses. With h = dt/2:
// A = [[T, 0, 0], [h D, I, dt I], [D, 0, I]] on [theta, dp, dv] and the
// calibration columns G = [[C, 0], [0, h V], [0, V]] on [drift, bias].
struct StepJacobians {
  Matrix3 T;  // d theta+ / d theta
  Matrix3 D;  // d v+ / d theta (d p+ / d theta = h D)
  Matrix3 V;  // d v+ / d accel (R dt; d p+ / d accel = h V)
  Matrix3 C;  // d theta+ / d rate (Jr^-1 dt)
  double dt = 0, h = 0;
};

// The sample's Jacobians at `delta`, then delta, its bias Jacobian H and
// delta_t advanced over the sample (everything but the covariance, which
// needs only the Jacobians).
inline StepJacobians advance(const ImuCalibration& bias_hat, const Vector3& specific_force_B,
                             const Vector3& angular_rate_B, double dt, Vector9& delta,
                             Matrix9x6& H_bias, double& delta_t) {
  namespace so3 = geometry::so3;
  const Vector3 a = specific_force_B - bias_hat.accel_bias;
  const Vector3 w = angular_rate_B - bias_hat.gyro_drift;
  const Vector3 theta = delta.head<3>();
  const Vector3 p = delta.segment<3>(3);
  const Vector3 v = delta.tail<3>();

  const so3::ExpAndJacobians ej = so3::exp_and_jacobians(theta);
  const Matrix3& R = ej.R;
  const Matrix3& Jr = ej.Jr;
  const Matrix3& Jr_inv = ej.Jr_inv;
  const Vector3 w_tangent = Jr_inv * w;
  const Vector3 a_nav = R * a;
  const double dt22 = 0.5 * dt * dt;

  // The Jacobians of the new delta w.r.t. the old one, the corrected
  // acceleration and the corrected rate (StepJacobians):
  //   T = I + d(Jr^-1 w)/dtheta dt, D = d(R a)/dtheta dt, V = R dt,
  //   C = Jr^-1 dt.
  StepJacobians J;
  J.dt = dt;
  J.h = 0.5 * dt;
  J.T =
      Matrix3::Identity() - (Jr_inv * so3::right_jacobian_times_derivative(theta, w_tangent)) * dt;
  J.D = (R * so3::hat(-a) * Jr) * dt;
  J.V = R * dt;
  J.C = Jr_inv * dt;

  // Bias Jacobians: H <- A H - [C, 0; 0, h V; 0, V] (the corrected inputs
  // fall with the calibration), columns [drift, bias].
  {
    const Matrix9x6 H = H_bias;
    const Eigen::Matrix<double, 3, 6> DH = J.D * H.topRows<3>();
    H_bias.topRows<3>() = J.T * H.topRows<3>();
    H_bias.middleRows<3>(3) = H.middleRows<3>(3) + dt * H.bottomRows<3>() + J.h * DH;
    H_bias.bottomRows<3>() = H.bottomRows<3>() + DH;
    H_bias.block<3, 3>(0, 0) -= J.C;
    H_bias.block<3, 3>(3, 3) -= J.h * J.V;
    H_bias.block<3, 3>(6, 3) -= J.V;
  }

  delta.head<3>() = theta + w_tangent * dt;
  delta.segment<3>(3) = p + v * dt + a_nav * dt22;
  delta.tail<3>() = v + a_nav * dt;
  delta_t += dt;
  return J;
}

// P <- F P F^T for the delta's covariance (N = 9, F = A) or the combined
// one (N = 15, F = [[A, G], [0, I]]), by F's blocks: F P's delta rows are
// [T P_t + C P_d; P_p + dt P_v + h E; P_v + E] with E = D P_t + V P_b (the
// calibration rows only where N = 15), and the same on the columns. The
// calibration rows and columns of F P F^T are F P's (unchanged below P22).
template <int N>
void propagate(Eigen::Matrix<double, N, N>& P, const StepJacobians& J) {
  static_assert(N == 9 || N == 15, "the delta's or the combined covariance");
  using Rows = Eigen::Matrix<double, 3, N>;
  // F P: rows of the delta, all N columns (the calibration rows stay P's).
  Eigen::Matrix<double, 9, N> FP;
  Rows Nt = J.T * P.template topRows<3>();
  Rows E = J.D * P.template topRows<3>();
  if constexpr (N == 15) {
    Nt.noalias() += J.C * P.template middleRows<3>(9);
    E.noalias() += J.V * P.template middleRows<3>(12);
  }
  FP.template topRows<3>() = Nt;
  FP.template middleRows<3>(3) =
      P.template middleRows<3>(3) + J.dt * P.template middleRows<3>(6) + J.h * E;
  FP.template bottomRows<3>() = P.template middleRows<3>(6) + E;
  // (F P) F^T on the delta's columns, the delta's rows, where the upper
  // triangle needs them (its calibration rows are F P's calibration
  // columns, transposed: P is symmetric). Column block t needs rows t only.
  Matrix9 FPFt;
  Matrix3 Ctt = FP.template topLeftCorner<3, 3>() * J.T.transpose();
  Eigen::Matrix<double, 9, 3> K = FP.template leftCols<3>() * J.D.transpose();
  if constexpr (N == 15) {
    Ctt.noalias() += FP.template block<3, 3>(0, 9) * J.C.transpose();
    K.noalias() += FP.template middleCols<3>(12) * J.V.transpose();
  }
  FPFt.topLeftCorner<3, 3>() = Ctt;
  FPFt.middleCols<3>(3) =
      FP.template middleCols<3>(3) + J.dt * FP.template middleCols<3>(6) + J.h * K;
  FPFt.rightCols<3>() = FP.template middleCols<3>(6) + K;
  // The delta block from its upper triangle (exactly symmetric); the
  // delta-calibration blocks are F P's calibration columns.
  for (int j = 0; j < 9; ++j) {
    for (int i = 0; i <= j; ++i) P(i, j) = P(j, i) = FPFt(i, j);
  }
  if constexpr (N == 15) {
    P.template topRightCorner<9, 6>() = FP.template rightCols<6>();
    P.template bottomLeftCorner<6, 9>() = FP.template rightCols<6>().transpose();
  }
}

// The sample's noise added to a propagated covariance P (anything with
// P(i, j)): Qa/dt through V (on dp, dv: V V^T = dt^2 I, R being a
// rotation) and Qg/dt through C (on theta), with Qint dt on dp; where
// `combined`, also the calibration's random walk.
template <typename Covariance>
void add_sample_noise(Covariance& P, const ImuNoise& noise, const StepJacobians& J, bool combined) {
  const double dt = J.dt;
  const double qa = noise.accel_cov / dt;
  const double qg = noise.gyro_cov / dt;
  const Matrix3 gyro_noise = qg * J.C * J.C.transpose();
  const double accel_vv = qa * dt * dt;  // qa V V^T = accel_vv I
  for (int j = 0; j < 3; ++j) {
    for (int i = 0; i < 3; ++i) P(i, j) += gyro_noise(i, j);
  }
  for (int i = 0; i < 3; ++i) {
    P(3 + i, 3 + i) += J.h * J.h * accel_vv + noise.integration_cov * dt;
    P(3 + i, 6 + i) += J.h * accel_vv;
    P(6 + i, 3 + i) += J.h * accel_vv;
    P(6 + i, 6 + i) += accel_vv;
  }
  if (!combined) return;
  for (int i = 0; i < 3; ++i) {
    P(9 + i, 9 + i) += noise.gyro_drift_rw_cov * dt;
    P(12 + i, 12 + i) += noise.accel_bias_rw_cov * dt;
  }
}

}  // namespace
}  // namespace cobsp::imu
