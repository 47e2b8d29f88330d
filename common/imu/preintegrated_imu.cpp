#include "imu/preintegrated_imu.hpp"

#include <cmath>
#include <string>
#include <utility>

#include "imu/preintegration_step.hpp"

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

Status PreintegratedImu::integrate(const Vector3& specific_force_B, const Vector3& angular_rate_B,
                                   double dt) {
  if (!(std::isfinite(dt) && dt > 0.0)) {
    return invalid_argument("IMU sample interval dt must be finite and > 0, got " +
                            std::to_string(dt));
  }
  if (!specific_force_B.allFinite() || !angular_rate_B.allFinite()) {
    return invalid_argument("IMU sample is not finite");
  }
  // The Jacobians come from the delta before the sample; the covariance
  // needs nothing else (imu/preintegration_step.hpp).
  const StepJacobians J =
      advance(bias_hat_, specific_force_B, angular_rate_B, dt, delta_, H_bias_, delta_t_);
  if (has_delta_covariance()) {
    propagate(cov9_, J);
    add_sample_noise(cov9_, noise_, J, false);
  }
  if (has_combined_covariance()) {
    propagate(cov15_, J);
    add_sample_noise(cov15_, noise_, J, true);
  }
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
