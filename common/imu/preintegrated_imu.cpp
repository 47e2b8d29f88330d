#include "imu/preintegrated_imu.hpp"

#include <cmath>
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

  // Covariance: P <- F P F^T + the sample's noise, Qa/dt through V (on dp,
  // dv: V V^T = dt^2 I, R being a rotation) and Qg/dt through C (on theta),
  // with Qint dt on dp; the combined one also the calibration random walk.
  const double qa = noise_.accel_cov / dt;
  const double qg = noise_.gyro_cov / dt;
  const Matrix3 gyro_noise = qg * J.C * J.C.transpose();
  const double accel_vv = qa * dt * dt;  // qa V V^T = accel_vv I
  auto add_sample_noise = [&](auto& P) {
    P.template block<3, 3>(0, 0) += gyro_noise;
    for (int i = 0; i < 3; ++i) {
      P(3 + i, 3 + i) += J.h * J.h * accel_vv + noise_.integration_cov * dt;
      P(3 + i, 6 + i) += J.h * accel_vv;
      P(6 + i, 3 + i) += J.h * accel_vv;
      P(6 + i, 6 + i) += accel_vv;
    }
  };
  if (has_delta_covariance()) {
    propagate(cov9_, J);
    add_sample_noise(cov9_);
  }
  if (has_combined_covariance()) {
    propagate(cov15_, J);
    add_sample_noise(cov15_);
    cov15_.block<3, 3>(9, 9) += noise_.gyro_drift_rw_cov * dt * Matrix3::Identity();
    cov15_.block<3, 3>(12, 12) += noise_.accel_bias_rw_cov * dt * Matrix3::Identity();
  }

  // Bias Jacobians: H <- A H - [C, 0; 0, h V; 0, V] (the corrected inputs
  // fall with the calibration), columns [drift, bias].
  {
    const Matrix9x6 H = H_bias_;
    const Eigen::Matrix<double, 3, 6> DH = J.D * H.topRows<3>();
    H_bias_.topRows<3>() = J.T * H.topRows<3>();
    H_bias_.middleRows<3>(3) = H.middleRows<3>(3) + dt * H.bottomRows<3>() + J.h * DH;
    H_bias_.bottomRows<3>() = H.bottomRows<3>() + DH;
    H_bias_.block<3, 3>(0, 0) -= J.C;
    H_bias_.block<3, 3>(3, 3) -= J.h * J.V;
    H_bias_.block<3, 3>(6, 3) -= J.V;
  }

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
