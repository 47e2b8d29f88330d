#include "graph/factors.hpp"

#include <algorithm>

#include "geometry/se3.hpp"

namespace cobsp::graph {

namespace so3 = geometry::so3;
namespace se3 = geometry::se3;

namespace {
// Column offsets of the NavState tangent [dp, dv, dtheta].
constexpr int kP = 0, kV = 3, kTh = 6;

void resize(std::vector<Eigen::MatrixXd>* J, const std::vector<Key>& keys, int rows) {
  J->resize(keys.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    (*J)[i].setZero(rows, dim_of(keys[i].kind()));
  }
}
}  // namespace

namespace {
// d error / d xi for a right perturbation T Exp(xi) of the error's own
// argument: Jr_SE3(e)^-1, or the identity GTSAM uses (PoseJacobian).
se3::Matrix6 local_jacobian(const se3::Vector6& e, PoseJacobian jacobian) {
  return jacobian == PoseJacobian::kExact ? se3::Matrix6(se3::right_jacobian(e).inverse())
                                          : se3::Matrix6::Identity();
}
}  // namespace

PosePriorFactor::PosePriorFactor(Key x, const Matrix3& R_WB, const Vector3& p_WB, NoiseModel noise,
                                 PoseJacobian jacobian)
    : Factor({x}, std::move(noise)), R0_(R_WB), p0_(p_WB), jacobian_(jacobian) {}

Eigen::VectorXd PosePriorFactor::evaluate_error(const Values& v,
                                                std::vector<Eigen::MatrixXd>* J) const {
  const NavState& x = v.get<NavState>(keys()[0]);
  const Matrix3 dR = R0_.transpose() * x.R_WB;
  const Vector3 dt = R0_.transpose() * (x.p_WB - p0_);
  const se3::Vector6 e = se3::log(dR, dt);
  if (J) {
    resize(J, keys(), 6);
    // T Exp(xi) with xi = [dtheta, R^T dp]: de/dxi = Jr_SE3(e)^-1.
    const se3::Matrix6 Jinv = local_jacobian(e, jacobian_);
    (*J)[0].block<6, 3>(0, kTh) = Jinv.leftCols<3>();
    (*J)[0].block<6, 3>(0, kP) = Jinv.rightCols<3>() * x.R_WB.transpose();
  }
  return e;
}

VelocityPriorFactor::VelocityPriorFactor(Key x, const Vector3& v_WB, NoiseModel noise)
    : Factor({x}, std::move(noise)), v0_(v_WB) {}

Eigen::VectorXd VelocityPriorFactor::evaluate_error(const Values& v,
                                                    std::vector<Eigen::MatrixXd>* J) const {
  if (J) {
    resize(J, keys(), 3);
    (*J)[0].block<3, 3>(0, kV).setIdentity();
  }
  return v.get<NavState>(keys()[0]).v_WB - v0_;
}

CalibrationPriorFactor::CalibrationPriorFactor(Key c, const ImuCalibration& c0, NoiseModel noise)
    : Factor({c}, std::move(noise)), c0_(c0) {}

Eigen::VectorXd CalibrationPriorFactor::evaluate_error(const Values& v,
                                                       std::vector<Eigen::MatrixXd>* J) const {
  if (J) {
    resize(J, keys(), 6);
    (*J)[0].setIdentity();
  }
  return v.get<ImuCalibration>(keys()[0]).vector() - c0_.vector();
}

LandmarkPriorFactor::LandmarkPriorFactor(Key l, const Vector3& p_W, NoiseModel noise)
    : Factor({l}, std::move(noise)), l0_(p_W) {}

Eigen::VectorXd LandmarkPriorFactor::evaluate_error(const Values& v,
                                                    std::vector<Eigen::MatrixXd>* J) const {
  if (J) {
    resize(J, keys(), 3);
    (*J)[0].setIdentity();
  }
  return v.get<Point3>(keys()[0]).p_W - l0_;
}

DetachedLandmarkFactor::DetachedLandmarkFactor(Key x, Key l, const Vector3& p_W, NoiseModel noise)
    : Factor({x, l}, std::move(noise)), l0_(p_W) {}

Eigen::VectorXd DetachedLandmarkFactor::evaluate_error(const Values& v,
                                                       std::vector<Eigen::MatrixXd>* J) const {
  if (J) {
    resize(J, keys(), 3);  // zero on the state
    (*J)[1].setIdentity();
  }
  return v.get<Point3>(keys()[1]).p_W - l0_;
}

CalibrationBetweenFactor::CalibrationBetweenFactor(Key c_i, Key c_j, NoiseModel noise)
    : Factor({c_i, c_j}, std::move(noise)) {}

Eigen::VectorXd CalibrationBetweenFactor::evaluate_error(const Values& v,
                                                         std::vector<Eigen::MatrixXd>* J) const {
  if (J) {
    resize(J, keys(), 6);
    (*J)[0] = -Eigen::MatrixXd::Identity(6, 6);
    (*J)[1].setIdentity();
  }
  return v.get<ImuCalibration>(keys()[1]).vector() - v.get<ImuCalibration>(keys()[0]).vector();
}

namespace {
// The noise of a pre-integration's factor on `keys`, or why it has none.
Result<NoiseModel> imu_noise(const Eigen::MatrixXd& cov, const std::vector<Key>& keys,
                             const imu::PreintegratedImu& pim) {
  auto n = NoiseModel::from_covariance(cov);
  if (n) return n;
  std::string on;
  for (const Key& k : keys) on += (on.empty() ? "" : ", ") + k.str();
  return n.status().with_context("IMU factor on " + on + " (pre-integrated over " +
                                 std::to_string(pim.delta_t()) + " s)");
}
}  // namespace

Result<std::shared_ptr<const ImuFactor>> ImuFactor::create(Key x_i, Key x_j, Key c_i,
                                                           const imu::PreintegratedImu& pim) {
  if (!pim.has_delta_covariance()) {
    return invalid_argument("IMU factor on " + x_i.str() + ", " + x_j.str() +
                            ": the pre-integration has no delta covariance");
  }
  std::vector<Key> keys = {x_i, x_j, c_i};
  auto noise = imu_noise(pim.covariance(), keys, pim);
  if (!noise) return noise.status();
  return std::shared_ptr<const ImuFactor>(new ImuFactor(std::move(keys), std::move(*noise), pim));
}

ImuFactor::ImuFactor(std::vector<Key> keys, NoiseModel noise, const imu::PreintegratedImu& pim)
    : Factor(std::move(keys), std::move(noise)), pim_(pim) {}

Eigen::Matrix<double, 9, 1> ImuFactor::navigation_error(const NavState& xi, const NavState& xj,
                                                        const ImuCalibration& ci,
                                                        Eigen::MatrixXd* J_xi,
                                                        Eigen::MatrixXd* J_xj,
                                                        Eigen::MatrixXd* J_ci) const {
  return imu_navigation_error(pim_, xi, xj, ci, J_xi, J_xj, J_ci);
}

namespace {
// The residual alone, and the rotation pieces its Jacobians reuse.
struct ImuResidual {
  Eigen::Matrix<double, 9, 1> e;
  Vector3 theta_c, dp_c, dv_c;
  Matrix3 Exp_c, RjT;
};
ImuResidual imu_residual(const imu::PreintegratedImu& pim, const NavState& xi, const NavState& xj,
                         const ImuCalibration& ci) {
  ImuResidual r;
  const imu::Vector9 d = pim.corrected_delta(ci);
  r.theta_c = d.head<3>();
  r.dp_c = d.segment<3>(3);
  r.dv_c = d.tail<3>();
  const double T = pim.delta_t();
  const Vector3& g = pim.noise().gravity_W;
  r.Exp_c = so3::exp(r.theta_c);
  r.RjT = xj.R_WB.transpose();
  const Vector3 e_R = so3::log(r.RjT * xi.R_WB * r.Exp_c);
  const Vector3 p_hat = xi.p_WB + xi.v_WB * T + 0.5 * g * T * T + xi.R_WB * r.dp_c;
  const Vector3 v_hat = xi.v_WB + g * T + xi.R_WB * r.dv_c;
  r.e << e_R, r.RjT * (p_hat - xj.p_WB), r.RjT * (v_hat - xj.v_WB);
  return r;
}
}  // namespace

ImuLinearization imu_navigation_linearize(const imu::PreintegratedImu& pim, const NavState& xi,
                                          const NavState& xj, const ImuCalibration& ci) {
  const ImuResidual r = imu_residual(pim, xi, xj, ci);
  const Vector3 e_R = r.e.head<3>(), e_p = r.e.segment<3>(3), e_v = r.e.tail<3>();
  const double T = pim.delta_t();
  const Matrix3& RjT = r.RjT;
  const Matrix3 Jr_inv_e = so3::right_jacobian_inverse(e_R);
  ImuLinearization out;
  out.error = r.e;
  out.J_xi.setZero();
  out.J_xi.block<3, 3>(0, kTh) = Jr_inv_e * r.Exp_c.transpose();
  out.J_xi.block<3, 3>(3, kP) = RjT;
  out.J_xi.block<3, 3>(3, kV) = RjT * T;
  out.J_xi.block<3, 3>(3, kTh) = -RjT * xi.R_WB * so3::hat(r.dp_c);
  out.J_xi.block<3, 3>(6, kV) = RjT;
  out.J_xi.block<3, 3>(6, kTh) = -RjT * xi.R_WB * so3::hat(r.dv_c);
  out.J_xj.setZero();
  out.J_xj.block<3, 3>(0, kTh) = -Jr_inv_e * so3::exp(e_R).transpose();
  out.J_xj.block<3, 3>(3, kP) = -RjT;
  out.J_xj.block<3, 3>(3, kTh) = so3::hat(e_p);
  out.J_xj.block<3, 3>(6, kV) = -RjT;
  out.J_xj.block<3, 3>(6, kTh) = so3::hat(e_v);
  const imu::Matrix9x6& H = pim.bias_jacobian();
  const Matrix3 RjT_Ri = RjT * xi.R_WB;
  out.J_ci.topRows<3>() = Jr_inv_e * so3::right_jacobian(r.theta_c) * H.topRows<3>();
  out.J_ci.middleRows<3>(3) = RjT_Ri * H.middleRows<3>(3);
  out.J_ci.bottomRows<3>() = RjT_Ri * H.bottomRows<3>();
  return out;
}

Eigen::Matrix<double, 9, 1> imu_navigation_error(const imu::PreintegratedImu& pim,
                                                 const NavState& xi, const NavState& xj,
                                                 const ImuCalibration& ci, Eigen::MatrixXd* J_xi,
                                                 Eigen::MatrixXd* J_xj, Eigen::MatrixXd* J_ci) {
  if (!J_xi && !J_xj && !J_ci) return imu_residual(pim, xi, xj, ci).e;
  const ImuLinearization lin = imu_navigation_linearize(pim, xi, xj, ci);
  if (J_xi) *J_xi = lin.J_xi;
  if (J_xj) *J_xj = lin.J_xj;
  if (J_ci) *J_ci = lin.J_ci;
  return lin.error;
}

Eigen::VectorXd ImuFactor::evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const {
  const auto& xi = v.get<NavState>(keys()[0]);
  const auto& xj = v.get<NavState>(keys()[1]);
  const auto& ci = v.get<ImuCalibration>(keys()[2]);
  if (!J) return navigation_error(xi, xj, ci, nullptr, nullptr, nullptr);
  J->resize(3);
  return navigation_error(xi, xj, ci, &(*J)[0], &(*J)[1], &(*J)[2]);
}

Result<std::shared_ptr<const CombinedImuFactor>> CombinedImuFactor::create(
    Key x_i, Key x_j, Key c_i, Key c_j, const imu::PreintegratedImu& pim) {
  if (!pim.has_combined_covariance()) {
    return invalid_argument("IMU factor on " + x_i.str() + ", " + x_j.str() +
                            ": the pre-integration has no combined covariance");
  }
  std::vector<Key> keys = {x_i, x_j, c_i, c_j};
  auto noise = imu_noise(pim.combined_covariance(), keys, pim);
  if (!noise) return noise.status();
  return std::shared_ptr<const CombinedImuFactor>(
      new CombinedImuFactor(std::move(keys), std::move(*noise), pim));
}

CombinedImuFactor::Linearization CombinedImuFactor::linearize(const NavState& xi,
                                                              const NavState& xj,
                                                              const ImuCalibration& ci,
                                                              const ImuCalibration& cj) const {
  const ImuLinearization nav = imu_navigation_linearize(pim_, xi, xj, ci);
  Linearization out;
  out.error << nav.error, ci.vector() - cj.vector();
  out.J.setZero();
  out.J.block<9, 9>(0, 0) = nav.J_xi;
  out.J.block<9, 9>(0, 9) = nav.J_xj;
  out.J.block<9, 6>(0, 18) = nav.J_ci;
  out.J.block<6, 6>(9, 18).setIdentity();
  out.J.block<6, 6>(9, 24) = -Eigen::Matrix<double, 6, 6>::Identity();
  return out;
}

Eigen::VectorXd CombinedImuFactor::evaluate_error(const Values& v,
                                                  std::vector<Eigen::MatrixXd>* J) const {
  const auto& xi = v.get<NavState>(keys()[0]);
  const auto& xj = v.get<NavState>(keys()[1]);
  const auto& ci = v.get<ImuCalibration>(keys()[2]);
  const auto& cj = v.get<ImuCalibration>(keys()[3]);
  Eigen::VectorXd e(15);
  if (!J) {
    e << navigation_error(xi, xj, ci, nullptr, nullptr, nullptr), ci.vector() - cj.vector();
    return e;
  }
  const Linearization lin = linearize(xi, xj, ci, cj);
  J->resize(4);
  (*J)[0] = lin.J.middleCols<9>(0);
  (*J)[1] = lin.J.middleCols<9>(9);
  (*J)[2] = lin.J.middleCols<6>(18);
  (*J)[3] = lin.J.middleCols<6>(24);
  return lin.error;
}

ProjectionFactor::ProjectionFactor(Key x, Key l, const Eigen::Vector2d& uv,
                                   const PinholeCamera& camera, NoiseModel noise)
    : Factor({x, l}, std::move(noise)), uv_(uv), camera_(camera) {}

namespace {
Eigen::Vector2d behind_camera_error_of(const PinholeCamera& camera) {
  return {2.0 * std::max(camera.fx, camera.cx), 2.0 * std::max(camera.fx, camera.cy)};
}
}  // namespace

Eigen::Vector2d ProjectionFactor::behind_camera_error() const {
  return behind_camera_error_of(camera_);
}

ProjectionFactor::Linearization ProjectionFactor::linearize(const PinholeCamera& camera,
                                                            const Eigen::Vector2d& uv,
                                                            const NavState& x, const Vector3& p_W,
                                                            bool jacobians) {
  Linearization out;
  out.J_x.setZero();
  out.J_l.setZero();
  const Vector3 P_B = x.R_WB.transpose() * (p_W - x.p_WB);
  const Vector3 P_C = camera.R_BC.transpose() * (P_B - camera.p_BC);
  if (!(P_C.z() > 0.0)) {
    out.error = behind_camera_error_of(camera);
    return out;
  }
  const double iz = 1.0 / P_C.z();
  const Eigen::Vector2d projected(camera.fx * P_C.x() * iz + camera.cx,
                                  camera.fy * P_C.y() * iz + camera.cy);
  out.error = projected - uv;
  if (!jacobians) return out;
  Eigen::Matrix<double, 2, 3> D;                             // d uv / d P_C
  D << camera.fx * iz, 0.0, -camera.fx * P_C.x() * iz * iz,  //
      0.0, camera.fy * iz, -camera.fy * P_C.y() * iz * iz;
  const Eigen::Matrix<double, 2, 3> D_B = D * camera.R_BC.transpose();
  const Matrix3 RT = x.R_WB.transpose();
  out.J_x.block<2, 3>(0, kP) = -D_B * RT;
  out.J_x.block<2, 3>(0, kTh) = D_B * so3::hat(P_B);
  out.J_l = D_B * RT;
  return out;
}

Eigen::VectorXd ProjectionFactor::evaluate_error(const Values& v,
                                                 std::vector<Eigen::MatrixXd>* J) const {
  const Linearization lin = linearize(camera_, uv_, v.get<NavState>(keys()[0]),
                                      v.get<Point3>(keys()[1]).p_W, J != nullptr);
  if (J) {
    resize(J, keys(), 2);
    (*J)[0] = lin.J_x;
    (*J)[1] = lin.J_l;
  }
  return lin.error;
}

RelativePoseFactor::RelativePoseFactor(Key x_a, Key x_b, const Vector3& p_AB, const Matrix3& R_AB,
                                       NoiseModel noise, PoseJacobian jacobian)
    : Factor({x_a, x_b}, std::move(noise)), p_AB_(p_AB), R_AB_(R_AB), jacobian_(jacobian) {}

Eigen::VectorXd RelativePoseFactor::evaluate_error(const Values& v,
                                                   std::vector<Eigen::MatrixXd>* J) const {
  const auto& a = v.get<NavState>(keys()[0]);
  const auto& b = v.get<NavState>(keys()[1]);
  // T_A^-1 T_B = (R_ab, t_ab); E = T_AB^-1 (R_ab, t_ab).
  const Matrix3 R_ab = a.R_WB.transpose() * b.R_WB;
  const Vector3 t_ab = a.R_WB.transpose() * (b.p_WB - a.p_WB);
  const Matrix3 R_e = R_AB_.transpose() * R_ab;
  const Vector3 t_e = R_AB_.transpose() * (t_ab - p_AB_);
  const se3::Vector6 e = se3::log(R_e, t_e);
  if (J) {
    resize(J, keys(), 6);
    const se3::Matrix6 Jinv = local_jacobian(e, jacobian_);
    // A's right perturbation enters as Exp(-Ad(T_BA) xi_A), T_BA = (R_ab, t_ab)^-1:
    // Ad(R, t) = [[R, 0], [hat(t) R, R]] in [omega, nu] order.
    const Matrix3 R_ba = R_ab.transpose();
    const Vector3 t_ba = -R_ba * t_ab;
    se3::Matrix6 Ad = se3::Matrix6::Zero();
    Ad.block<3, 3>(0, 0) = R_ba;
    Ad.block<3, 3>(3, 3) = R_ba;
    Ad.block<3, 3>(3, 0) = so3::hat(t_ba) * R_ba;
    const se3::Matrix6 Ja = -Jinv * Ad;
    // Our tangent: omega = dtheta, nu = R^T dp_W.
    (*J)[0].block<6, 3>(0, kTh) = Ja.leftCols<3>();
    (*J)[0].block<6, 3>(0, kP) = Ja.rightCols<3>() * a.R_WB.transpose();
    (*J)[1].block<6, 3>(0, kTh) = Jinv.leftCols<3>();
    (*J)[1].block<6, 3>(0, kP) = Jinv.rightCols<3>() * b.R_WB.transpose();
  }
  return e;
}

}  // namespace cobsp::graph
