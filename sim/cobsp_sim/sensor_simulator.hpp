// The sensor simulator node: the world and the truth. It flies each robot
// along its latest route (steer()), and per keyframe emits every robot's
// own sensors (raw IMU since the last keyframe, the camera's landmark
// observations, the relative poses it measures of robots later in the
// team order, the prior mean at keyframe 0) and, on its own stream, the
// ground truth, which only evaluation reads. Plain data in and out.
//
// Routes are flown from the robot's true state; a route planned from the
// estimate is shifted by the estimation error at planning time (the robot
// steers by its estimate, so its true flight is the plan displaced by it).
#pragma once

#include <vector>

#include "cobsp_sim/scenario.hpp"
#include "estimation/robot_estimator.hpp"

namespace cobsp::sim {

// Ground truth of one robot at a keyframe (evaluation only).
struct RobotTruth {
  std::uint32_t robot = 0;
  int keyframe = 0;
  double t = 0.0;  // s
  geometry::NavState x;
  geometry::ImuCalibration calibration;
  int observations = 0, known_observations = 0;  // what its camera saw
};

struct SimulatedKeyframe {
  std::vector<estimation::RobotSensorInput> sensors;  // per robot, team order
  std::vector<RobotTruth> truth;                      // per robot, team order
};

// A new route for a robot from the planner.
struct RouteCommand {
  std::uint32_t robot = 0;
  int keyframe = 0;  // the plan's keyframe (the flight restarts there)
  // Waypoints in the planner's frame (its estimate); empty: straight on.
  std::vector<Eigen::Vector2d> waypoints;
  Eigen::Vector3d p_estimate = Eigen::Vector3d::Zero();  // m, the robot's estimate at keyframe
};

class SensorSimulator {
 public:
  // Flights are measured in segments of `segment` s, re-measured from the
  // keyframe a route changes at. scenario and world must outlive it.
  static Result<SensorSimulator> create(const Scenario& scenario, const World& world,
                                        std::uint64_t seed, double segment);

  // Keyframe k (0, 1, ... in order) of every robot.
  Result<SimulatedKeyframe> sense(int keyframe);
  // Robot flies `command` from its keyframe on (its true state there); with
  // `from_now` (live: the command comes keyframes after its own) from the
  // last keyframe sensed, the sensed past unchanged.
  Status steer(const RouteCommand& command, bool from_now = false);

 private:
  struct RobotFlight {
    const RobotScenario* spec;
    estimation::RobotOptions options;
    std::vector<Eigen::Vector2d> route;
    std::vector<std::size_t> route_left_at;  // truth sample each of route's waypoints was left at
    std::size_t next_since = 0;  // truth sample route's first waypoint became the next at
    motion::Trajectory truth;    // samples[n] at t = n dt, extended as routes change
    std::vector<ImuSample> imu;
    geometry::ImuCalibration calibration;
    Rng imu_rng, camera_rng;
  };
  SensorSimulator(const Scenario& scenario, const World& world, std::uint64_t seed, double segment);
  Status extend(RobotFlight& r, std::size_t from) const;
  Result<RobotFlight*> flight(std::uint32_t robot);

  const Scenario* scenario_;
  const World* world_;
  std::uint64_t seed_;
  double segment_;  // s
  double dt_;       // s, IMU period
  std::size_t per_keyframe_;
  std::vector<RobotFlight> robots_;
  std::set<std::uint64_t> known_ids_;
  Rng mutual_rng_;
  int next_keyframe_ = 0;
};

}  // namespace cobsp::sim
