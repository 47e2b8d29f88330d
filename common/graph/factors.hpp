// The factors of a cobsp belief. Each documents its error; Jacobians are
// analytic and checked against central differences in
// tests/graph/factors_test.cpp. Tangent layouts: geometry/nav_state.hpp.
#pragma once

#include <memory>

#include "graph/factor.hpp"
#include "imu/preintegrated_imu.hpp"

namespace cobsp::graph {

using geometry::Matrix3;
using geometry::Vector3;

// The Jacobian of the SE(3) errors below. kExact: the derivative of the
// error (cobsp's estimator). kGtsamShortcut: what GTSAM (4.3a0) linearises
// instead, for comparisons with its results only: PriorFactor<Pose3> sets
// H = I, and BetweenFactor<Pose3> drops the Jacobian of Local (Jr^-1 of the
// error), both in GTSAM's tangent [omega, nu_body]. They are exact only at
// a zero error.
enum class PoseJacobian : std::uint8_t { kExact, kGtsamShortcut };

// Pose prior as GTSAM's PriorFactor<Pose3> (full SE(3) Expmap): error =
// Log_SE3(T0^-1 T), [omega, nu] with nu in the body frame.
class PosePriorFactor final : public Factor {
 public:
  PosePriorFactor(Key x, const Matrix3& R_WB, const Vector3& p_WB, NoiseModel noise,
                  PoseJacobian jacobian = PoseJacobian::kExact);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;

 private:
  Matrix3 R0_;
  Vector3 p0_;
  PoseJacobian jacobian_;
};

// Velocity prior: error = v - v0 (world frame).
class VelocityPriorFactor final : public Factor {
 public:
  VelocityPriorFactor(Key x, const Vector3& v_WB, NoiseModel noise);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;

 private:
  Vector3 v0_;
};

// Calibration prior: error = c - c0, [drift, bias].
class CalibrationPriorFactor final : public Factor {
 public:
  CalibrationPriorFactor(Key c, const ImuCalibration& c0, NoiseModel noise);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;

 private:
  ImuCalibration c0_;
};

// Landmark prior (a priori known regions): error = l - l0.
class LandmarkPriorFactor final : public Factor {
 public:
  LandmarkPriorFactor(Key l, const Vector3& p_W, NoiseModel noise);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;
  const Vector3& prior() const { return l0_; }

 private:
  Vector3 l0_;
};

// What a retired observation leaves in the graph (estimation/
// team_estimator.hpp): a prior on the landmark alone, error = l - p_W. It
// keeps the state key of the projection it replaces, with a zero Jacobian,
// so that the incremental smoother's structure is unchanged.
class DetachedLandmarkFactor final : public Factor {
 public:
  DetachedLandmarkFactor(Key x, Key l, const Vector3& p_W, NoiseModel noise);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;

 private:
  Vector3 l0_;
};

// Calibration random constant (thesis 3.13-3.14): c_j = c_i + e,
// e ~ N(0, Sigma_e); error = c_j - c_i.
class CalibrationBetweenFactor final : public Factor {
 public:
  CalibrationBetweenFactor(Key c_i, Key c_j, NoiseModel noise);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;
};

// Pre-integrated IMU between keyframes i and j. With the bias-corrected
// delta [theta_c, dp_c, dv_c] = delta + H (c_i - c_hat) and T = delta_t:
//   e_R = Log(R_j^T R_i Exp(theta_c))
//   e_p = R_j^T (p_i + v_i T + g T^2/2 + R_i dp_c - p_j)
//   e_v = R_j^T (v_i + g T + R_i dv_c - v_j)
// Keys (x_i, x_j, c_i), noise: the 9x9 pre-integration covariance.
// Made by create(), which refuses a covariance that cannot weigh a factor
// (not finite, not positive definite: e.g. no samples integrated, or a
// pre-integration from the wire), naming the keys.
// The IMU factors' 9-residual [e_R, e_p, e_v] of x_j against x_i and c_i
// pre-integrated (`pim`, any covariance mode: the residual needs none), and
// its Jacobians w.r.t. x_i, x_j, c_i where asked for (unwhitened). What
// ImuFactor evaluates, and what a bound that treats the IMU as noiseless
// (the residual held at zero) propagates states with.
Eigen::Matrix<double, 9, 1> imu_navigation_error(const imu::PreintegratedImu& pim,
                                                 const NavState& xi, const NavState& xj,
                                                 const ImuCalibration& ci, Eigen::MatrixXd* J_xi,
                                                 Eigen::MatrixXd* J_xj, Eigen::MatrixXd* J_ci);
// The same residual with all three Jacobians, in fixed size (no heap): what
// imu_navigation_error computes, for the planner's loops over thousands.
struct ImuLinearization {
  Eigen::Matrix<double, 9, 1> error;
  Eigen::Matrix<double, 9, 9> J_xi, J_xj;
  Eigen::Matrix<double, 9, 6> J_ci;
};
ImuLinearization imu_navigation_linearize(const imu::PreintegratedImu& pim, const NavState& xi,
                                          const NavState& xj, const ImuCalibration& ci);

class ImuFactor : public Factor {
 public:
  static Result<std::shared_ptr<const ImuFactor>> create(Key x_i, Key x_j, Key c_i,
                                                         const imu::PreintegratedImu& pim);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;
  const imu::PreintegratedImu& preintegrated() const { return pim_; }

