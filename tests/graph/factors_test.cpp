// Every factor's Jacobians against central differences (the shared
// checker), at generic, non-trivial linearisation points.
#include "graph/factors.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "factor_testing.hpp"
#include "geometry/se3.hpp"
#include "graph/sqrt_elimination.hpp"

namespace cobsp::graph {
namespace {

using geometry::so3::exp;
using testing::factor_jacobians_match;

NavState nav(double s) {
  return {exp(Vector3(0.1 * s, -0.3, 0.7 + s)), Vector3(10 * s, -4, 100 + s),
          Vector3(15, 1.5 * s, -0.2)};
}

Values values_for(const std::vector<Key>& keys) {
  Values v;
  double s = 0.3;
  for (Key k : keys) {
    switch (k.kind()) {
      case VariableKind::kNavState:
        v.insert_or_assign(k, nav(s));
        break;
      case VariableKind::kCalibration:
        v.insert_or_assign(
            k, ImuCalibration{Vector3(2e-3 * s, -1e-3, 3e-3), Vector3(0.1, -0.2 * s, 0.05)});
        break;
      case VariableKind::kLandmark:
        v.insert_or_assign(k, Point3{Vector3(12 * s, -8, 1)});
        break;
    }
    s += 0.45;
  }
  return v;
}

imu::PreintegratedImu tumbling_preintegration() {
  imu::PreintegratedImu pim(imu::ImuNoise{},
                            ImuCalibration{Vector3(1e-3, -2e-3, 5e-4), Vector3(0.05, -0.03, 0.08)});
  for (int k = 0; k < 100; ++k) {
    const double t = 0.01 * k;
    (void)pim.integrate(Vector3(0.3 * std::cos(3 * t), -0.4 * std::sin(2 * t), 9.81),
                        Vector3(0.8 * std::sin(3 * t), 0.5 * std::cos(2 * t), 0.3 + 0.2 * t), 0.01);
  }
  return pim;
}

const Key x0 = Key::nav_state(1, 0), x1 = Key::nav_state(1, 1);
const Key c0 = Key::calibration(1, 0), c1 = Key::calibration(1, 1);
const Key l0 = Key::landmark(7), xb = Key::nav_state(2, 3);

TEST(Factors, PosePrior) {
  const PosePriorFactor f(x0, exp(Vector3(0.12, -0.25, 0.6)), Vector3(4, -3, 99),
                          NoiseModel::isotropic(6, 0.1));
  EXPECT_TRUE(factor_jacobians_match(f, values_for(f.keys()), 1e-9, 1e-5));
}

TEST(Factors, PosePriorErrorIsTheSe3LogOfTheRelativePose) {
  const Matrix3 R0 = exp(Vector3(0.1, 0.2, -0.3));
  const Vector3 p0(1, 2, 3);
  const PosePriorFactor f(x0, R0, p0, NoiseModel::isotropic(6, 1.0));
  geometry::se3::Vector6 xi;
  xi << 0.05, -0.02, 0.3, 1.0, -2.0, 0.5;
  Matrix3 dR;
  Vector3 dt;
  geometry::se3::exp(xi, &dR, &dt);
  Values v;
  v.insert_or_assign(x0, NavState{R0 * dR, p0 + R0 * dt, Vector3::Zero()});
  EXPECT_LT((f.evaluate_error(v, nullptr) - xi).norm(), 1e-12);
}

TEST(Factors, Priors) {
  const VelocityPriorFactor v(x0, Vector3(15, 0, 0), NoiseModel::isotropic(3, 0.1));
  EXPECT_TRUE(factor_jacobians_match(v, values_for(v.keys()), 1e-9, 1e-5));
  const CalibrationPriorFactor c(c0, ImuCalibration{}, NoiseModel::isotropic(6, 0.2));
  EXPECT_TRUE(factor_jacobians_match(c, values_for(c.keys()), 1e-9, 1e-5));
  const LandmarkPriorFactor l(l0, Vector3(1, 2, 0), NoiseModel::isotropic(3, 1e-5));
  EXPECT_TRUE(factor_jacobians_match(l, values_for(l.keys()), 1e-9, 1e-5));
  const CalibrationBetweenFactor b(c0, c1, NoiseModel::isotropic(6, 1e-4));
  EXPECT_TRUE(factor_jacobians_match(b, values_for(b.keys()), 1e-9, 1e-5));
  const DetachedLandmarkFactor d(x0, l0, Vector3(1, 2, 0), NoiseModel::isotropic(3, 1e4));
  EXPECT_TRUE(factor_jacobians_match(d, values_for(d.keys()), 1e-9, 1e-5));
}

TEST(Factors, Imu) {
  const auto f = ImuFactor::create(x0, x1, c0, tumbling_preintegration()).value();
  EXPECT_TRUE(factor_jacobians_match(*f, values_for(f->keys()), 1e-9, 1e-5));
}

TEST(Factors, CombinedImu) {
  const auto f = CombinedImuFactor::create(x0, x1, c0, c1, tumbling_preintegration()).value();
  EXPECT_TRUE(factor_jacobians_match(*f, values_for(f->keys()), 1e-9, 1e-5));
}

// The planner's fixed-size path (linearize, whitened in fixed size) gives
// whitened_jacobian's rows (the same product by another code; linearize
// itself is what evaluate_error returns, checked against central
// differences above).
TEST(Factors, CombinedImuLinearisedInFixedSizeIsItsWhitenedJacobian) {
  const auto f = CombinedImuFactor::create(x0, x1, c0, c1, tumbling_preintegration()).value();
  const Values v = values_for(f->keys());
  auto lin = f->linearize(v.get<NavState>(x0), v.get<NavState>(x1), v.get<ImuCalibration>(c0),
                          v.get<ImuCalibration>(c1));
  const Eigen::MatrixXd whitened = whitened_jacobian<double>(*f, v);
  f->noise().whiten(lin.J);
  EXPECT_LT((Eigen::MatrixXd(lin.J) - whitened).norm() / whitened.norm(), 1e-15);
}

// Nothing integrated: a zero covariance, no noise model; refused, named.
TEST(Factors, ImuFactorsRefuseACovarianceThatCannotWeigh) {
  const imu::PreintegratedImu none(imu::ImuNoise{}, ImuCalibration{});
  const auto imu = ImuFactor::create(x0, x1, c0, none);
  ASSERT_FALSE(imu);
  EXPECT_NE(imu.status().message().find("IMU factor on " + x0.str()), std::string::npos)
      << imu.status().message();
  EXPECT_NE(imu.status().message().find("not positive definite"), std::string::npos);
  const auto combined = CombinedImuFactor::create(x0, x1, c0, c1, none);
  ASSERT_FALSE(combined);
  EXPECT_NE(combined.status().message().find(c1.str()), std::string::npos)
      << combined.status().message();
  const imu::PreintegratedImu delta_only(imu::ImuNoise{}, ImuCalibration{},
                                         imu::PreintegratedImu::Covariance::kDelta);
  const auto no_combined = CombinedImuFactor::create(x0, x1, c0, c1, delta_only);
  ASSERT_FALSE(no_combined);
  EXPECT_NE(no_combined.status().message().find("no combined covariance"), std::string::npos);
  const imu::PreintegratedImu combined_only(imu::ImuNoise{}, ImuCalibration{},
                                            imu::PreintegratedImu::Covariance::kCombined);
  const auto no_delta = ImuFactor::create(x0, x1, c0, combined_only);
  ASSERT_FALSE(no_delta);
  EXPECT_NE(no_delta.status().message().find("no delta covariance"), std::string::npos);
}

TEST(Factors, ImuErrorIsZeroOnTheMotionItIntegrated) {
  const imu::PreintegratedImu pim = tumbling_preintegration();
  const ImuCalibration c = pim.bias_hat();
  const NavState xi = nav(0.2);
  const double T = pim.delta_t();
  const Vector3 g = pim.noise().gravity_W;
  const NavState xj{xi.R_WB * pim.delta_R(),
                    xi.p_WB + xi.v_WB * T + 0.5 * g * T * T + xi.R_WB * pim.delta_p(),
                    xi.v_WB + g * T + xi.R_WB * pim.delta_v()};
  Values v;
  v.insert_or_assign(x0, xi);
  v.insert_or_assign(x1, xj);
  v.insert_or_assign(c0, c);
  const auto f = ImuFactor::create(x0, x1, c0, pim).value();
  EXPECT_LT(f->evaluate_error(v, nullptr).norm(), 1e-12);
}

TEST(Factors, Projection) {
  PinholeCamera cam;
  cam.R_BC << 0, -1, 0, -1, 0, 0, 0, 0, -1;  // downward, as the reference
  cam.p_BC = Vector3(0.1, 0.0, -0.05);
  Values v = values_for({x0});
  const NavState& x = v.get<NavState>(x0);
  // A landmark 100 m below the camera, off-centre.
  v.insert_or_assign(l0, Point3{x.p_WB + Vector3(7, -5, -100)});
  const ProjectionFactor f(x0, l0, Eigen::Vector2d(300, 250), cam, NoiseModel::isotropic(2, 0.5));
  ASSERT_GT(f.evaluate_error(v, nullptr).norm(), 0.0);
  EXPECT_TRUE(factor_jacobians_match(f, v, 1e-9, 1e-5));
}

// Cheirality: a point at or behind the camera costs more than any point in
// front that projects into the 640x480 image, whatever the measurement in
// it, so moving a landmark behind a camera is always uphill; the error there
// is constant (GTSAM's 2 fx) with zero Jacobians.
TEST(Factors, ProjectionBehindTheCameraCostsMoreThanAnyPointInTheImage) {
  PinholeCamera cam;
  cam.R_BC << 0, -1, 0, -1, 0, 0, 0, 0, -1;  // downward
  const NavState x = nav(0.3);
  const NoiseModel pixel = NoiseModel::isotropic(2, 0.5);
  Values v;
  v.insert_or_assign(x0, x);
  const auto at_camera_point = [&](const Vector3& p_C) {
    v.insert_or_assign(l0, Point3{x.p_WB + x.R_WB * (cam.R_BC * p_C + cam.p_BC)});
  };
  double worst_in_front = 0.0;
  for (const Eigen::Vector2d& uv_meas : {Eigen::Vector2d(0, 0), Eigen::Vector2d(639.9, 479.9),
                                         Eigen::Vector2d(0, 479.9), Eigen::Vector2d(639.9, 0)}) {
    const ProjectionFactor f(x0, l0, uv_meas, cam, pixel);
    for (double u : {0.0, 320.0, 639.9}) {
      for (double vv : {0.0, 240.0, 479.9}) {
        for (double z : {1e-6, 1.0, 100.0}) {
          at_camera_point(Vector3((u - cam.cx) / cam.fx * z, (vv - cam.cy) / cam.fy * z, z));
          worst_in_front = std::max(worst_in_front, f.cost(v));
        }
      }
    }
    for (double z : {0.0, -1e-9, -1.0, -100.0}) {
      at_camera_point(Vector3(3.0, -2.0, z));
      EXPECT_GT(f.cost(v), worst_in_front) << "Z = " << z;
      std::vector<Eigen::MatrixXd> J;
      EXPECT_EQ(f.evaluate_error(v, &J), Eigen::Vector2d(800, 800)) << "Z = " << z;
      ASSERT_EQ(J.size(), 2u);
      EXPECT_TRUE(J[0].isZero(0.0) && J[1].isZero(0.0));
    }
  }
}

TEST(Factors, RelativePose) {
  const RelativePoseFactor f(x0, xb, Vector3(5, -2, 1), exp(Vector3(0.1, 0.2, -0.4)),
                             NoiseModel::isotropic(6, 0.1));
  EXPECT_TRUE(factor_jacobians_match(f, values_for(f.keys()), 1e-9, 1e-5));
}

TEST(NoiseModel, RobustLossesDownWeightOutliers) {
  const NoiseModel huber =
      NoiseModel::isotropic(2, 1.0).with_robust_loss(RobustLoss::kHuber, 1.345);
  EXPECT_DOUBLE_EQ(huber.robust_sqrt_weight(1.0), 1.0);
  EXPECT_NEAR(huber.robust_sqrt_weight(10.0), std::sqrt(0.1345), 1e-12);
  EXPECT_NEAR(huber.loss_value(10.0), 1.345 * (10.0 - 0.5 * 1.345), 1e-12);
  const NoiseModel cauchy =
      NoiseModel::isotropic(2, 1.0).with_robust_loss(RobustLoss::kCauchy, 2.0);
  EXPECT_NEAR(cauchy.robust_sqrt_weight(2.0), 1.0 / std::sqrt(2.0), 1e-12);
  auto bad = NoiseModel::from_covariance(Eigen::Matrix2d::Zero());
  EXPECT_FALSE(bad);
}

// The square-root information of a full covariance: upper triangular with
// R^T R = Sigma^-1, at the IMU factors' sizes (9, 15) and another, for
// covariances spanning the IMU's orders of magnitude.
// A fixed-size block is whitened as a dynamic one is (a full R and a
// diagonal one).
TEST(NoiseModel, FixedSizeBlocksAreWhitenedAsDynamicOnes) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(6, 6);
  const auto full =
      NoiseModel::from_covariance(A * A.transpose() + Eigen::MatrixXd::Identity(6, 6)).value();
  const NoiseModel diagonal =
      NoiseModel::from_sigmas((Eigen::VectorXd(6) << 1, 2, 3, 0.5, 0.25, 4).finished());
  for (const NoiseModel* noise : {&full, &diagonal}) {
    Eigen::Matrix<double, 6, 11> fixed = Eigen::Matrix<double, 6, 11>::Random();
    Eigen::MatrixXd dynamic = fixed;
    noise->whiten(fixed);
    noise->whiten(dynamic);
    EXPECT_LT((Eigen::MatrixXd(fixed) - dynamic).norm() / dynamic.norm(), 1e-15);
  }
}

TEST(NoiseModel, SquareRootInformationOfAFullCovariance) {
  for (int n : {4, 9, 15}) {
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n);
    const Eigen::VectorXd scale = Eigen::VectorXd::LinSpaced(n, -6.0, 1.0).unaryExpr([](double e) {
      return std::pow(10.0, e);
    });
    const Eigen::MatrixXd cov = scale.asDiagonal() *
                                (A * A.transpose() + Eigen::MatrixXd::Identity(n, n)) *
                                scale.asDiagonal();
    auto noise = NoiseModel::from_covariance(cov);
    ASSERT_TRUE(noise) << noise.status().to_string();
    const Eigen::MatrixXd& R = noise->sqrt_information();
    ASSERT_EQ(R.rows(), n);
    EXPECT_TRUE(R.triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0)) << n;
    // R Sigma R^T = I is the scale-free form of R^T R = Sigma^-1.
    EXPECT_LT((R * cov * R.transpose() - Eigen::MatrixXd::Identity(n, n)).norm(), 1e-10) << n;
    Eigen::MatrixXd indefinite = cov;
    indefinite(n - 1, n - 1) = -indefinite(n - 1, n - 1);
    auto refused = NoiseModel::from_covariance(indefinite);
    ASSERT_FALSE(refused) << n;
    EXPECT_NE(refused.status().message().find("not positive definite"), std::string::npos);
  }
}

}  // namespace
}  // namespace cobsp::graph
