// One robot's estimator node: plain data in and out, no transport (wired
// in memory by the closed loop, through common/transport by the services).
// In: its robot's sensors per keyframe (raw IMU, the camera's landmark
// observations, the relative poses it measured of other robots, the prior
// mean at the first keyframe) and every robot's MeasurementBatches (its
// own included). Out: its robot's batch per keyframe, which carries all a
// remote replica needs to build the exact factors, and its Belief.
//
// It fuses batches into its replica of the joint graph (TeamReplica), so
// cross-covariances and indirect updates are exact and nothing is counted
// twice: its own batch goes through the same path as everyone else's.
#pragma once

#include <deque>
#include <memory>
#include <optional>

#include "estimation/team_replica.hpp"

namespace cobsp::estimation {

// What a robot measured of another robot at the same keyframe: the other's
// body B seen from its own body A (T_AB = T_WA^-1 T_WB).
struct MutualObservation {
  std::uint32_t other_robot = 0;
  Vector3 p_AB = Vector3::Zero();                    // m
  geometry::Matrix3 R_AB = geometry::Matrix3::Identity();
  Eigen::Matrix<double, 6, 1> sigmas = Eigen::Matrix<double, 6, 1>::Ones();  // rad, m
};

// One keyframe of one robot's own sensors.
struct RobotSensorInput {
  int keyframe = 0;
  double stamp = 0.0;                        // s, message time
  std::optional<NavState> initial_state;     // keyframe 0: the prior mean
  RawImuSamples imu;                         // since the last keyframe (none at 0)
  std::vector<Observation> observations;     // the camera's
  std::vector<MutualObservation> mutual;     // of robots later in the team order
};

class RobotEstimator {
 public:
  // `team`: the whole team (this robot among them), as every replica has it.
  static Result<RobotEstimator> create(std::uint32_t robot, TeamReplicaOptions team,
                                       std::uint32_t incarnation = 0);
  // With a replica shared by the nodes of one process (as rclcpp's
  // intra-process communication shares memory): a batch any of them fuses
  // is fused for all, so one keyframe costs one update, not one per node.
  static Result<RobotEstimator> create(std::uint32_t robot, std::shared_ptr<TeamReplica> replica,
                                       std::uint32_t incarnation = 0);

  // Its robot's sensors for the next keyframe (in keyframe order); those of
  // a keyframe it already measured (a restarted estimator gets its sensor
  // history again) are ignored and counted.
  Status on_sensors(RobotSensorInput input);
  // A restart: its own batches from its journal (seq 0, 1, ... in order),
  // offered to its replica as any batch; it goes on from the next keyframe.
  Status restore(const std::vector<msg::MeasurementBatch>& journal);
  long replayed_sensors() const { return replayed_sensors_; }
  // Any robot's batch (its own too: fed back, a counted duplicate).
  Status on_batch(const msg::MeasurementBatch& batch);
  // Its batch, when the replica is due to fuse this robot's keyframe and
  // the sensors for it are in; the batch is fused into its own replica
  // before it is returned (to publish). nullopt: not its turn yet.
  Result<std::optional<msg::MeasurementBatch>> poll();
  // Its robot's belief at the last keyframe fused completely: its 15-state
  // marginal and the cross-covariances with every other robot.
  // Live: its own newest keyframe, every other robot at its newest.
  Result<msg::Belief> belief() const;
  // Keyframes it can publish a belief of: lockstep the complete ones, live
  // its own robot's fused ones.
  int belief_keyframes() const;

  std::uint32_t robot() const { return robot_; }
  const TeamReplica& replica() const { return *replica_; }

 private:
  RobotEstimator(std::uint32_t robot, std::uint32_t incarnation,
                 std::shared_ptr<TeamReplica> replica)
      : robot_(robot), incarnation_(incarnation), replica_(std::move(replica)) {}
  Result<msg::MeasurementBatch> make_batch(const RobotSensorInput& input) const;

  std::uint32_t robot_;
  std::uint32_t incarnation_;
  std::shared_ptr<TeamReplica> replica_;
  std::deque<RobotSensorInput> pending_;
  std::vector<double> stamps_;  // s, of its batches by keyframe
  std::uint64_t next_seq_ = 0;
  int next_input_keyframe_ = 0;
  long replayed_sensors_ = 0;
};

}  // namespace cobsp::estimation
