#include "estimation/team_replica.hpp"

#include <algorithm>
#include <set>

#include "msg/digest.hpp"
#include "msg/validate.hpp"

namespace cobsp::estimation {

Status TeamReplicaOptions::validate() const {
  if (robots.empty()) return invalid_argument("TeamReplicaOptions: the team has no robots");
  std::set<std::uint32_t> ids;
  for (const RobotOptions& r : robots) {
    if (Status s = r.validate(); !s) return s.with_context("TeamReplicaOptions.robots");
    if (!ids.insert(r.robot).second) {
      return invalid_argument("TeamReplicaOptions: robot " + std::to_string(r.robot) +
                              " is listed twice");
    }
  }
  return smoother.validate();
}

msg::PreintegratedImu to_message(const imu::PreintegratedImu& pim) {
  msg::PreintegratedImu m;
  m.delta_t = pim.delta_t();
  m.delta_theta = pim.theta();
  m.delta_p = pim.delta_p();
  m.delta_v = pim.delta_v();
  m.covariance = pim.combined_covariance();
  m.lin_gyro_drift = pim.bias_hat().gyro_drift;
  m.lin_accel_bias = pim.bias_hat().accel_bias;
  m.bias_jacobian = pim.bias_jacobian();
  return m;
}

imu::PreintegratedImu from_message(const msg::PreintegratedImu& m, const imu::ImuNoise& noise) {
  imu::Vector9 delta;
  delta << m.delta_theta, m.delta_p, m.delta_v;
  return imu::PreintegratedImu::from_combined_measurement(
      noise, geometry::ImuCalibration{m.lin_gyro_drift, m.lin_accel_bias}, m.delta_t, delta,
      m.bias_jacobian, m.covariance);
}

Result<graph::NoiseModel> relative_pose_noise(const msg::Matrix6& covariance) {
  const Eigen::Matrix<double, 6, 6> c = covariance;
  if (c.isDiagonal(0.0) && (c.diagonal().array() > 0).all() && c.allFinite()) {
    return graph::NoiseModel::from_sigmas(c.diagonal().cwiseSqrt());
  }
  return graph::NoiseModel::from_covariance(c);
}

Result<TeamReplica> TeamReplica::create(TeamReplicaOptions options) {
  if (Status s = options.validate(); !s) return s;
  TeamReplica r;
  r.estimator_ = std::make_unique<TeamEstimator>(options.smoother, options.landmarks);
  r.options_ = std::move(options);
  r.next_of_.assign(r.options_.robots.size(), 0);
  return r;
}

int TeamReplica::next_keyframe_of(std::uint32_t robot) const {
  const std::optional<std::size_t> s = slot(robot);
  if (!s) return -1;
  if (options_.live) return next_of_[*s];
  return next_keyframe_ + (*s < next_robot_ ? 1 : 0);
}

std::optional<std::size_t> TeamReplica::slot(std::uint32_t robot) const {
  for (std::size_t i = 0; i < options_.robots.size(); ++i) {
    if (options_.robots[i].robot == robot) return i;
  }
  return std::nullopt;
}

Status TeamReplica::offer(const msg::MeasurementBatch& batch) {
  const std::string what = "batch of robot " + std::to_string(batch.robot_id) + " seq " +
                           std::to_string(batch.seq) + " (keyframe " +
                           std::to_string(batch.keyframe) + ")";
  const auto refuse = [&](const std::string& why) {
    ++counters_.refused;
    return invalid_argument(what + " refused: " + why);
  };
  if (Status s = msg::validate(batch); !s) return refuse(s.message());
  // Fusion needs a noise model from it (positive definite, not only semi-):
  // refused now, not held where it would fail every fusion after.
  if (!batch.has_initial_state) {
    if (auto n = graph::NoiseModel::from_covariance(batch.imu.covariance); !n) {
      return refuse("imu.covariance cannot weigh an IMU factor: " + n.status().message());
    }
  }
  const std::optional<std::size_t> robot_slot = slot(batch.robot_id);
  if (!robot_slot) return refuse("robot " + std::to_string(batch.robot_id) + " is not in the team");
  for (const msg::RelativePose& r : batch.relative_poses) {
    if (!slot(r.other_robot_id)) {
      return refuse("a relative pose names robot " + std::to_string(r.other_robot_id) +
                    ", not in the team");
    }
  }
  const std::uint64_t d = msg::digest(batch);
  if (auto it = digests_.find({batch.robot_id, batch.seq}); it != digests_.end()) {
    if (it->second == d) {
      ++counters_.duplicates;
      return Status::ok();
    }
    return refuse("a different batch with this robot and seq is already held");
  }
  const bool fused = static_cast<int>(batch.keyframe) < next_keyframe_of(batch.robot_id);
  if (fused) return refuse("this robot's keyframe was fused already");
  if (held_.count({batch.robot_id, batch.keyframe})) {
    return refuse("another batch of this robot's keyframe is waiting to be fused");
  }
  digests_[{batch.robot_id, batch.seq}] = d;
  held_[{batch.robot_id, batch.keyframe}] = batch;
  newest_held_ = std::max(newest_held_, static_cast<int>(batch.keyframe));
  return Status::ok();
}

const msg::MeasurementBatch* TeamReplica::held(std::uint32_t robot, std::uint32_t keyframe) const {
  const auto it = held_.find({robot, keyframe});
  return it == held_.end() ? nullptr : &it->second;
}

Result<int> TeamReplica::advance() {
  if (options_.live) return advance_live();
  int fused = 0;
  const std::size_t n = options_.robots.size();
  while (true) {
    const std::uint32_t robot = options_.robots[next_robot_].robot;
    const auto it = held_.find({robot, static_cast<std::uint32_t>(next_keyframe_)});
    if (it == held_.end()) break;
    if (Status s = fuse_measurements(it->second); !s) return s;
    digest_ = msg::digest_chain(digest_, digests_.at({robot, it->second.seq}));
    ++counters_.fused;
    ++fused;
    if (++next_robot_ < n) continue;
    // Every robot's keyframe is in: the relative poses, then the solve.
    for (const RobotOptions& r : options_.robots) {
      const auto& b = held_.at({r.robot, static_cast<std::uint32_t>(next_keyframe_)});
      if (Status s = fuse_relative_poses(b); !s) return s;
    }
    if (Status s = finish_keyframe(next_keyframe_); !s) return s;
    next_robot_ = 0;
    ++next_keyframe_;
  }
  return fused;
}

Result<int> TeamReplica::advance_live() {
  int fused = 0;
  const auto fused_at = [&](std::uint32_t robot, std::uint32_t keyframe) {
    return static_cast<int>(keyframe) < next_of_[*slot(robot)];
  };
  for (bool progressed = true; progressed;) {
    progressed = false;
    for (std::size_t i = 0; i < options_.robots.size(); ++i) {
      const std::uint32_t robot = options_.robots[i].robot;
      for (auto it = held_.find({robot, static_cast<std::uint32_t>(next_of_[i])});
           it != held_.end(); it = held_.find({robot, static_cast<std::uint32_t>(next_of_[i])})) {
        if (Status s = fuse_measurements(it->second); !s) return s;
        // A sum: the same batches give the same digest in any order.
        digest_ += msg::digest_chain(0, digests_.at({robot, it->second.seq}));
        ++counters_.fused;
        ++fused;
        ++next_of_[i];
        if (!it->second.relative_poses.empty()) relative_pending_.insert(it->first);
        progressed = true;
      }
    }
    for (auto p = relative_pending_.begin(); p != relative_pending_.end();) {
      const msg::MeasurementBatch& b = held_.at(*p);
      bool ready = true;
      for (const msg::RelativePose& r : b.relative_poses) {
        ready = ready && fused_at(r.other_robot_id, r.other_keyframe);
      }
      if (!ready) {
        ++p;
        continue;
      }
      if (Status s = fuse_relative_poses(b); !s) return s;
      p = relative_pending_.erase(p);
      progressed = true;
    }
  }
  // The complete prefix: every robot past it, no relative pose waiting in it.
  while (true) {
    bool done = true;
    for (int next : next_of_) done = done && next > complete_;
    for (const auto& [robot, keyframe] : relative_pending_) {
      done = done && static_cast<int>(keyframe) != complete_;
    }
    if (!done) break;
    if (Status s = finish_keyframe(complete_); !s) return s;
    ++complete_;
  }
  return fused;
}

Status TeamReplica::fuse_measurements(const msg::MeasurementBatch& b) {
  const RobotOptions& robot = options_.robots[*slot(b.robot_id)];
  std::vector<Observation> observations;
  observations.reserve(b.observations.size());
  for (const msg::LandmarkObservation& o : b.observations) {
    observations.push_back({o.landmark_id, o.uv});
  }
  Status s;
  if (b.has_initial_state) {
    geometry::NavState x0;
    x0.R_WB = b.initial_state.R_WB;
    x0.p_WB = b.initial_state.p_WB;
    x0.v_WB = b.initial_state.v_WB;
    s = estimator_->add_robot(robot, x0, observations);
  } else {
    RawImuSamples raw;
    raw.reserve(b.raw_imu.size());
    for (const msg::ImuIncrement& m : b.raw_imu) {
      Eigen::Matrix<double, 7, 1> v;
      v << m.specific_force_B, m.angular_rate_B, m.dt;
      raw.push_back(v);
    }
    s = estimator_->add_keyframe(b.robot_id, from_message(b.imu, robot.imu), observations,
                                 std::move(raw));
  }
  if (!s) {
    return s.with_context("robot " + std::to_string(b.robot_id) + ", keyframe " +
                          std::to_string(b.keyframe));
  }
  return Status::ok();
}

Status TeamReplica::fuse_relative_poses(const msg::MeasurementBatch& b) {
  for (const msg::RelativePose& r : b.relative_poses) {
    auto noise = relative_pose_noise(r.covariance);
    if (!noise) return noise.status().with_context("relative pose");
    if (Status s = estimator_->add_relative_pose(
            b.robot_id, static_cast<int>(b.keyframe), r.other_robot_id,
            static_cast<int>(r.other_keyframe), r.p_AB, r.R_AB, *noise);
        !s) {
      return s.with_context("mutual observation at keyframe " + std::to_string(b.keyframe));
    }
  }
  return Status::ok();
}

Status TeamReplica::finish_keyframe(int keyframe) {
  // Batch mode: a solve, then re-integration (as passive runs do).
  return options_.smoother.incremental ? Status::ok() : estimator_->solve_keyframe(keyframe);
}

}  // namespace cobsp::estimation
