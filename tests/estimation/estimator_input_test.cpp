// The estimator refuses bad input with a message and keeps what it had.
#include <gtest/gtest.h>

#include <cmath>

#include "estimation/team_estimator.hpp"
#include "estimation/visual_inertial_estimator.hpp"
#include "same_values.hpp"

namespace cobsp::estimation {
namespace {

TEST(VisualInertialEstimator, RefusesBadInputAndKeepsItsState) {
  VisualInertialEstimator est(EstimatorOptions{}, {});
  NavState x0;
  x0.p_WB = {0, 0, 100};
  x0.v_WB = {15, 0, 0};
  EXPECT_FALSE(est.feed_imu(Vector3(0, 0, 9.81), Vector3::Zero(), 0.01)) << "before initialize";
  ASSERT_TRUE(est.initialize(x0, {}));
  EXPECT_FALSE(est.initialize(x0, {}));
  const Status empty = est.add_keyframe({});
  EXPECT_NE(empty.message().find("keyframe 1 of robot 1 has no IMU samples"), std::string::npos)
      << empty.message();
  EXPECT_FALSE(est.feed_imu(Vector3(0, 0, NAN), Vector3::Zero(), 0.01));
  EXPECT_FALSE(est.feed_imu(Vector3(0, 0, 9.81), Vector3::Zero(), -0.01));
  for (int k = 0; k < 100; ++k)
    ASSERT_TRUE(est.feed_imu(Vector3(0, 0, 9.81), Vector3::Zero(), 0.01));
  ASSERT_TRUE(est.add_keyframe({}));
  EXPECT_EQ(est.keyframes(), 2);
  // Level flight at 15 m/s with a bias-free IMU: keyframe 1 is 15 m ahead.
  EXPECT_NEAR(est.estimate().get<NavState>(est.nav_key(1)).p_WB.x(), 15.0, 1e-9);
}

// A pre-integration from elsewhere whose covariance cannot weigh a factor
// (none integrated: zero): an error naming the keyframe, nothing added.
TEST(TeamEstimator, RefusesAPreintegrationWithoutACovariance) {
  TeamEstimator team(SmootherOptions{}, {});
  RobotOptions robot;
  NavState x0;
  x0.p_WB = {0, 0, 100};
  ASSERT_TRUE(team.add_robot(robot, x0, {}));
  const imu::PreintegratedImu none(robot.imu, geometry::ImuCalibration{},
                                   imu::PreintegratedImu::Covariance::kCombined);
  const std::size_t factors = team.graph().size();
  const Status s = team.add_keyframe(robot.robot, none, {});
  EXPECT_FALSE(s);
  EXPECT_NE(s.message().find("keyframe 1 of robot 1"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("not positive definite"), std::string::npos) << s.message();
  EXPECT_EQ(team.keyframes(robot.robot), 1);
  EXPECT_EQ(team.graph().size(), factors);
}

// A refine that cannot re-integrate every interval whose calibration moved
// (robot 1's second interval came pre-integrated, without its raw samples)
// is an error that changes nothing: the first interval, which it could
// re-integrate, keeps its factor, in the graph and (incremental) in the
// smoother, and the estimator goes on. Robot 1's accelerometer reads a bias
// the relative poses to robot 2 contradict, so the solve moves its
// calibration.
class TeamEstimatorRefine : public ::testing::TestWithParam<bool> {};

TEST_P(TeamEstimatorRefine, WhatItCannotReintegrateChangesNothing) {
  SmootherOptions smoother;
  smoother.incremental = GetParam();
  TeamEstimator team(smoother, {});
  RobotOptions one, two;
  one.reintegrate_threshold = two.reintegrate_threshold = 1e-6;
  two.robot = 2;
  NavState x1, x2;
  x1.p_WB = {0, 0, 100};
  x2.p_WB = {10, 0, 100};
  ASSERT_TRUE(team.add_robot(one, x1, {}));
  ASSERT_TRUE(team.add_robot(two, x2, {}));
  const Vector3 hover = -one.imu.gravity_W;
  const Vector3 biased = hover + Vector3(0.3, 0, 0);
  const Eigen::Matrix<double, 6, 1> sigmas =
      (Eigen::Matrix<double, 6, 1>() << 1e-3, 1e-3, 1e-3, 0.01, 0.01, 0.01).finished();
  const auto relative_pose = [&] {
    return team.add_relative_pose(1, 2, Vector3(10, 0, 0), geometry::Matrix3::Identity(), sigmas);
  };
  constexpr int kSamples = 50;
  constexpr double kDt = 0.01;  // s
  const auto fly = [&](std::uint32_t robot, const Vector3& f) {
    for (int i = 0; i < kSamples; ++i) ASSERT_TRUE(team.feed_imu(robot, f, Vector3::Zero(), kDt));
    ASSERT_TRUE(team.add_keyframe(robot, {}));
  };
  fly(1, biased);
  fly(2, hover);
  ASSERT_TRUE(relative_pose());
  RawImuSamples raw(kSamples);
  for (auto& sample : raw) sample << biased, Vector3::Zero(), kDt;
  auto pim = team.preintegrate(1, raw);
  ASSERT_TRUE(pim) << pim.status().message();
  ASSERT_TRUE(team.add_keyframe(1, *pim, {}));  // no raw samples
  fly(2, hover);
  ASSERT_TRUE(relative_pose());
  ASSERT_TRUE(team.solve().ok());

  const std::vector<graph::FactorPtr> factors = team.graph().factors();
  const graph::Values estimate = team.estimate();
  const auto refined = team.refine();
  ASSERT_FALSE(refined);
  EXPECT_NE(refined.status().message().find("robot 1 keyframes 1-2 must be re-integrated"),
            std::string::npos)
      << refined.status().message();
  EXPECT_EQ(team.graph().factors(), factors);  // the same factors, none replaced
  cobsp::testing::expect_same_estimate(team.estimate(), estimate, "after the failed refine");
  // The estimator goes on, the graph and the smoother alike.
  fly(1, biased);
  fly(2, hover);
  ASSERT_TRUE(relative_pose());
  const graph::SolveSummary solved = team.solve();
  ASSERT_TRUE(solved.ok()) << solved.message;
  EXPECT_EQ(team.keyframes(1), 4);
}

INSTANTIATE_TEST_SUITE_P(BatchAndIncremental, TeamEstimatorRefine, ::testing::Bool(),
                         [](const auto& info) { return info.param ? "incremental" : "batch"; });

TEST(EstimatorOptions, InvalidOptionsAreNamed) {
  EstimatorOptions o;
  o.solve_every = 0;
  EXPECT_NE(o.validate().message().find("solve_every"), std::string::npos);
  o = {};
  o.imu.accel_cov = -1;
  EXPECT_NE(o.validate().message().find("ImuNoise.accel_cov"), std::string::npos);
  o = {};
  o.lag_keyframes = -2;
  EXPECT_NE(o.validate().message().find("lag_keyframes"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::estimation
