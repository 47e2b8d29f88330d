// The simulator's ground truth is the discrete strapdown model: noise-free
// IMU samples of a manoeuvring flight, pre-integrated keyframe by keyframe
// and chained, reproduce the true trajectory over 60 s.
#include "motion/heading_motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "cobsp_sim/sensors.hpp"
#include "imu/preintegrated_imu.hpp"

namespace cobsp::motion {
namespace {

MotionSpec turning_flight() {
  MotionSpec m;
  m.start_xy = Eigen::Vector2d(0, 0);
  m.speed = 15;
  m.max_turn_rate = 0.2;
  m.waypoints = {{300, 0}, {300, 300}, {-200, 250}, {0, -100}};
  return m;
}

TEST(Motion, NoiseFreeImuReproducesTheTrajectoryOver60s) {
  auto traj = fly(turning_flight(), 60.0, 0.005);
  ASSERT_TRUE(traj) << traj.status().to_string();
  EXPECT_GE(traj->waypoints_reached, 2) << "the flight must manoeuvre";
  sim::ImuSpec spec;
  spec.accel_bias_sigma = spec.gyro_drift_sigma = 0.0;
  spec.accel_noise_density = spec.gyro_noise_density = 1e-12;  // noise-free to rounding
  sim::Rng rng(1, sim::Stream::kImuNoise);
  const sim::ImuRun imu = sim::measure_imu(spec, *traj, rng);
  ASSERT_EQ(imu.samples.size() + 1, traj->samples.size());
  // Pre-integrate per 1 s keyframe (200 samples) and chain the predictions.
  geometry::NavState x = traj->samples.front().x;
  double worst = 0.0;
  for (std::size_t start = 0; start < imu.samples.size(); start += 200) {
    imu::PreintegratedImu pim(spec.noise_model(), geometry::ImuCalibration{});
    for (std::size_t k = start; k < start + 200; ++k) {
      ASSERT_TRUE(pim.integrate(imu.samples[k].f_B, imu.samples[k].w_B, imu.samples[k].dt));
    }
    x = pim.predict(x, geometry::ImuCalibration{});
    const geometry::NavState& truth = traj->samples[start + 200].x;
    worst = std::max(worst, (x.p_WB - truth.p_WB).norm());
    EXPECT_LT((x.v_WB - truth.v_WB).norm(), 1e-7);
  }
  EXPECT_LT(worst, 1e-6) << "m over 60 s";
  std::printf("noise-free IMU over 60 s: largest position error %.2e m, path %.0f m\n", worst,
              traj->length());
  // Constant speed and altitude, as commanded.
  for (const TruthSample& s : traj->samples) {
    ASSERT_NEAR(s.x.v_WB.norm(), 15.0, 1e-9);
    ASSERT_NEAR(s.x.p_WB.z(), 100.0, 1e-9);
  }
}

// An independent check: the same heading profile flown in continuous time
// (heading linear within each sample, constant speed: exact circular arcs,
// summed in long double) against the IMU samples pre-integrated keyframe by
// keyframe. The discrete model steps position by the trapezoid of the
// velocities, which misses an arc by V w^2 dt^3 / 12 per sample: at most
// V w^2 dt^2 T / 12 = 7.5e-5 m over 60 s at the 0.2 rad/s turn-rate bound.
TEST(Motion, PreintegratedImuFollowsTheContinuousTimeFlight) {
  const double dt = 0.005, speed = 15.0;
  auto traj = fly(turning_flight(), 60.0, dt);
  ASSERT_TRUE(traj) << traj.status().to_string();
  sim::ImuSpec spec;
  spec.accel_bias_sigma = spec.gyro_drift_sigma = 0.0;
  spec.accel_noise_density = spec.gyro_noise_density = 1e-12;
  sim::Rng rng(1, sim::Stream::kImuNoise);
  const sim::ImuRun imu = sim::measure_imu(spec, *traj, rng);
  const geometry::NavState start = traj->samples.front().x;
  long double heading = std::atan2(start.R_WB(1, 0), start.R_WB(0, 0));
  long double x = start.p_WB.x(), y = start.p_WB.y();
  geometry::NavState chained = start;
  double worst = 0.0, worst_v = 0.0;
  for (std::size_t k0 = 0; k0 < imu.samples.size(); k0 += 200) {
    imu::PreintegratedImu pim(spec.noise_model(), geometry::ImuCalibration{});
    for (std::size_t k = k0; k < k0 + 200; ++k) {
      const long double w = traj->samples[k].w_B.z(), h1 = heading + w * dt;
      if (std::abs(w) > 1e-12L) {
        x += speed / w * (std::sin(h1) - std::sin(heading));
        y += speed / w * (std::cos(heading) - std::cos(h1));
      } else {
        x += speed * dt * std::cos(heading);
        y += speed * dt * std::sin(heading);
      }
      heading = h1;
      ASSERT_TRUE(pim.integrate(imu.samples[k].f_B, imu.samples[k].w_B, imu.samples[k].dt));
    }
    chained = pim.predict(chained, geometry::ImuCalibration{});
    const Eigen::Vector3d p(static_cast<double>(x), static_cast<double>(y), start.p_WB.z());
    const Eigen::Vector3d v(speed * std::cos(static_cast<double>(heading)),
                            speed * std::sin(static_cast<double>(heading)), 0.0);
    worst = std::max(worst, (chained.p_WB - p).norm());
    worst_v = std::max(worst_v, (chained.v_WB - v).norm());
  }
  std::printf("pre-integrated vs continuous-time flight over 60 s: %.2e m, %.2e m/s\n", worst,
              worst_v);
  EXPECT_LT(worst, 7.5e-5);
  EXPECT_GT(worst, 1e-7) << "the discrete model cannot be exact on arcs";
  EXPECT_LT(worst_v, 1e-7);
}

TEST(Motion, StateAtAnyTimeFollowsTheModel) {
  auto traj = fly(turning_flight(), 20.0, 0.005);
  ASSERT_TRUE(traj);
  // At sample instants it is the sample; between, continuous with both ends.
  for (std::size_t k : {0u, 1000u, 3999u}) {
    const auto& s = traj->samples[k];
    EXPECT_LT((traj->state_at(s.t).p_WB - s.x.p_WB).norm(), 1e-12);
    const double t_end = traj->samples[k + 1].t;
    EXPECT_LT((traj->state_at(t_end - 1e-12).p_WB - traj->samples[k + 1].x.p_WB).norm(), 1e-9);
    const auto mid = traj->state_at(s.t + 0.0025);
    EXPECT_NEAR(mid.v_WB.norm(), 15.0, 1e-3);
  }
}

TEST(Motion, TurnRateIsBounded) {
  MotionSpec m = turning_flight();
  m.max_turn_rate = 0.05;
  auto traj = fly(m, 30.0, 0.005);
  ASSERT_TRUE(traj);
  for (const TruthSample& s : traj->samples) ASSERT_LE(std::abs(s.w_B.z()), 0.05 + 1e-15);
}

// A waypoint 60 m to the side of a robot turning on a 150 m radius lies
// inside its turning circle: pursuit circles it and never comes within
// 15 m. It is given up after a full turn and the next one is reached.
TEST(Motion, AWaypointInsideTheTurningCircleIsGivenUpAfterAFullTurn) {
  MotionSpec m;
  m.speed = 15;
  m.max_turn_rate = 0.1;  // radius 150 m
  m.waypoints = {{0, 60}, {600, 0}};
  const double full_turn = 2 * std::numbers::pi / m.max_turn_rate;  // s
  auto traj = fly(m, 3 * full_turn, 0.005);
  ASSERT_TRUE(traj);
  EXPECT_EQ(traj->waypoints_missed, 1);
  EXPECT_EQ(traj->waypoints_reached, 1);
  double closest = std::numeric_limits<double>::infinity(), turned = 0;
  std::size_t given_up = traj->samples.size();
  for (std::size_t k = 0; k + 1 < traj->samples.size(); ++k) {
    const TruthSample& s = traj->samples[k];
    if (given_up == traj->samples.size()) {
      closest = std::min(closest, (s.x.p_WB.head<2>() - m.waypoints[0]).norm());
      turned += s.w_B.z() * traj->dt;
      if (std::abs(turned) > 2 * std::numbers::pi) given_up = k;
    }
  }
  EXPECT_GT(closest, m.waypoint_radius);  // it was never reached
  ASSERT_LT(given_up, traj->samples.size());
  EXPECT_NEAR(traj->samples[given_up].t, full_turn, 0.1);  // a full turn at the bounded rate
  // Without the rule it would circle for ever, back where it gave up after
  // each turn; instead it flies on (and reaches the next waypoint, above).
  const Eigen::Vector2d end = traj->samples.back().x.p_WB.head<2>();
  EXPECT_GT((end - traj->samples[given_up].x.p_WB.head<2>()).norm(), 300.0);
  // The same waypoint outside the circle (400 m ahead) is reached.
  m.waypoints = {{400, 60}, {600, 0}};
  auto reached = fly(m, 3 * full_turn, 0.005);
  ASSERT_TRUE(reached);
  EXPECT_EQ(reached->waypoints_missed, 0);
  EXPECT_EQ(reached->waypoints_reached, 2);
}

TEST(Motion, BadSpecIsAClearError) {
  MotionSpec m = turning_flight();
  m.speed = -1;
  auto traj = fly(m, 10.0, 0.005);
  ASSERT_FALSE(traj);
  EXPECT_NE(traj.status().message().find("speed_m_s"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::motion
