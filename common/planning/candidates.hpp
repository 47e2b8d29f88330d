// Candidate paths for a robot (thesis §5.2.2): roadmap routes to the goal,
// "straight" ones (through via points spread sideways half-way to the goal)
// and ones through each via region (e.g. a known region: via points on a
// grid inside it), flown with the robot's motion model (heading-only control
// at constant speed and altitude, bounded turn rate) and cut into keyframes
// at the camera rate with their nominal IMU samples.
#pragma once

#include <string>
#include <vector>

#include "motion/heading_motion.hpp"
#include "planning/future_belief.hpp"
#include "planning/roadmap.hpp"

namespace cobsp::planning {

struct CandidateOptions {
  int straight = 10;               // routes straight towards the goal
  double straight_spacing = 60.0;  // m, sideways spacing of their via points
  int per_via_region = 10;         // routes through each via region
  double region_margin = 0.15;     // share of a region's size kept free at its border
  double keyframe_period = 1.0;    // s, between keyframes (camera rate)
  double imu_period = 0.005;       // s
  double horizon = 600.0;          // s, longest flight considered
  Status validate() const;
};

struct ViaRegion {
  std::string name;
  Eigen::AlignedBox2d area;  // m
};

struct CandidateRoute {
  std::string family;                      // "straight" or "via <region name>"
  std::vector<Eigen::Vector2d> waypoints;  // m, after the start; the last is the goal
};

// Routes from start to goal; duplicates (same waypoints) are dropped. Error
// when no route exists.
Result<std::vector<CandidateRoute>> candidate_routes(const Roadmap& roadmap,
                                                     const Eigen::Vector2d& start,
                                                     const Eigen::Vector2d& goal,
                                                     const std::vector<ViaRegion>& via_regions,
                                                     const CandidateOptions& options);

// Where a robot's candidate starts: its current keyframe and nominal state
// (level flight at the motion's speed and altitude).
struct PathStart {
  std::uint32_t robot = 0;
  int keyframe = 0;
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();  // m
  double heading = 0.0;                          // rad, from +x towards +y
};

// Flies a route from `start` (speed, altitude, turn rate and waypoint radius
// from `motion`) until the first keyframe inside `goal_area` or the horizon.
// The nominal IMU samples are the true ones plus `calibration` (what the IMU
// would measure with the current calibration estimate), so the future IMU
// factors have zero error at the nominal states.
Result<CandidatePath> discretise(const CandidateRoute& route, const PathStart& start,
                                 const motion::MotionSpec& motion,
                                 const Eigen::AlignedBox2d& goal_area,
                                 const geometry::ImuCalibration& calibration,
                                 const Eigen::Vector3d& gravity_W, const CandidateOptions& options);

// Sum of |heading changes| between keyframes (rad): the control effort.
double heading_change(const CandidatePath& path);

}  // namespace cobsp::planning
