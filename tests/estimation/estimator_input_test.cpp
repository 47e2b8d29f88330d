// The estimator refuses bad input with a message and keeps what it had.
#include <gtest/gtest.h>

#include <cmath>

#include "estimation/team_estimator.hpp"
#include "estimation/visual_inertial_estimator.hpp"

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
