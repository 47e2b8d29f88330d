// The estimator refuses bad input with a message and keeps what it had.
#include <gtest/gtest.h>

#include <cmath>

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
