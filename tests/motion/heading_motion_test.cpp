// The simulator's ground truth is the discrete strapdown model: noise-free
// IMU samples of a manoeuvring flight, pre-integrated keyframe by keyframe
// and chained, reproduce the true trajectory over 60 s.
#include "motion/heading_motion.hpp"

#include <gtest/gtest.h>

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

TEST(Motion, BadSpecIsAClearError) {
  MotionSpec m = turning_flight();
  m.speed = -1;
  auto traj = fly(m, 10.0, 0.005);
  ASSERT_FALSE(traj);
  EXPECT_NE(traj.status().message().find("speed_m_s"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::motion
