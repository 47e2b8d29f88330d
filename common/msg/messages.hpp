// Domain message types: plain structs over Eigen, no middleware. Each mirrors
// one IDL type of idl/cobsp_messages.idl, whose header comment states the
// frames, units and the 15-state tangent layout every field follows. The
// transport converts these to and from the vendors' generated types.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace cobsp::msg {

using Matrix15 = Eigen::Matrix<double, 15, 15, Eigen::RowMajor>;
using Matrix9 = Eigen::Matrix<double, 9, 9, Eigen::RowMajor>;
using Matrix9x6 = Eigen::Matrix<double, 9, 6, Eigen::RowMajor>;
using Matrix6 = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;
using Matrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;

enum class EstimatorHealth : std::uint8_t { kOk, kDegraded, kLost };
enum class PlanMethod : std::uint8_t {
  kBsp,
  kBspCalib,
  kShortestPath,
  kExpendableMr,
  kBspMr,
};
enum class RobotRole : std::uint8_t { kStrategic, kExpendable };
inline constexpr std::uint32_t kEstimatorHealthCount = 3;
inline constexpr std::uint32_t kPlanMethodCount = 5;
inline constexpr std::uint32_t kRobotRoleCount = 2;

const char* to_string(EstimatorHealth health);
const char* to_string(PlanMethod method);
const char* to_string(RobotRole role);

struct CrossCovariance {
  std::uint32_t other_robot_id = 0;
  std::uint32_t other_keyframe = 0;
  Matrix15 block = Matrix15::Zero();  // E[dx_this dx_other^T]
  bool operator==(const CrossCovariance&) const = default;
};

struct Belief {
  std::uint32_t robot_id = 0;
  std::uint64_t seq = 0;
  double stamp = 0.0;  // s
  std::uint32_t keyframe = 0;
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v_WB = Eigen::Vector3d::Zero();  // m/s
  Eigen::Quaterniond q_WB = Eigen::Quaterniond::Identity();
  Eigen::Vector3d gyro_drift = Eigen::Vector3d::Zero();  // rad/s
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  // m/s^2
  Matrix15 covariance = Matrix15::Identity();
  std::vector<CrossCovariance> cross;
  EstimatorHealth health = EstimatorHealth::kOk;
  std::uint64_t digest = 0;  // of the batches the estimator fused, in order
  bool operator==(const Belief& other) const;
};

// Exactly what a CombinedImuFactor is built from (imu::PreintegratedImu).
struct PreintegratedImu {
  double delta_t = 0.0;                                     // s
  Eigen::Vector3d delta_theta = Eigen::Vector3d::Zero();    // rad, Log(Delta R_ij)
  Eigen::Vector3d delta_p = Eigen::Vector3d::Zero();        // m
  Eigen::Vector3d delta_v = Eigen::Vector3d::Zero();        // m/s
  Matrix15 covariance = Matrix15::Zero();                   // [dtheta, dp, dv, dd, db]
  Eigen::Vector3d lin_gyro_drift = Eigen::Vector3d::Zero();  // rad/s
  Eigen::Vector3d lin_accel_bias = Eigen::Vector3d::Zero();  // m/s^2
  Matrix9x6 bias_jacobian = Matrix9x6::Zero();               // d delta / d[drift, bias]
  bool operator==(const PreintegratedImu&) const = default;
};

// A robot's prior mean at its first keyframe.
struct InitialState {
  Matrix3 R_WB = Matrix3::Identity();
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();  // m
  Eigen::Vector3d v_WB = Eigen::Vector3d::Zero();  // m/s
  bool operator==(const InitialState&) const = default;
};

// One raw IMU sample as integrated (batch mode's re-integration needs them).
struct ImuIncrement {
  double dt = 0.0;                                             // s
  Eigen::Vector3d specific_force_B = Eigen::Vector3d::Zero();  // m/s^2
  Eigen::Vector3d angular_rate_B = Eigen::Vector3d::Zero();    // rad/s
  bool operator==(const ImuIncrement&) const = default;
};

struct LandmarkObservation {
  std::uint64_t landmark_id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // pixels
  bool operator==(const LandmarkObservation&) const = default;
};

struct RelativePose {
  std::uint32_t other_robot_id = 0;
  std::uint32_t other_keyframe = 0;
  Eigen::Vector3d p_AB = Eigen::Vector3d::Zero();  // m
  Matrix3 R_AB = Matrix3::Identity();
  Matrix6 covariance = Matrix6::Identity();  // [dtheta, dp], SE(3) log
  bool operator==(const RelativePose&) const = default;
};

struct MeasurementBatch {
  std::uint32_t robot_id = 0;
  std::uint32_t incarnation = 0;
  std::uint64_t seq = 0;
  std::uint32_t keyframe = 0;
  double stamp = 0.0;  // s
  bool has_initial_state = false;  // the first keyframe
  InitialState initial_state;
  bool has_imu = false;  // every later keyframe
  PreintegratedImu imu;
  std::vector<ImuIncrement> raw_imu;  // batch mode only
  std::vector<LandmarkObservation> observations;
  std::vector<RelativePose> relative_poses;
  bool operator==(const MeasurementBatch&) const = default;
};

struct Waypoint {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // m
  double stamp = 0.0;                             // s
  bool operator==(const Waypoint&) const = default;
};

