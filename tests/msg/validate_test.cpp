#include "msg/validate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "msg/limits.hpp"
#include "sample_messages.hpp"

namespace cobsp::msg {
namespace {

using testing::SampleSize;

void expect_refused(const Status& s, const std::string& fragment) {
  EXPECT_FALSE(s) << "accepted, expected refusal mentioning: " << fragment;
  EXPECT_NE(s.message().find(fragment), std::string::npos) << s.message();
}

TEST(Validate, GeneratedSamplesOfEverySizeAreValid) {
  for (SampleSize size : {SampleSize::kEmpty, SampleSize::kTypical, SampleSize::kMaximal}) {
    EXPECT_TRUE(validate(testing::make_belief(1, 1, size)));
    EXPECT_TRUE(validate(testing::make_batch(1, 1, size)));
    EXPECT_TRUE(validate(testing::make_plan(1, 1, size)));
    EXPECT_TRUE(validate(testing::make_team_member(1, size)));
    EXPECT_TRUE(validate(testing::make_known_region(1, size)));
    EXPECT_TRUE(validate(testing::make_imu_samples(1, 1, size)));
    EXPECT_TRUE(validate(testing::make_camera_frame(1, 1, size)));
  }
}

TEST(Validate, BeliefDefects) {
  const Belief good = testing::make_belief(4, 1, SampleSize::kTypical);
  Belief b = good;
  b.covariance(2, 2) = std::numeric_limits<double>::quiet_NaN();
  expect_refused(validate(b), "Belief(robot 4).covariance(2,2) is not finite");

  b = good;
  b.covariance(0, 1) += 0.5;
  expect_refused(validate(b), "covariance is not symmetric");

  b = good;
  b.covariance = Matrix15::Identity();
  b.covariance(5, 5) = -1.0;
  expect_refused(validate(b), "covariance is not positive semi-definite");

  b = good;
  b.q_WB.coeffs() *= 1.1;
  expect_refused(validate(b), "q_WB is not a unit quaternion");

  b = good;
  b.cross[1].other_robot_id = b.cross[0].other_robot_id;
  expect_refused(validate(b), "cross[1] repeats robot");

  b = good;
  b.cross[0].other_robot_id = 4;
  expect_refused(validate(b), "cross[0] names the belief's own robot");

  b = testing::make_belief(4, 1, SampleSize::kMaximal);
  b.cross.push_back(b.cross.back());
  b.cross.back().other_robot_id = 1000;
  expect_refused(validate(b), "more than its bound 63");
}

TEST(Validate, PositiveSemiDefiniteIsAcceptedSingularOrNot) {
  Belief b = testing::make_belief(1, 1, SampleSize::kEmpty);
  b.covariance.setZero();
  b.covariance(0, 0) = 4.0;  // rank 1: semi-definite, valid
  EXPECT_TRUE(validate(b));
}

TEST(Validate, MeasurementBatchDefects) {
  const MeasurementBatch good = testing::make_batch(2, 3, SampleSize::kTypical);
  MeasurementBatch m = good;
  m.imu.delta_t = 0.0;
  expect_refused(validate(m), "imu.delta_t must be finite and > 0");

  m = testing::make_batch(2, 0, SampleSize::kTypical);  // keyframe 0: the prior mean
  ASSERT_TRUE(validate(m));
  m.imu.delta_t = 0.0;  // ignored without IMU
  EXPECT_TRUE(validate(m));
  m.initial_state.R_WB(0, 1) += 1e-3;
  expect_refused(validate(m), "initial_state.R_WB is not a rotation matrix");
  m = testing::make_batch(2, 0, SampleSize::kTypical);
  m.has_imu = true;
  expect_refused(validate(m), "keyframe 0 has initial state and has IMU");
  m = good;
  m.has_imu = false;
  expect_refused(validate(m), "keyframe 3 has no initial state and has no IMU");

  m = good;
  m.raw_imu[4].dt = -0.005;
  expect_refused(validate(m), "raw_imu[4].dt must be finite and > 0");

  m = good;
  m.relative_poses[0].R_AB *= -1.0;  // a reflection
  expect_refused(validate(m), "relative_poses[0].R_AB is not a rotation matrix");

  m = good;
  m.observations[7].uv.x() = std::numeric_limits<double>::infinity();
  expect_refused(validate(m), "observations[7].uv(0,0) is not finite");

  m = good;
  m.relative_poses[0].other_robot_id = 2;
  expect_refused(validate(m), "relative_poses[0] names the batch's own robot");
}

TEST(Validate, SensorFrameAndTeamDecisionDefects) {
  const SensorFrame good = testing::make_sensor_frame(1, 4, SampleSize::kTypical);
  ASSERT_TRUE(validate(good));
  ASSERT_TRUE(validate(testing::make_sensor_frame(1, 4, SampleSize::kEmpty)));  // keyframe 0
  SensorFrame f = good;
  f.imu.clear();
  expect_refused(validate(f), "keyframe 4 has no initial state and 0 IMU samples");
  f = good;
  f.imu[3].angular_rate_B.y() = std::numeric_limits<double>::quiet_NaN();
  expect_refused(validate(f), "imu[3].w_B(1,0) is not finite");
  f = good;
  f.mutual[0].other_robot_id = 1;
  expect_refused(validate(f), "mutual[0] names the frame's own robot");
  f = good;
  f.mutual[0].sigmas(4) = 0.0;
  expect_refused(validate(f), "mutual[0].sigmas must be > 0");
  f = good;
  f.mutual[0].R_AB(2, 2) = 2.0;
  expect_refused(validate(f), "mutual[0].R_AB is not a rotation matrix");

  const TeamDecision decision = testing::make_team_decision(1, 3, SampleSize::kTypical);
  ASSERT_TRUE(validate(decision));
  TeamDecision d = decision;
  d.plan_record.clear();
  expect_refused(validate(d), "has_plan is true and the plan record is empty");
  d = decision;
  d.routes[1].waypoints[2].x() = std::numeric_limits<double>::infinity();
  expect_refused(validate(d), "TeamDecision(planner 1).routes[1].waypoints[2](0,0) is not finite");
  d = decision;
  d.routes[0].waypoints.resize(kMaxRouteWaypoints + 1);
  expect_refused(validate(d), "routes[0].waypoints has 257 elements");
}

TEST(Validate, RepairRequestDefects) {
  const RepairRequest good = testing::make_repair_request(9, 3, SampleSize::kTypical);
  ASSERT_TRUE(validate(good));
  ASSERT_TRUE(validate(testing::make_repair_request(9, 3, SampleSize::kMaximal)));
  RepairRequest r = good;
  r.first_keyframe = r.last_keyframe + 1;
  expect_refused(validate(r), "RepairRequest(requester 9): first_keyframe 44 is after last_keyframe 43");
  r = good;
  r.first_keyframe = 0;
  r.last_keyframe = static_cast<std::uint32_t>(kMaxRepairKeyframes);
  expect_refused(validate(r), "asks for 65537 keyframes at once; at most 65536");
  r = good;
  r.requester = std::string(kMaxNameLength + 1, 'x');
  expect_refused(validate(r), "RepairRequest(requester 9).requester has 65 elements");
}

TEST(Validate, OtherMessageDefects) {
  Plan p = testing::make_plan(1, 1, SampleSize::kTypical);
  p.waypoints[3].stamp = p.waypoints[2].stamp - 1.0;
  expect_refused(validate(p), "waypoints[3].stamp goes back in time");

  TeamMember t = testing::make_team_member(1, SampleSize::kTypical);
  t.name = std::string(kMaxNameLength + 1, 'x');
  expect_refused(validate(t), "name has 65 elements");
  t = testing::make_team_member(1, SampleSize::kTypical);
  t.camera.fx = -400;
  expect_refused(validate(t), "camera.fx must be finite and > 0");

  KnownRegion r = testing::make_known_region(1, SampleSize::kTypical);
  r.prior_sigma = 0.0;
  expect_refused(validate(r), "prior_sigma must be finite and > 0");

  ImuSamples s = testing::make_imu_samples(1, 1, SampleSize::kTypical);
  s.samples[5].stamp = s.samples[4].stamp;
  expect_refused(validate(s), "samples[5].stamp is not after the previous one");

  CameraFrame f = testing::make_camera_frame(1, 1, SampleSize::kTypical);
  f.features.resize(kMaxFeatures + 1);
  expect_refused(validate(f), "features has 4097 elements");
}

}  // namespace
}  // namespace cobsp::msg
