#include "imu/preintegrated_imu.hpp"

#include <cmath>
#include <string>

namespace cobsp::imu {

namespace so3 = geometry::so3;

Status ImuNoise::validate() const {
  for (const auto& [value, name] :
       {std::pair{accel_cov, "accel_cov"}, std::pair{gyro_cov, "gyro_cov"},
        std::pair{integration_cov, "integration_cov"},
        std::pair{accel_bias_rw_cov, "accel_bias_rw_cov"},
        std::pair{gyro_drift_rw_cov, "gyro_drift_rw_cov"}}) {
    if (!(std::isfinite(value) && value >= 0.0)) {
      return invalid_argument(std::string("ImuNoise.") + name +
                              " must be finite and >= 0, got " +
                              std::to_string(value));
    }
  }
  if (!gravity_W.allFinite()) {
    return invalid_argument("ImuNoise.gravity_W is not finite");
  }
  return Status::ok();
}

PreintegratedImu::PreintegratedImu(const ImuNoise& noise,
                                   const ImuCalibration& bias_hat)
    : noise_(noise), bias_hat_(bias_hat) {}

PreintegratedImu PreintegratedImu::from_measurement(
    const ImuNoise& noise, const ImuCalibration& bias_hat, double delta_t,
    const Vector9& delta, const Matrix9x6& bias_jacobian, const Matrix9& covariance,
    const Matrix15& combined_covariance) {
  PreintegratedImu p(noise, bias_hat);
  p.delta_t_ = delta_t;
  p.delta_ = delta;
  p.H_bias_ = bias_jacobian;
  p.cov9_ = covariance;
  p.cov15_ = combined_covariance;
  return p;
}

Matrix3 PreintegratedImu::delta_R() const { return so3::exp(theta()); }

Status PreintegratedImu::integrate(const Vector3& specific_force_B,
                                   const Vector3& angular_rate_B, double dt) {
  if (!(std::isfinite(dt) && dt > 0.0)) {
    return invalid_argument("IMU sample interval dt must be finite and > 0, got " +
                            std::to_string(dt));
  }
  if (!specific_force_B.allFinite() || !angular_rate_B.allFinite()) {
    return invalid_argument("IMU sample is not finite");
  }
  const Vector3 a = specific_force_B - bias_hat_.accel_bias;
  const Vector3 w = angular_rate_B - bias_hat_.gyro_drift;
  const Vector3 theta = delta_.head<3>();
  const Vector3 p = delta_.segment<3>(3);
  const Vector3 v = delta_.tail<3>();

  const Matrix3 R = so3::exp(theta);
  const Matrix3 Jr = so3::right_jacobian(theta);
  const Matrix3 Jr_inv = so3::right_jacobian_inverse(theta);
  const Vector3 w_tangent = Jr_inv * w;
  const Vector3 a_nav = R * a;
  const double dt22 = 0.5 * dt * dt;

  // Jacobians of the new delta w.r.t. the old one (A), the corrected
  // acceleration (B) and the corrected rate (C). A is I except for the
  // blocks below; B and C have the non-zero rows shown.
  //   A_tt = I + d(Jr^-1 w)/dtheta dt, A_pt = d(R a)/dtheta dt^2/2,
  //   A_pv = I dt, A_vt = d(R a)/dtheta dt
  //   B_p = R dt^2/2, B_v = R dt, C_t = Jr^-1 dt
  const Matrix3 dw_dtheta = -Jr_inv * so3::right_jacobian_times_derivative(theta, w_tangent);
  const Matrix3 da_dtheta = R * so3::hat(-a) * Jr;
  const Matrix3 A_tt = Matrix3::Identity() + dw_dtheta * dt;
  const Matrix3 A_pt = da_dtheta * dt22;
  const Matrix3 A_vt = da_dtheta * dt;
  const Matrix3 B_p = R * dt22;
  const Matrix3 B_v = R * dt;
  const Matrix3 C_t = Jr_inv * dt;

  // Covariance, 9x9: P <- A P A^T + B Qa/dt B^T + C Qg/dt C^T (+ Qint dt).
  // A is applied as a structured update instead of a dense product.
  auto apply_A = [&](auto& P, int cols) {
    // Row blocks of A P (P is 9 x cols, only the first 9 rows updated).
    const auto Pt = P.topRows(3).eval();
    const auto Pp = P.middleRows(3, 3).eval();
    const auto Pv = P.middleRows(6, 3).eval();
    P.topRows(3) = A_tt * Pt;
    P.middleRows(3, 3) = A_pt * Pt + Pp + dt * Pv;
    P.middleRows(6, 3) = A_vt * Pt + Pv;
    (void)cols;
  };
  {
    Matrix9 P = cov9_;
    apply_A(P, 9);
    Matrix9 Pt = P.transpose();
    apply_A(Pt, 9);
    cov9_ = Pt.transpose();
    const double qa = noise_.accel_cov / dt;
    const double qg = noise_.gyro_cov / dt;
    cov9_.block<3, 3>(0, 0) += qg * C_t * C_t.transpose();
    cov9_.block<3, 3>(3, 3) += qa * B_p * B_p.transpose() +
                              noise_.integration_cov * dt * Matrix3::Identity();
    cov9_.block<3, 3>(3, 6) += qa * B_p * B_v.transpose();
    cov9_.block<3, 3>(6, 3) += qa * B_v * B_p.transpose();
    cov9_.block<3, 3>(6, 6) += qa * B_v * B_v.transpose();
  }
  {
    // Combined 15x15 with F = [[A, F_db], [0, I]]: the delta rows couple to
    // the calibration columns by +C (drift) and +B (bias), as GTSAM's
    // CombinedImuFactor; plus the calibration random walk.
    Matrix15 F = Matrix15::Identity();
    F.block<3, 3>(0, 0) = A_tt;
    F.block<3, 3>(3, 0) = A_pt;
    F.block<3, 3>(3, 6) = dt * Matrix3::Identity();
    F.block<3, 3>(6, 0) = A_vt;
    F.block<3, 3>(0, 9) = C_t;
    F.block<3, 3>(3, 12) = B_p;
    F.block<3, 3>(6, 12) = B_v;
    cov15_ = (F * cov15_ * F.transpose()).eval();
    const double qa = noise_.accel_cov / dt;
    const double qg = noise_.gyro_cov / dt;
    cov15_.block<3, 3>(0, 0) += qg * C_t * C_t.transpose();
    cov15_.block<3, 3>(3, 3) += qa * B_p * B_p.transpose() +
                               noise_.integration_cov * dt * Matrix3::Identity();
    cov15_.block<3, 3>(3, 6) += qa * B_p * B_v.transpose();
    cov15_.block<3, 3>(6, 3) += qa * B_v * B_p.transpose();
    cov15_.block<3, 3>(6, 6) += qa * B_v * B_v.transpose();
    cov15_.block<3, 3>(9, 9) += noise_.gyro_drift_rw_cov * dt * Matrix3::Identity();
    cov15_.block<3, 3>(12, 12) += noise_.accel_bias_rw_cov * dt * Matrix3::Identity();
  }

  // Bias Jacobians: H <- A H - [C, B] (the corrected inputs fall with the
  // calibration), columns [drift, bias].
  {
    Matrix9x6 H = H_bias_;
    apply_A(H, 6);
    H.block<3, 3>(0, 0) -= C_t;
    H.block<3, 3>(3, 3) -= B_p;
    H.block<3, 3>(6, 3) -= B_v;
    H_bias_ = H;
  }

  delta_.head<3>() = theta + w_tangent * dt;
  delta_.segment<3>(3) = p + v * dt + a_nav * dt22;
  delta_.tail<3>() = v + a_nav * dt;
  delta_t_ += dt;
  return Status::ok();
}

Vector9 PreintegratedImu::corrected_delta(const ImuCalibration& bias) const {
  return delta_ + H_bias_ * (bias.vector() - bias_hat_.vector());
}

}  // namespace cobsp::imu
