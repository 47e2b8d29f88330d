#include "imu/preintegrated_imu.hpp"

#include <cmath>
#include <optional>
#include <string>
#include <utility>

namespace cobsp::imu {

namespace so3 = geometry::so3;

Status ImuNoise::validate() const {
  if (!(std::isfinite(integration_cov) && integration_cov >= 0.0)) {
    return invalid_argument("ImuNoise.integration_cov must be finite and >= 0, got " +
                            std::to_string(integration_cov));
  }
  // Zero white noise leaves the delta's covariance singular, a zero random
  // walk the combined one: their factors could not whiten.
  for (const auto& [value, name] :
       {std::pair{accel_cov, "accel_cov"}, std::pair{gyro_cov, "gyro_cov"},
        std::pair{accel_bias_rw_cov, "accel_bias_rw_cov"},
        std::pair{gyro_drift_rw_cov, "gyro_drift_rw_cov"}}) {
    if (!(std::isfinite(value) && value > 0.0)) {
      return invalid_argument(std::string("ImuNoise.") + name + " must be finite and > 0, got " +
                              std::to_string(value));
    }
  }
  if (!gravity_W.allFinite()) {
    return invalid_argument("ImuNoise.gravity_W is not finite");
  }
  return Status::ok();
}

PreintegratedImu::PreintegratedImu(const ImuNoise& noise, const ImuCalibration& bias_hat,
                                   Covariance covariance)
    : noise_(noise), bias_hat_(bias_hat), mode_(covariance) {}

const Matrix9& PreintegratedImu::covariance() const {
  COBSP_CHECK(has_delta_covariance(),
              std::string("delta covariance requested from a PreintegratedImu built with ") +
                  (mode_ == Covariance::kNone ? "Covariance::kNone" : "Covariance::kCombined"));
  return cov9_;
}

const Matrix15& PreintegratedImu::combined_covariance() const {
  COBSP_CHECK(has_combined_covariance(),
              std::string("combined covariance requested from a PreintegratedImu built with ") +
                  (mode_ == Covariance::kNone ? "Covariance::kNone" : "Covariance::kDelta"));
  return cov15_;
}

PreintegratedImu PreintegratedImu::from_measurement(const ImuNoise& noise,
                                                    const ImuCalibration& bias_hat, double delta_t,
                                                    const Vector9& delta,
                                                    const Matrix9x6& bias_jacobian,
                                                    const Matrix9& covariance,
                                                    const Matrix15& combined_covariance) {
  PreintegratedImu p(noise, bias_hat);
  p.delta_t_ = delta_t;
  p.delta_ = delta;
  p.H_bias_ = bias_jacobian;
  p.cov9_ = covariance;
  p.cov15_ = combined_covariance;
  return p;
}

PreintegratedImu PreintegratedImu::from_combined_measurement(const ImuNoise& noise,
                                                             const ImuCalibration& bias_hat,
                                                             double delta_t, const Vector9& delta,
                                                             const Matrix9x6& bias_jacobian,
                                                             const Matrix15& combined_covariance) {
  PreintegratedImu p(noise, bias_hat, Covariance::kCombined);
  p.delta_t_ = delta_t;
  p.delta_ = delta;
  p.H_bias_ = bias_jacobian;
  p.cov15_ = combined_covariance;
  return p;
}

Matrix3 PreintegratedImu::delta_R() const { return so3::exp(theta()); }

namespace {
// The calibration block of a combined covariance as its two variances
// (drift, bias) when it is exactly diag(drift I3, bias I3), both > 0. (At
// 0, the first sample's, the dense form's products of zeros have other
// signs of zero.)
std::optional<std::pair<double, double>> isotropic_calibration_covariance(
    const Eigen::Matrix<double, 6, 6>& P22) {
  const double drift = P22(0, 0), bias = P22(3, 3);
  if (!(drift > 0 && bias > 0)) return std::nullopt;
  for (int j = 0; j < 6; ++j) {
    for (int i = 0; i < 6; ++i) {
      if (P22(i, j) != (i != j ? 0.0 : i < 3 ? drift : bias)) return std::nullopt;
    }
  }
  return std::pair{drift, bias};
}
}  // namespace

Status PreintegratedImu::integrate(const Vector3& specific_force_B, const Vector3& angular_rate_B,
                                   double dt) {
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

  const so3::ExpAndJacobians ej = so3::exp_and_jacobians(theta);
  const Matrix3& R = ej.R;
  const Matrix3& Jr = ej.Jr;
  const Matrix3& Jr_inv = ej.Jr_inv;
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
  // P <- A P for a 9 x N matrix P (N fixed at compile time), by row blocks.
  auto apply_A = [&](auto& P) {
    const auto Pt = P.template topRows<3>().eval();
    P.template middleRows<3>(3) += A_pt * Pt + dt * P.template bottomRows<3>();
    P.template bottomRows<3>() += A_vt * Pt;
    P.template topRows<3>() = A_tt * Pt;
  };
  // P <- A P A^T + B Qa/dt B^T + C Qg/dt C^T + Qint dt on dp, for the 9x9
  // delta covariance and the delta block of the combined one.
  const double qa = noise_.accel_cov / dt;
  const double qg = noise_.gyro_cov / dt;
  auto propagate_delta_block = [&](Matrix9& P) {
    apply_A(P);
    Matrix9 Pt = P.transpose();
    apply_A(Pt);
    P = Pt.transpose();
    P.block<3, 3>(0, 0) += qg * C_t * C_t.transpose();
    P.block<3, 3>(3, 3) +=
        qa * B_p * B_p.transpose() + noise_.integration_cov * dt * Matrix3::Identity();
    P.block<3, 3>(3, 6) += qa * B_p * B_v.transpose();
    P.block<3, 3>(6, 3) += qa * B_v * B_p.transpose();
    P.block<3, 3>(6, 6) += qa * B_v * B_v.transpose();
  };
  if (has_delta_covariance()) propagate_delta_block(cov9_);
  if (has_combined_covariance()) {
    // Combined 15x15 with F = [[A, G], [0, I]]: the delta rows couple to
    // the calibration columns by +C (drift) and +B (bias), as GTSAM's
    // CombinedImuFactor; plus the calibration random walk. With
    // P = [[P11, P12], [P21, P22]]:
    //   P11 <- A P11 A^T + A P12 G^T + G P21 A^T + G P22 G^T
    //   P12 <- A P12 + G P22,   P22 unchanged (+ random walk).
    // G has C_t in rows 0..2 / cols 0..2 and B_p, B_v in rows 3..8 / cols 3..5.
    Matrix9 P11 = cov15_.topLeftCorner<9, 9>();
    Eigen::Matrix<double, 9, 6> P12 = cov15_.topRightCorner<9, 6>();
    const Eigen::Matrix<double, 6, 6> P22 = cov15_.bottomRightCorner<6, 6>();
    propagate_delta_block(P11);  // A P11 A^T + sample noise
    apply_A(P12);                // A P12
    // A P12 G^T: columns through G^T's blocks.
    Eigen::Matrix<double, 9, 9> AP12Gt;
    AP12Gt.leftCols<3>() = P12.leftCols<3>() * C_t.transpose();
    AP12Gt.middleCols<3>(3) = P12.rightCols<3>() * B_p.transpose();
    AP12Gt.rightCols<3>() = P12.rightCols<3>() * B_v.transpose();
    Matrix9 update = AP12Gt + AP12Gt.transpose();  // + G P22 G^T, below
    // G P22 (9x6) and G P22 G^T.
    if (const auto isotropic = isotropic_calibration_covariance(P22)) {
      // P22 = diag(drift I, bias I) (a pre-integration from its start:
      // zero plus the random walk): G P22 and G P22 G^T have only the
      // blocks below, each entry the same product as the dense form's (the
      // others add exact zeros there, so they are not added at all).
      const auto [drift_var, bias_var] = *isotropic;
      const Matrix3 CP = C_t * drift_var, BpP = B_p * bias_var, BvP = B_v * bias_var;
      update.block<3, 3>(0, 0) += CP * C_t.transpose();
      update.block<3, 3>(3, 3) += BpP * B_p.transpose();
      update.block<3, 3>(6, 3) += BvP * B_p.transpose();
      update.block<3, 3>(3, 6) += BpP * B_v.transpose();
      update.block<3, 3>(6, 6) += BvP * B_v.transpose();
      P12.block<3, 3>(0, 0) += CP;
      P12.block<3, 3>(3, 3) += BpP;
      P12.block<3, 3>(6, 3) += BvP;
    } else {
      Eigen::Matrix<double, 9, 6> GP22;
      GP22.topRows<3>() = C_t * P22.topRows<3>();
      GP22.middleRows<3>(3) = B_p * P22.bottomRows<3>();
      GP22.bottomRows<3>() = B_v * P22.bottomRows<3>();
      Eigen::Matrix<double, 9, 9> GP22Gt;
      GP22Gt.leftCols<3>() = GP22.leftCols<3>() * C_t.transpose();
      GP22Gt.middleCols<3>(3) = GP22.rightCols<3>() * B_p.transpose();
      GP22Gt.rightCols<3>() = GP22.rightCols<3>() * B_v.transpose();
      update += GP22Gt;
      P12 += GP22;
    }
    P11 += update;
    cov15_.topLeftCorner<9, 9>() = P11;
    cov15_.topRightCorner<9, 6>() = P12;
    cov15_.bottomLeftCorner<6, 9>() = P12.transpose();
    cov15_.block<3, 3>(9, 9) += noise_.gyro_drift_rw_cov * dt * Matrix3::Identity();
    cov15_.block<3, 3>(12, 12) += noise_.accel_bias_rw_cov * dt * Matrix3::Identity();
  }

  // Bias Jacobians: H <- A H - [C, B] (the corrected inputs fall with the
  // calibration), columns [drift, bias].
  apply_A(H_bias_);
  H_bias_.block<3, 3>(0, 0) -= C_t;
  H_bias_.block<3, 3>(3, 3) -= B_p;
  H_bias_.block<3, 3>(6, 3) -= B_v;

  delta_.head<3>() = theta + w_tangent * dt;
  delta_.segment<3>(3) = p + v * dt + a_nav * dt22;
  delta_.tail<3>() = v + a_nav * dt;
  delta_t_ += dt;
  return Status::ok();
}

geometry::NavState PreintegratedImu::predict(const geometry::NavState& x,
                                             const ImuCalibration& calibration) const {
  const Vector9 d = corrected_delta(calibration);
  const double T = delta_t_;
  const Vector3& g = noise_.gravity_W;
  return {x.R_WB * so3::exp(d.head<3>()),
          x.p_WB + x.v_WB * T + 0.5 * g * T * T + x.R_WB * d.segment<3>(3),
          x.v_WB + g * T + x.R_WB * d.tail<3>()};
}

Vector9 PreintegratedImu::corrected_delta(const ImuCalibration& bias) const {
  return delta_ + H_bias_ * (bias.vector() - bias_hat_.vector());
}

}  // namespace cobsp::imu
