// Aerial robots at constant speed and altitude with heading-only control
// and a bounded turn rate (thesis §5.1), following waypoints.
//
// A waypoint inside the turning circle (radius speed / max_turn_rate) of
// the robot chasing it is never reached: pursuit at the bounded rate
// circles it for ever. One not reached within a full turn (2 pi of heading
// change) since it became the next is given up, and the next one followed
// (`waypoints_missed`): a waypoint outside the circles is reached within
// half a turn and a straight leg.
//
// Ground truth is defined by the discrete strapdown model the estimator's
// pre-integration uses (thesis 3.8, Euler with the rotation at the start of
// each IMU sample): per sample k of length dt, with body rate w_k and
// specific force f_k held constant,
//   R_{k+1} = R_k Exp(w_k dt),  v_{k+1} = v_k + (R_k f_k + g) dt,
//   p_{k+1} = p_k + v_k dt + (R_k f_k + g) dt^2 / 2,
// and f_k chosen so that v_{k+1} is the commanded velocity (speed along
// the new heading). So noise-free samples integrate back to the truth to
// rounding. Body frame FLU, R_WB = Rz(heading): level flight.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/status.hpp"
#include "geometry/nav_state.hpp"

namespace cobsp::motion {

struct MotionSpec {
  Eigen::Vector2d start_xy = Eigen::Vector2d::Zero();  // m
  double start_heading = 0.0;                          // rad, from +x (east) towards +y
  double speed = 15.0;                                 // m/s
  double altitude = 100.0;                             // m above the ground (z = 0)
  double max_turn_rate = 0.1;                          // rad/s
  double heading_gain = 1.0;                           // 1/s, turn rate per rad of heading error
  double waypoint_radius = 15.0;                       // m: a waypoint is reached within it
  std::vector<Eigen::Vector2d> waypoints;              // m; after the last, straight on
  // rad: net heading change already turned towards waypoints[0] since it
  // became the next (a flight resumed on its route counts the full turn on).
  double turned = 0.0;
  Status validate() const;
};

struct TruthSample {
  double t = 0.0;  // s, start of the sample
  geometry::NavState x;
  Eigen::Vector3d f_B = Eigen::Vector3d::Zero();  // specific force over [t, t + dt), m/s^2
  Eigen::Vector3d w_B = Eigen::Vector3d::Zero();  // body rate over [t, t + dt), rad/s
};

struct Trajectory {
  double dt = 0.005;  // s, IMU period
  Eigen::Vector3d gravity_W = Eigen::Vector3d(0, 0, -9.81);
  std::vector<TruthSample> samples;  // samples[k].x at t = k dt
  int waypoints_reached = 0;
  int waypoints_missed = 0;  // given up after a full turn (see above)
  // The sample at whose state each waypoint reached or given up was left
  // for the next, in route order.
  std::vector<std::size_t> waypoints_left_at;
  // The true state at any t in [0, end], by the same discrete model within
  // the sample holding t.
  geometry::NavState state_at(double t) const;
  // Path length flown (m), ground truth.
  double length() const;
};

// `duration` seconds of flight (rounded to whole samples), plus the state
// at its end as the last sample (with zero f_B, w_B).
Result<Trajectory> fly(const MotionSpec& spec, double duration, double dt,
                       const Eigen::Vector3d& gravity_W = Eigen::Vector3d(0, 0, -9.81));

}  // namespace cobsp::motion