 protected:
  ImuFactor(std::vector<Key> keys, NoiseModel noise, const imu::PreintegratedImu& pim);
  // The 9-residual and its Jacobians w.r.t. x_i, x_j, c_i.
  Eigen::Matrix<double, 9, 1> navigation_error(const NavState& xi, const NavState& xj,
                                               const ImuCalibration& ci, Eigen::MatrixXd* J_xi,
                                               Eigen::MatrixXd* J_xj, Eigen::MatrixXd* J_ci) const;
  imu::PreintegratedImu pim_;
};

// ImuFactor plus the calibration change, as GTSAM's CombinedImuFactor:
// keys (x_i, x_j, c_i, c_j), error [e_R, e_p, e_v, c_i - c_j], noise: the
// 15x15 combined covariance (calibration random walk included).
class CombinedImuFactor final : public ImuFactor {
 public:
  // As ImuFactor::create, on the combined covariance.
  static Result<std::shared_ptr<const CombinedImuFactor>> create(Key x_i, Key x_j, Key c_i, Key c_j,
                                                                 const imu::PreintegratedImu& pim);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;
  // Its error and Jacobian (unwhitened) at states and calibrations given
  // directly, in fixed size: J's columns in key order [x_i, x_j, c_i, c_j]
  // (9, 9, 6, 6), as evaluate_error's blocks side by side. For the
  // planner's summaries and bounds (thousands each) without Values or heap.
  struct Linearization {
    Eigen::Matrix<double, 15, 1> error;
    Eigen::Matrix<double, 15, 30> J;
  };
  Linearization linearize(const NavState& xi, const NavState& xj, const ImuCalibration& ci,
                          const ImuCalibration& cj) const;

 private:
  using ImuFactor::ImuFactor;
};

struct PinholeCamera {
  double fx = 400, fy = 400, cx = 320, cy = 240;  // pixels
  Matrix3 R_BC = Matrix3::Identity();             // camera to body
  Vector3 p_BC = Vector3::Zero();                 // m

  // A world point in the camera frame of a body at (R_WB, p_WB).
  Vector3 point_in_camera(const Matrix3& R_WB, const Vector3& p_WB, const Vector3& p_W) const {
    return R_BC.transpose() * (R_WB.transpose() * (p_W - p_WB) - p_BC);
  }
  // Its pixel (meaningful for p_C.z() > 0).
  Eigen::Vector2d pixel(const Vector3& p_C) const {
    return {fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy};
  }
};

// Projection of landmark l into the camera of x: with P_C = R_BC^T
// (R_WB^T (l - p_WB) - p_BC), error = [fx X/Z + cx, fy Y/Z + cy] - uv.
// A point at or behind the camera (Z <= 0) has no projection; it gets the
// constant error behind_camera_error() with zero Jacobians, as GTSAM's
// GenericProjectionFactor without cheirality exceptions (2 fx on both
// axes), here at least twice the principal point on each axis. That is
// larger than the error of any point in front that projects into the image
// (|u - u_meas| < 2 cx, |v - v_meas| < 2 cy), so a step that throws a
// landmark behind a camera raises the cost and damped or trust-region
// steps refuse it; a zero error there would lower the cost instead.
class ProjectionFactor final : public Factor {
 public:
  ProjectionFactor(Key x, Key l, const Eigen::Vector2d& uv, const PinholeCamera& camera,
                   NoiseModel noise);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;
  const PinholeCamera& camera() const { return camera_; }
  const Eigen::Vector2d& measured() const { return uv_; }
  Eigen::Vector2d behind_camera_error() const;
  // What evaluate_error computes (unwhitened), at a state and point given
  // directly and in fixed-size blocks: the loops that linearise thousands
  // of projections (the planner's bounds) without Values or heap memory.
  // J_x on the state's tangent [dp, dv, dtheta] (zero on dv), J_l on the
  // point; both zero behind the camera (and without `jacobians`).
  struct Linearization {
    Eigen::Vector2d error;
    Eigen::Matrix<double, 2, 9> J_x;
    Eigen::Matrix<double, 2, 3> J_l;
  };
  static Linearization linearize(const PinholeCamera& camera, const Eigen::Vector2d& uv,
                                 const NavState& x, const Vector3& p_W, bool jacobians = true);
  Linearization linearize(const NavState& x, const Vector3& p_W) const {
    return linearize(camera_, uv_, x, p_W);
  }

 private:
  Eigen::Vector2d uv_;
  PinholeCamera camera_;
};

// Relative pose of robot B's state seen from robot A's (thesis 4.22), as
// GTSAM's BetweenFactor<Pose3>: with the measured T_AB,
// error = Log_SE3(T_AB^-1 T_A^-1 T_B), [omega, nu] in B's body frame.
class RelativePoseFactor final : public Factor {
 public:
  RelativePoseFactor(Key x_a, Key x_b, const Vector3& p_AB, const Matrix3& R_AB, NoiseModel noise,
                     PoseJacobian jacobian = PoseJacobian::kExact);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;

 private:
  Vector3 p_AB_;
  Matrix3 R_AB_;
  PoseJacobian jacobian_;
};

}  // namespace cobsp::graph