struct Plan {
  std::uint32_t robot_id = 0;
  std::uint64_t seq = 0;
  double stamp = 0.0;  // s
  std::uint32_t based_on_keyframe = 0;
  PlanMethod method = PlanMethod::kBspCalib;
  RobotRole role = RobotRole::kStrategic;
  std::vector<Waypoint> waypoints;
  double expected_cost = 0.0;
  double expected_position_cov_trace = 0.0;     // m^2
  double expected_calibration_cov_trace = 0.0;  // (rad/s)^2 + (m/s^2)^2
  bool operator==(const Plan&) const = default;
};

struct CameraModel {
  double fx = 400.0, fy = 400.0;            // pixels
  double cx = 320.0, cy = 240.0;            // pixels
  std::uint32_t width = 640, height = 480;  // pixels
  double pixel_sigma = 0.5;                 // pixels
  Eigen::Quaterniond q_BC = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();  // m
  bool operator==(const CameraModel& other) const;
};

struct ImuModel {
  double rate = 200.0;                   // Hz
  double accel_noise_density = 1e-3;     // m/s^2/sqrt(Hz)
  double gyro_noise_density = 1e-4;      // rad/s/sqrt(Hz)
  double accel_bias_random_walk = 1e-5;  // m/s^2/sqrt(s)
  double gyro_drift_random_walk = 1e-7;  // rad/s/sqrt(s)
  bool operator==(const ImuModel&) const = default;
};

struct TeamMember {
  std::uint32_t robot_id = 0;
  std::string name;
  RobotRole role = RobotRole::kStrategic;
  Eigen::Vector3d goal_W = Eigen::Vector3d::Zero();  // m
  double speed = 15.0;                               // m/s
  CameraModel camera;
  ImuModel imu;
  bool operator==(const TeamMember&) const = default;
};

struct KnownLandmark {
  std::uint64_t landmark_id = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // m
  bool operator==(const KnownLandmark&) const = default;
};

struct KnownRegion {
  std::uint32_t region_id = 0;
  std::string name;
  double prior_sigma = 1e-5;  // m
  std::vector<KnownLandmark> landmarks;
  bool operator==(const KnownRegion&) const = default;
};

struct ImuSample {
  double stamp = 0.0;                                          // s
  Eigen::Vector3d specific_force_B = Eigen::Vector3d::Zero();  // m/s^2
  Eigen::Vector3d angular_rate_B = Eigen::Vector3d::Zero();    // rad/s
  bool operator==(const ImuSample&) const = default;
};

struct ImuSamples {
  std::uint32_t robot_id = 0;
  std::uint64_t seq = 0;
  std::vector<ImuSample> samples;
  bool operator==(const ImuSamples&) const = default;
};

struct CameraFrame {
  std::uint32_t robot_id = 0;
  std::uint64_t seq = 0;
  double stamp = 0.0;  // s
  std::vector<LandmarkObservation> features;
  bool operator==(const CameraFrame&) const = default;
};

struct MutualObservation {
  std::uint32_t other_robot_id = 0;
  Eigen::Vector3d p_AB = Eigen::Vector3d::Zero();  // m
  Matrix3 R_AB = Matrix3::Identity();
  Eigen::Matrix<double, 6, 1> sigmas = Eigen::Matrix<double, 6, 1>::Ones();  // rad, m
  bool operator==(const MutualObservation&) const = default;
};

struct SensorFrame {
  std::uint32_t robot_id = 0;
  std::uint64_t seq = 0;
  std::uint32_t keyframe = 0;
  double stamp = 0.0;  // s
  bool has_initial_state = false;
  InitialState initial_state;
  std::vector<ImuIncrement> imu;
  std::vector<LandmarkObservation> observations;
  std::vector<MutualObservation> mutual;
  bool operator==(const SensorFrame&) const = default;
};

struct RouteCommand {
  std::uint32_t robot_id = 0;
  std::uint32_t keyframe = 0;
  std::vector<Eigen::Vector2d> waypoints;                 // m
  Eigen::Vector3d p_estimate = Eigen::Vector3d::Zero();  // m
  bool operator==(const RouteCommand&) const = default;
};

struct TeamDecision {
  std::uint32_t planner_id = 0;
  std::uint64_t seq = 0;
  std::uint32_t keyframe = 0;
  std::vector<std::uint32_t> arrived;
  std::vector<RouteCommand> routes;
  bool mission_over = false;
  bool has_plan = false;
  std::string plan_record;  // JSON
  bool operator==(const TeamDecision&) const = default;
};

// A robot's true state at a keyframe (the simulator's; evaluation only).
struct GroundTruth {
  std::uint32_t robot_id = 0;
  std::uint64_t seq = 0;  // = keyframe
  std::uint32_t keyframe = 0;
  double stamp = 0.0;  // s
  InitialState state;
  Eigen::Vector3d gyro_drift = Eigen::Vector3d::Zero();  // rad/s
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  // m/s^2
  bool operator==(const GroundTruth&) const = default;
};

// A replica's request for a robot's batches of keyframes
// first_keyframe..last_keyframe (inclusive); see the IDL.
struct RepairRequest {
  std::uint32_t requester_id = 0;  // random per replica start
  std::uint64_t seq = 0;           // per requester
  std::uint32_t robot_id = 0;      // whose batches
  std::uint32_t first_keyframe = 0;
  std::uint32_t last_keyframe = 0;
  std::uint32_t attempt = 0;  // 0: only the robot's own estimator answers
  std::string requester;      // for logs, <= 64 characters
  bool operator==(const RepairRequest&) const = default;
};

}  // namespace cobsp::msg
