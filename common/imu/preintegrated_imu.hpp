// IMU pre-integration between two keyframes (Lupton & Sukkarieh; Forster et
// al.), in the tangent-space form GTSAM uses, so that the results match
// ../shared/reference to 1e-9 (docs/estimation.md). For samples k with
// corrected a = f - b, w = omega - d (body frame of keyframe i):
//   theta_{k+1} = theta_k + Jr(theta_k)^-1 w dt,   R_k = Exp(theta_k)
//   p_{k+1}     = p_k + v_k dt + R_k a dt^2 / 2
//   v_{k+1}     = v_k + R_k a dt
// Delta layout (9): [theta, dp, dv]. Calibration layout (6): [gyro drift d,
// accel bias b]. The combined covariance (15) is [theta, dp, dv, d, b].
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "core/status.hpp"
#include "geometry/nav_state.hpp"

namespace cobsp::imu {

using geometry::ImuCalibration;
using geometry::Matrix3;
using geometry::Vector3;
using Matrix9 = Eigen::Matrix<double, 9, 9>;
using Matrix15 = Eigen::Matrix<double, 15, 15>;
using Matrix9x6 = Eigen::Matrix<double, 9, 6>;
using Vector9 = Eigen::Matrix<double, 9, 1>;

struct ImuNoise {
  // Continuous-time white-noise covariances (the squared densities).
  double accel_cov = 1e-6;       // (m/s^2)^2 / Hz
  double gyro_cov = 1e-8;        // (rad/s)^2 / Hz
  double integration_cov = 0.0;  // m^2 / s, on dp (discretisation error)
  // Calibration random walk, per second (feeds the combined covariance).
  double accel_bias_rw_cov = 1e-10;    // (m/s^2)^2 / s
  double gyro_drift_rw_cov = 1e-14;    // (rad/s)^2 / s
  Vector3 gravity_W{0.0, 0.0, -9.81};  // m/s^2
  Status validate() const;
};

class PreintegratedImu {
 public:
  // What covariance to propagate: the 9x9 of the delta (ImuFactor, with the
  // calibration's own between factor), also the 15x15 combined one
  // (CombinedImuFactor; ~1.5x the delta's alone per sample), the combined
  // one alone (the planner's future factors, which are all combined), or
  // none (the delta and its bias Jacobian only, the same numbers: what a
  // bound that treats the IMU as noiseless needs; no factor can whiten it).
  enum class Covariance : std::uint8_t { kDelta, kDeltaAndCombined, kCombined, kNone };

  // bias_hat: the calibration the samples are corrected with (the current
  // estimate at keyframe i).
  PreintegratedImu(const ImuNoise& noise, const ImuCalibration& bias_hat,
                   Covariance covariance = Covariance::kDeltaAndCombined);

  // A pre-integrated measurement computed elsewhere (another estimator's
  // MeasurementBatch, a reference file); not integrated further.
  static PreintegratedImu from_measurement(const ImuNoise& noise, const ImuCalibration& bias_hat,
                                           double delta_t, const Vector9& delta,
                                           const Matrix9x6& bias_jacobian,
                                           const Matrix9& covariance,
                                           const Matrix15& combined_covariance);

  // The same with the combined covariance alone (Covariance::kCombined):
  // what another estimator's MeasurementBatch carries.
  static PreintegratedImu from_combined_measurement(const ImuNoise& noise,
                                                    const ImuCalibration& bias_hat, double delta_t,
                                                    const Vector9& delta,
                                                    const Matrix9x6& bias_jacobian,
                                                    const Matrix15& combined_covariance);

  // One sample applied over [t, t + dt): specific force (m/s^2) and angular
  // rate (rad/s), measured, body frame. Refuses non-finite input or dt <= 0.
  Status integrate(const Vector3& specific_force_B, const Vector3& angular_rate_B, double dt);

  double delta_t() const { return delta_t_; }
  const Vector9& delta() const { return delta_; }  // [theta, dp, dv]
  Vector3 theta() const { return delta_.head<3>(); }
  Matrix3 delta_R() const;
  Vector3 delta_p() const { return delta_.segment<3>(3); }
  Vector3 delta_v() const { return delta_.tail<3>(); }
  const ImuCalibration& bias_hat() const { return bias_hat_; }
  // d delta / d [gyro drift, accel bias] (first-order bias correction).
  const Matrix9x6& bias_jacobian() const { return H_bias_; }
  // Covariance of the 9-delta (what GTSAM's ImuFactor uses); only with
  // Covariance::kDelta and kDeltaAndCombined.
  const Matrix9& covariance() const;
  // Covariance of [delta, calibration change] (GTSAM's CombinedImuFactor);
  // only with Covariance::kDeltaAndCombined and kCombined.
  const Matrix15& combined_covariance() const;
  bool has_combined_covariance() const {
    return mode_ == Covariance::kDeltaAndCombined || mode_ == Covariance::kCombined;
  }
  bool has_delta_covariance() const {
    return mode_ == Covariance::kDelta || mode_ == Covariance::kDeltaAndCombined;
  }
  const ImuNoise& noise() const { return noise_; }

  // The state at keyframe j predicted from the state at i and the
  // calibration (bias-corrected delta; GTSAM's predict).
  geometry::NavState predict(const geometry::NavState& x_i,
                             const ImuCalibration& calibration) const;

  // The delta corrected to first order for another calibration.
  Vector9 corrected_delta(const ImuCalibration& bias) const;

 private:
  ImuNoise noise_;
  ImuCalibration bias_hat_;
  Covariance mode_ = Covariance::kDeltaAndCombined;
  double delta_t_ = 0.0;
  Vector9 delta_ = Vector9::Zero();
  Matrix9x6 H_bias_ = Matrix9x6::Zero();
  Matrix9 cov9_ = Matrix9::Zero();
  Matrix15 cov15_ = Matrix15::Zero();
};

}  // namespace cobsp::imu
