// The sensor simulator's ground truth, flown in segments: a flight carried
// on past a segment's end (no new route) goes on along its route from where
// it was on it, not from the route's first waypoint again, and turns
// towards its next waypoint as the whole flight at once would.
#include "cobsp_sim/sensor_simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "cobsp_sim/passive_run.hpp"

namespace cobsp::sim {
namespace {

// E2's reaching-goal variant: one robot, routes set by each test.
Result<Scenario> e2_reaching_goal() {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e2_goal_vs_calibration.json");
  if (!base) return base.status();
  return with_variant(*base, "reaching_goal");
}

// E2's robot with a route through a waypoint 90 m ahead (reached at ~6 s),
// then 2 km south, flown in 10 s segments: after the first segment's end
// the robot keeps closing on the second waypoint (once it has turned to
// it), as one flight of the whole route does.
TEST(SensorSimulator, AFlightCarriedPastItsSegmentKeepsToItsRoute) {
  auto loaded = e2_reaching_goal();
  ASSERT_TRUE(loaded) << loaded.status().to_string();
  Scenario scenario = std::move(*loaded);
  const Eigen::Vector2d start = scenario.robots[0].motion.start_xy;
  const Eigen::Vector2d ahead = start + Eigen::Vector2d(90, 0);
  const Eigen::Vector2d south = start + Eigen::Vector2d(400, -2000);
  scenario.robots[0].motion.waypoints = {ahead, south};
  const World world = *generate_world(scenario.world, scenario.seed);
  auto sim = SensorSimulator::create(scenario, world, run_seed(scenario, 0), 10.0);
  ASSERT_TRUE(sim) << sim.status().to_string();
  auto whole = motion::fly(scenario.robots[0].motion, 60.0, 1.0 / scenario.imu.rate_hz,
                           scenario.imu.noise_model().gravity_W);
  ASSERT_TRUE(whole) << whole.status().to_string();
  ASSERT_EQ(whole->waypoints_reached, 1);  // the first
  const auto per = static_cast<std::size_t>(scenario.imu_per_keyframe());
  double last = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 60; ++k) {
    auto frame = sim->sense(k);
    ASSERT_TRUE(frame) << frame.status().to_string();
    const Eigen::Vector2d p = frame->truth[0].x.p_WB.head<2>();
    // The same truth as the whole route flown at once (segments restart
    // the flight at a sample's state: the same model, rounding apart).
    EXPECT_LT((p - whole->samples[static_cast<std::size_t>(k) * per].x.p_WB.head<2>()).norm(), 1e-6)
        << "keyframe " << k;
    const double to_south = (p - south).norm();
    if (k >= 20) {
      EXPECT_LT(to_south, last) << "keyframe " << k;
    }
    last = to_south;
  }
}

// motion::fly gives a waypoint inside the turning circle up after a full
// turn; flown in segments shorter than a full turn, the truth turns as
// much before giving it up (the turn counts across segments), not circling
// it for as long as the route is flown.
TEST(SensorSimulator, AWaypointIsGivenUpAfterAFullTurnAcrossSegments) {
  auto loaded = e2_reaching_goal();
  ASSERT_TRUE(loaded) << loaded.status().to_string();
  Scenario scenario = std::move(*loaded);
  motion::MotionSpec& motion = scenario.robots[0].motion;
  const double radius = motion.speed / motion.max_turn_rate;
  const double full_turn = 2 * std::numbers::pi / motion.max_turn_rate;  // s
  ASSERT_GT(radius, 2 * 60.0);
  ASSERT_GT(full_turn, 3 * 10.0);  // several segments
  // 60 m to the left of the start, heading east: inside the left circle.
  const Eigen::Vector2d start = motion.start_xy;
  const Eigen::Vector2d dir(std::cos(motion.start_heading), std::sin(motion.start_heading));
  const Eigen::Vector2d left(-dir.y(), dir.x());
  const Eigen::Vector2d far = start + 3000 * dir;
  motion.waypoints = {start + 60 * left, far};
  const World world = *generate_world(scenario.world, scenario.seed);
  auto sim = SensorSimulator::create(scenario, world, run_seed(scenario, 0), 10.0);
  ASSERT_TRUE(sim) << sim.status().to_string();
  const int keyframes = static_cast<int>(full_turn) + 40;
  auto whole = motion::fly(motion, keyframes, 1.0 / scenario.imu.rate_hz,
                           scenario.imu.noise_model().gravity_W);
  ASSERT_TRUE(whole) << whole.status().to_string();
  ASSERT_EQ(whole->waypoints_missed, 1);
  const auto per = static_cast<std::size_t>(scenario.imu_per_keyframe());
  for (int k = 0; k <= keyframes; ++k) {
    auto frame = sim->sense(k);
    ASSERT_TRUE(frame) << frame.status().to_string();
    const Eigen::Vector2d p = frame->truth[0].x.p_WB.head<2>();
    ASSERT_LT((p - whole->samples[static_cast<std::size_t>(k) * per].x.p_WB.head<2>()).norm(), 1e-6)
        << "keyframe " << k;
  }
  // And it is heading for the far waypoint by then.
  const Eigen::Vector2d end = whole->samples.back().x.p_WB.head<2>();
  EXPECT_LT((end - far).norm(), (start - far).norm() - 100);
}

}  // namespace
}  // namespace cobsp::sim
