// A replica of the team's joint graph, fed by MeasurementBatches only: every
// robot's estimator and the planner hold one, and replicas that fused the
// same batches hold the same graph, the same estimate and the same digest.
//
// Lockstep order (what makes a team run repeat bit for bit and equal the
// closed loop): keyframe k of every robot in the team's order, each fused
// as soon as it is next; then the relative poses of keyframe k's batches,
// in the team's order and each batch's own order; then, in batch mode, the
// solve and re-integration. A batch that arrives early waits; a robot's
// estimator makes its own batch when its turn comes (robot_due), so that it
// pre-integrates with the estimate every other replica has at that point.
//
// Live order (`live`): each robot's batches are fused as they arrive, in
// keyframe order per robot (a missing one holds back only its robot's
// later batches, until it comes), a batch's relative poses once the other
// robot's keyframe is fused too. Replicas that hold the same batches hold
// the same factors and the same digest (then a sum, not a chain: the order
// differs between replicas), but their estimates agree only to the
// solver's tolerance: the linearisation history depends on the order.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "estimation/team_estimator.hpp"
#include "msg/messages.hpp"

namespace cobsp::estimation {

struct TeamReplicaOptions {
  SmootherOptions smoother;
  std::vector<RobotOptions> robots;  // the team, in fusion order
  std::map<std::uint64_t, KnownOrInitialLandmark> landmarks;
  bool live = false;  // fusion order: lockstep (false) or as batches arrive
  Status validate() const;
};

struct ReplicaCounters {
  long fused = 0;       // batches fused
  long duplicates = 0;  // a batch already held, received again (ignored)
  long refused = 0;     // invalid, unknown robot, conflicting, or out of order
};

// Conversions between a batch's fields and the estimator's types; exact
// both ways (the batch carries the factor's own parameters).
msg::PreintegratedImu to_message(const imu::PreintegratedImu& pim);
imu::PreintegratedImu from_message(const msg::PreintegratedImu& m, const imu::ImuNoise& noise);
// A relative pose's noise from its 6x6 covariance: diagonal -> the sigmas
// (sqrt of a rounded square is the original double), else its Cholesky.
Result<graph::NoiseModel> relative_pose_noise(const msg::Matrix6& covariance);

class TeamReplica {
 public:
  static Result<TeamReplica> create(TeamReplicaOptions options);

  // A batch of any robot, its own estimator's included. Refused with an
  // error naming it (and counted): invalid fields, an unknown robot, a
  // different batch under a (robot, seq) already held, or a keyframe
  // already fused. The same batch again is a counted duplicate (ok).
  Status offer(const msg::MeasurementBatch& batch);
  // Fuses every held batch that is next in the lockstep order; the number
  // fused. An error (the estimator's) stops at that batch and is returned;
  // the replica is then not to be trusted.
  Result<int> advance();

  // The robot and keyframe whose batch is fused next.
  std::uint32_t robot_due() const { return options_.robots[next_robot_].robot; }
  int keyframe_due() const { return next_keyframe_; }
  // Keyframes fused completely (every robot's batch and the relative poses).
  int keyframes_complete() const { return options_.live ? complete_ : next_keyframe_; }
  // The robot's next keyframe to fuse (its keyframes before it are fused);
  // -1 for a robot not in the team.
  int next_keyframe_of(std::uint32_t robot) const;
  std::uint64_t digest() const { return digest_; }
  const ReplicaCounters& counters() const { return counters_; }
  const TeamEstimator& estimator() const { return *estimator_; }
  const TeamReplicaOptions& options() const { return options_; }
  // The batch held for the robot's keyframe (fused or waiting), or null.
  const msg::MeasurementBatch* held(std::uint32_t robot, std::uint32_t keyframe) const;
  // The newest keyframe any held batch is of; -1 when none is held.
  int newest_keyframe_held() const { return newest_held_; }
  // The robot's index in the team order, or nullopt.
  std::optional<std::size_t> slot(std::uint32_t robot) const;

 private:
  TeamReplica() = default;
  Status fuse_measurements(const msg::MeasurementBatch& b);
  Status fuse_relative_poses(const msg::MeasurementBatch& b);
  Status finish_keyframe(int keyframe);
  Result<int> advance_live();

  TeamReplicaOptions options_;
  std::unique_ptr<TeamEstimator> estimator_;
  std::size_t next_robot_ = 0;
  int next_keyframe_ = 0;
  // Held batches by (robot, keyframe), fused or waiting; fused ones stay
  // for the keyframe's relative poses (and for repair).
  std::map<std::pair<std::uint32_t, std::uint32_t>, msg::MeasurementBatch> held_;
  std::map<std::pair<std::uint32_t, std::uint64_t>, std::uint64_t> digests_;  // (robot, seq)
  std::uint64_t digest_ = 0;
  int newest_held_ = -1;
  // Live: per team slot the next keyframe to fuse; batches (robot,
  // keyframe) whose relative poses wait for the other robot; the complete
  // prefix.
  std::vector<int> next_of_;
  std::set<std::pair<std::uint32_t, std::uint32_t>> relative_pending_;
  int complete_ = 0;
  ReplicaCounters counters_;
};

}  // namespace cobsp::estimation
