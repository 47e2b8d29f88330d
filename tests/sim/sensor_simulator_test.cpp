// The sensor simulator's ground truth, flown in segments: a flight carried
// on past a segment's end (no new route) goes on along its route from where
// it was on it, not from the route's first waypoint again.
#include "cobsp_sim/sensor_simulator.hpp"

#include <gtest/gtest.h>

#include <limits>

#include "cobsp_sim/passive_run.hpp"

namespace cobsp::sim {
namespace {

// E2's robot with a route through a waypoint 90 m ahead (reached at ~6 s),
// then 2 km south, flown in 10 s segments: after the first segment's end
// the robot keeps closing on the second waypoint (once it has turned to
// it), as one flight of the whole route does.
TEST(SensorSimulator, AFlightCarriedPastItsSegmentKeepsToItsRoute) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e2_goal_vs_calibration.json");
  ASSERT_TRUE(base) << base.status().to_string();
  Scenario scenario = *with_variant(*base, "reaching_goal");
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

}  // namespace
}  // namespace cobsp::sim
