// Synthetic sensors. IMU: specific force and body rate from the true
// motion, plus a constant calibration drawn per run (accelerometer bias
// ~N(0, accel_bias_sigma^2), gyro drift ~N(0, gyro_drift_sigma^2) per axis;
// thesis §5: 10 mg, 10 deg/hr), white noise, optional random walk.
// Measured = true + calibration + noise (the estimator subtracts it).
// Camera: downward pinhole with known correspondences, pixel noise,
// optional outliers. Mutual observations: relative pose between robots
// within a distance (thesis 4.22).
#pragma once

#include <vector>

#include "motion/heading_motion.hpp"
#include "cobsp_sim/random.hpp"
#include "cobsp_sim/world.hpp"
#include "estimation/team_estimator.hpp"

namespace cobsp::sim {

constexpr double kMilliG = 9.80665e-3;                               // m/s^2
constexpr double kDegPerHour = 3.14159265358979323846 / 180 / 3600;  // rad/s

struct ImuSpec {
  double rate_hz = 200.0;
  double accel_bias_sigma = 10 * kMilliG;      // m/s^2, per axis, drawn per run
  double gyro_drift_sigma = 10 * kDegPerHour;  // rad/s, per axis, drawn per run
  double accel_noise_density = 1e-3;           // m/s^2 / sqrt(Hz)
  double gyro_noise_density = 1e-4;            // rad/s / sqrt(Hz)
  double accel_bias_random_walk = 0.0;         // m/s^2 / sqrt(s)
  double gyro_drift_random_walk = 0.0;         // rad/s / sqrt(s)
  Status validate() const;
  // The estimator's noise model for this IMU.
  imu::ImuNoise noise_model() const;
};

struct ImuSample {
  Eigen::Vector3d f_B, w_B;  // measured
  double dt = 0.0;
};

// Measured samples for a trajectory, and the true calibration drawn.
struct ImuRun {
  geometry::ImuCalibration truth;  // at the start (constant without random walk)
  std::vector<geometry::ImuCalibration> truth_per_sample;  // empty without random walk
  std::vector<ImuSample> samples;
};
ImuRun measure_imu(const ImuSpec& spec, const motion::Trajectory& trajectory, Rng& rng);
// The same with a given true calibration at the trajectory's start (a flight
// measured in segments, as the closed loop re-plans it).
ImuRun measure_imu(const ImuSpec& spec, const motion::Trajectory& trajectory,
                   const geometry::ImuCalibration& truth, Rng& rng);

struct CameraSpec {
  graph::PinholeCamera intrinsics_extrinsics;  // fx, fy, cx, cy, R_BC, p_BC
  int width = 640, height = 480;               // pixels
  double keyframe_rate_hz = 1.0;
  double pixel_sigma = 0.5;       // pixels
  double outlier_fraction = 0.0;  // share of observations replaced by uniform pixels
  Status validate() const;
  // Looking straight down: camera z along body -z, x along body -y.
  static geometry::Matrix3 downward();
};

// Landmark observations of one keyframe.
std::vector<estimation::Observation> observe(const CameraSpec& camera, const World& world,
                                             const geometry::NavState& x, Rng& rng);

struct MutualObservationSpec {
  double max_distance = 0.0;  // m; 0: robots never observe each other
  Eigen::Matrix<double, 6, 1> sigmas =
      (Eigen::Matrix<double, 6, 1>() << 1e-3, 1e-3, 1e-3, 0.1, 0.1, 0.1).finished();  // rad, m
  Status validate() const;
};

struct RelativePose {
  Eigen::Vector3d p_AB;
  geometry::Matrix3 R_AB;
};
// T_AB = T_WA^-1 T_WB perturbed by the sigmas (rotation noise on the right).
RelativePose measure_relative_pose(const MutualObservationSpec& spec, const geometry::NavState& a,
                                   const geometry::NavState& b, Rng& rng);

}  // namespace cobsp::sim
