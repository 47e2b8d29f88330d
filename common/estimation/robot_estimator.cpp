#include "estimation/robot_estimator.hpp"

#include <algorithm>

namespace cobsp::estimation {

using graph::Key;

Result<RobotEstimator> RobotEstimator::create(std::uint32_t robot, TeamReplicaOptions team,
                                              std::uint32_t incarnation) {
  auto replica = TeamReplica::create(std::move(team));
  if (!replica) return replica.status();
  return create(robot, std::make_shared<TeamReplica>(std::move(*replica)), incarnation);
}

Result<RobotEstimator> RobotEstimator::create(std::uint32_t robot,
                                              std::shared_ptr<TeamReplica> replica,
                                              std::uint32_t incarnation) {
  COBSP_CHECK(replica != nullptr, "robot estimator: no replica");
  if (!replica->slot(robot)) {
    return invalid_argument("robot estimator: robot " + std::to_string(robot) +
                            " is not in the team");
  }
  return RobotEstimator(robot, incarnation, std::move(replica));
}

Status RobotEstimator::on_sensors(RobotSensorInput input) {
  const std::string where =
      "robot " + std::to_string(robot_) + " sensors for keyframe " + std::to_string(input.keyframe);
  if (input.keyframe < next_input_keyframe_) {
    ++replayed_sensors_;
    return Status::ok();
  }
  if (input.keyframe != next_input_keyframe_) {
    return invalid_argument(where + ": expected keyframe " + std::to_string(next_input_keyframe_));
  }
  if (input.initial_state.has_value() != (input.keyframe == 0) ||
      input.imu.empty() == (input.keyframe != 0)) {
    return invalid_argument(where +
                            ": the first keyframe has the prior mean and no IMU, later ones IMU");
  }
  for (const MutualObservation& m : input.mutual) {
    const auto other = replica_->slot(m.other_robot);
    if (!other || *other <= *replica_->slot(robot_)) {
      return invalid_argument(where + ": a mutual observation of robot " +
                              std::to_string(m.other_robot) +
                              ", which is not later in the team order");
    }
  }
  ++next_input_keyframe_;
  pending_.push_back(std::move(input));
  return Status::ok();
}

Status RobotEstimator::restore(const std::vector<msg::MeasurementBatch>& journal) {
  if (next_seq_ != 0 || !pending_.empty()) {
    return invalid_argument("robot " + std::to_string(robot_) +
                            ": a journal is restored before anything else");
  }
  for (const msg::MeasurementBatch& b : journal) {
    if (b.robot_id != robot_ || b.seq != next_seq_ ||
        static_cast<int>(b.keyframe) != next_input_keyframe_) {
      return invalid_argument("robot " + std::to_string(robot_) + "'s journal: batch of robot " +
                              std::to_string(b.robot_id) + " seq " + std::to_string(b.seq) +
                              " keyframe " + std::to_string(b.keyframe) + " where seq " +
                              std::to_string(next_seq_) + " keyframe " +
                              std::to_string(next_input_keyframe_) + " was due");
    }
    if (Status s = on_batch(b); !s) return s.with_context("restoring the journal");
    ++next_seq_;
    ++next_input_keyframe_;
    stamps_.push_back(b.stamp);
  }
  return Status::ok();
}

Status RobotEstimator::on_batch(const msg::MeasurementBatch& batch) {
  if (Status s = replica_->offer(batch); !s) return s;
  auto fused = replica_->advance();
  if (!fused) return fused.status().with_context("robot " + std::to_string(robot_) + "'s replica");
  return Status::ok();
}

Result<msg::MeasurementBatch> RobotEstimator::make_batch(const RobotSensorInput& in) const {
  msg::MeasurementBatch b;
  b.robot_id = robot_;
  b.incarnation = incarnation_;
  b.seq = next_seq_;
  b.keyframe = static_cast<std::uint32_t>(in.keyframe);
  b.stamp = in.stamp;
  if (in.initial_state) {
    b.has_initial_state = true;
    b.initial_state.R_WB = in.initial_state->R_WB;
    b.initial_state.p_WB = in.initial_state->p_WB;
    b.initial_state.v_WB = in.initial_state->v_WB;
  } else {
    // With the estimate every replica has now (the lockstep order).
    auto pim = replica_->estimator().preintegrate(robot_, in.imu);
    if (!pim) return pim.status();
    b.has_imu = true;
    b.imu = to_message(*pim);
    if (!replica_->options().smoother.incremental) {
      // Batch mode re-integrates after calibration moves: send the samples.
      for (const auto& s : in.imu) b.raw_imu.push_back({s(6), s.head<3>(), s.segment<3>(3)});
    }
  }
  for (const Observation& o : in.observations) b.observations.push_back({o.landmark_id, o.uv});
  for (const MutualObservation& m : in.mutual) {
    msg::RelativePose r;
    r.other_robot_id = m.other_robot;
    r.other_keyframe = static_cast<std::uint32_t>(in.keyframe);
    r.p_AB = m.p_AB;
    r.R_AB = m.R_AB;
    r.covariance = m.sigmas.array().square().matrix().asDiagonal();
    b.relative_poses.push_back(r);
  }
  return b;
}

Result<std::optional<msg::MeasurementBatch>> RobotEstimator::poll() {
  // Lockstep: when the replica is due to fuse this robot's keyframe; live:
  // as soon as its previous keyframe is fused.
  const bool due = !pending_.empty() &&
                   (replica_->options().live
                        ? replica_->next_keyframe_of(robot_) == pending_.front().keyframe
                        : replica_->robot_due() == robot_ &&
                              replica_->keyframe_due() == pending_.front().keyframe);
  if (!due) return std::optional<msg::MeasurementBatch>();
  auto batch = make_batch(pending_.front());
  if (!batch) {
    return batch.status().with_context("robot " + std::to_string(robot_) + " keyframe " +
                                       std::to_string(pending_.front().keyframe));
  }
  if (Status s = on_batch(*batch); !s) return s;
  ++next_seq_;
  stamps_.push_back(pending_.front().stamp);
  pending_.pop_front();
  return std::optional<msg::MeasurementBatch>(std::move(*batch));
}

int RobotEstimator::belief_keyframes() const {
  return replica_->options().live ? replica_->next_keyframe_of(robot_)
                                  : replica_->keyframes_complete();
}

Result<msg::Belief> RobotEstimator::belief() const {
  const int k = belief_keyframes() - 1;
  if (k < 0) return invalid_argument("robot " + std::to_string(robot_) + ": no keyframe fused yet");
  const auto& team = replica_->options().robots;
  // Every robot's newest fused keyframe (lockstep: all the same).
  const auto newest = [&](std::uint32_t robot) {
    return replica_->options().live ? replica_->next_keyframe_of(robot) - 1 : k;
  };
  // The whole team's [x, c] in team order, as the planner's marginal: the
  // blocks are the same numbers every replica computes. Live: robots with
  // no keyframe fused yet are left out.
  std::vector<Key> keys;
  std::vector<std::size_t> members;  // team slots in `keys`
  for (std::size_t i = 0; i < team.size(); ++i) {
    if (newest(team[i].robot) < 0) continue;
    const auto kf = static_cast<std::uint64_t>(newest(team[i].robot));
    keys.push_back(Key::nav_state(team[i].robot, kf));
    keys.push_back(Key::calibration(team[i].robot, kf));
    members.push_back(i);
  }
  auto joint = replica_->estimator().joint_marginal(keys);
  if (!joint) return joint.status().with_context("belief of robot " + std::to_string(robot_));
  const std::size_t own = static_cast<std::size_t>(
      std::find(members.begin(), members.end(), *replica_->slot(robot_)) - members.begin());
  const TeamEstimator& e = replica_->estimator();
  const auto x = std::get<NavState>(e.estimate(keys[2 * own]));
  const auto c = std::get<ImuCalibration>(e.estimate(keys[2 * own + 1]));
  msg::Belief b;
  b.robot_id = robot_;
  b.seq = static_cast<std::uint64_t>(k);
  b.keyframe = static_cast<std::uint32_t>(k);
  b.stamp = stamps_.at(static_cast<std::size_t>(k));
  b.p_WB = x.p_WB;
  b.v_WB = x.v_WB;
  b.q_WB = Eigen::Quaterniond(x.R_WB);
  b.gyro_drift = c.gyro_drift;
  b.accel_bias = c.accel_bias;
  const auto o = static_cast<Eigen::Index>(15 * own);
  b.covariance = joint->block<15, 15>(o, o);
  for (std::size_t i = 0; i < members.size(); ++i) {
    if (i == own) continue;
    msg::CrossCovariance cross;
    cross.other_robot_id = team[members[i]].robot;
    cross.other_keyframe = static_cast<std::uint32_t>(newest(cross.other_robot_id));
    cross.block = joint->block<15, 15>(o, static_cast<Eigen::Index>(15 * i));
    b.cross.push_back(cross);
  }
  b.digest = replica_->digest();
  return b;
}

}  // namespace cobsp::estimation
