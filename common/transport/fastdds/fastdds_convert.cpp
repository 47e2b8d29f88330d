#include "transport/fastdds/fastdds_convert.hpp"

#include "msg/limits.hpp"
#include "transport/convert_util.hpp"

namespace cobsp::transport::fastdds {
namespace {

using convert::copy_in;
using convert::copy_in_exact;
using convert::copy_out;
using convert::quaternion_in;
using convert::quaternion_out;

template <class Derived>
void matrix_out(const Eigen::DenseBase<Derived>& m, std::vector<double>& seq) {
  seq.resize(m.size());
  copy_out(m, seq.data());
}

template <class Derived>
Status matrix_in(const std::vector<double>& seq, Eigen::DenseBase<Derived>& m, const char* what) {
  return copy_in_exact(seq.data(), seq.size(), m, what);
}

void observation_out(const msg::LandmarkObservation& in, idl::LandmarkObservation& out) {
  out.landmark_id(in.landmark_id);
  out.u(in.uv.x());
  out.v(in.uv.y());
}

msg::LandmarkObservation observation_in(const idl::LandmarkObservation& in) {
  msg::LandmarkObservation out;
  out.landmark_id = in.landmark_id();
  out.uv = {in.u(), in.v()};
  return out;
}

void raw_imu_out(const std::vector<msg::ImuIncrement>& in, std::vector<idl::ImuIncrement>& out) {
  out.resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    out[i].dt(in[i].dt);
    copy_out(in[i].specific_force_B, out[i].specific_force_B().data());
    copy_out(in[i].angular_rate_B, out[i].angular_rate_B().data());
  }
}

std::vector<msg::ImuIncrement> raw_imu_in(const std::vector<idl::ImuIncrement>& in) {
  std::vector<msg::ImuIncrement> out(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    out[i].dt = in[i].dt();
    copy_in(in[i].specific_force_B().data(), out[i].specific_force_B);
    copy_in(in[i].angular_rate_B().data(), out[i].angular_rate_B);
  }
  return out;
}

void initial_state_out(const msg::InitialState& in, idl::InitialState& out) {
  copy_out(in.R_WB, out.R_WB().data());
  copy_out(in.p_WB, out.p_WB().data());
  copy_out(in.v_WB, out.v_WB().data());
}

msg::InitialState initial_state_in(const idl::InitialState& in) {
  msg::InitialState out;
  copy_in(in.R_WB().data(), out.R_WB);
  copy_in(in.p_WB().data(), out.p_WB);
  copy_in(in.v_WB().data(), out.v_WB);
  return out;
}

}  // namespace

void to_idl(const msg::Belief& in, idl::Belief& out) {
  out.robot_id(in.robot_id);
  out.seq(in.seq);
  out.stamp(in.stamp);
  out.keyframe(in.keyframe);
  copy_out(in.p_WB, out.p_WB().data());
  copy_out(in.v_WB, out.v_WB().data());
  quaternion_out(in.q_WB, out.q_WB().data());
  copy_out(in.gyro_drift, out.gyro_drift().data());
  copy_out(in.accel_bias, out.accel_bias().data());
  matrix_out(in.covariance, out.covariance());
  out.cross().resize(in.cross.size());
  for (std::size_t i = 0; i < in.cross.size(); ++i) {
    idl::CrossCovariance& c = out.cross()[i];
    c.other_robot_id(in.cross[i].other_robot_id);
    c.other_keyframe(in.cross[i].other_keyframe);
    matrix_out(in.cross[i].block, c.block());
  }
  out.health(static_cast<idl::EstimatorHealth>(in.health));
  out.digest(in.digest);
}

Result<msg::Belief> from_idl(const idl::Belief& in) {
  msg::Belief out;
  out.robot_id = in.robot_id();
  out.seq = in.seq();
  out.stamp = in.stamp();
  out.keyframe = in.keyframe();
  copy_in(in.p_WB().data(), out.p_WB);
  copy_in(in.v_WB().data(), out.v_WB);
  out.q_WB = quaternion_in(in.q_WB().data());
  copy_in(in.gyro_drift().data(), out.gyro_drift);
  copy_in(in.accel_bias().data(), out.accel_bias);
  if (Status s = matrix_in(in.covariance(), out.covariance, "Belief.covariance"); !s) {
    return s;
  }
  out.cross.resize(in.cross().size());
  for (std::size_t i = 0; i < in.cross().size(); ++i) {
    const idl::CrossCovariance& c = in.cross()[i];
    out.cross[i].other_robot_id = c.other_robot_id();
    out.cross[i].other_keyframe = c.other_keyframe();
    if (Status s = matrix_in(c.block(), out.cross[i].block, "Belief.cross.block"); !s) {
      return s.with_context("Belief.cross[" + std::to_string(i) + "]");
    }
  }
  auto health = convert::enum_in<msg::EstimatorHealth>(static_cast<std::uint32_t>(in.health()),
                                                       msg::kEstimatorHealthCount, "Belief.health");
  if (!health) return health.status();
  out.health = *health;
  out.digest = in.digest();
  return out;
}

void to_idl(const msg::MeasurementBatch& in, idl::MeasurementBatch& out) {
  out.robot_id(in.robot_id);
  out.incarnation(in.incarnation);
  out.seq(in.seq);
  out.keyframe(in.keyframe);
  out.stamp(in.stamp);
  out.has_initial_state(in.has_initial_state);
  initial_state_out(in.initial_state, out.initial_state());
  out.has_imu(in.has_imu);
  idl::PreintegratedImu& imu = out.imu();
  imu.delta_t(in.imu.delta_t);
  copy_out(in.imu.delta_theta, imu.delta_theta().data());
  copy_out(in.imu.delta_p, imu.delta_p().data());
  copy_out(in.imu.delta_v, imu.delta_v().data());
  matrix_out(in.imu.covariance, imu.covariance());
  copy_out(in.imu.lin_gyro_drift, imu.lin_gyro_drift().data());
  copy_out(in.imu.lin_accel_bias, imu.lin_accel_bias().data());
  matrix_out(in.imu.bias_jacobian, imu.bias_jacobian());
  raw_imu_out(in.raw_imu, out.raw_imu());
  out.observations().resize(in.observations.size());
  for (std::size_t i = 0; i < in.observations.size(); ++i) {
    observation_out(in.observations[i], out.observations()[i]);
  }
  out.relative_poses().resize(in.relative_poses.size());
  for (std::size_t i = 0; i < in.relative_poses.size(); ++i) {
    const msg::RelativePose& r = in.relative_poses[i];
    idl::RelativePose& o = out.relative_poses()[i];
    o.other_robot_id(r.other_robot_id);
    o.other_keyframe(r.other_keyframe);
    copy_out(r.p_AB, o.p_AB().data());
    copy_out(r.R_AB, o.R_AB().data());
    matrix_out(r.covariance, o.covariance());
  }
}

Result<msg::MeasurementBatch> from_idl(const idl::MeasurementBatch& in) {
  msg::MeasurementBatch out;
  out.robot_id = in.robot_id();
  out.incarnation = in.incarnation();
  out.seq = in.seq();
  out.keyframe = in.keyframe();
  out.stamp = in.stamp();
  out.has_initial_state = in.has_initial_state();
  out.initial_state = initial_state_in(in.initial_state());
  out.has_imu = in.has_imu();
  const idl::PreintegratedImu& imu = in.imu();
  out.imu.delta_t = imu.delta_t();
  copy_in(imu.delta_theta().data(), out.imu.delta_theta);
  copy_in(imu.delta_p().data(), out.imu.delta_p);
  copy_in(imu.delta_v().data(), out.imu.delta_v);
  if (Status s = matrix_in(imu.covariance(), out.imu.covariance, "MeasurementBatch.imu.covariance");
      !s) {
    return s;
  }
  copy_in(imu.lin_gyro_drift().data(), out.imu.lin_gyro_drift);
  copy_in(imu.lin_accel_bias().data(), out.imu.lin_accel_bias);
  if (Status s = matrix_in(imu.bias_jacobian(), out.imu.bias_jacobian,
                           "MeasurementBatch.imu.bias_jacobian");
      !s) {
    return s;
  }
  out.raw_imu = raw_imu_in(in.raw_imu());
  out.observations.reserve(in.observations().size());
  for (const idl::LandmarkObservation& o : in.observations()) {
    out.observations.push_back(observation_in(o));
  }
  out.relative_poses.resize(in.relative_poses().size());
  for (std::size_t i = 0; i < in.relative_poses().size(); ++i) {
    const idl::RelativePose& r = in.relative_poses()[i];
    msg::RelativePose& o = out.relative_poses[i];
    o.other_robot_id = r.other_robot_id();
    o.other_keyframe = r.other_keyframe();
    copy_in(r.p_AB().data(), o.p_AB);
    copy_in(r.R_AB().data(), o.R_AB);
    if (Status s =
            matrix_in(r.covariance(), o.covariance, "MeasurementBatch.relative_poses.covariance");
        !s) {
      return s;
    }
  }
  return out;
}

void to_idl(const msg::Plan& in, idl::Plan& out) {
  out.robot_id(in.robot_id);
  out.seq(in.seq);
  out.stamp(in.stamp);
  out.based_on_keyframe(in.based_on_keyframe);
  out.method(static_cast<idl::PlanMethod>(in.method));
  out.role(static_cast<idl::RobotRole>(in.role));
  out.waypoints().resize(in.waypoints.size());
  for (std::size_t i = 0; i < in.waypoints.size(); ++i) {
    copy_out(in.waypoints[i].p_W, out.waypoints()[i].p_W().data());
    out.waypoints()[i].stamp(in.waypoints[i].stamp);
  }
  out.expected_cost(in.expected_cost);
  out.expected_position_cov_trace(in.expected_position_cov_trace);
  out.expected_calibration_cov_trace(in.expected_calibration_cov_trace);
}

Result<msg::Plan> from_idl(const idl::Plan& in) {
  msg::Plan out;
  out.robot_id = in.robot_id();
  out.seq = in.seq();
  out.stamp = in.stamp();
  out.based_on_keyframe = in.based_on_keyframe();
  auto method = convert::enum_in<msg::PlanMethod>(static_cast<std::uint32_t>(in.method()),
                                                  msg::kPlanMethodCount, "Plan.method");
  if (!method) return method.status();
  out.method = *method;
  auto role = convert::enum_in<msg::RobotRole>(static_cast<std::uint32_t>(in.role()),
                                               msg::kRobotRoleCount, "Plan.role");
  if (!role) return role.status();
  out.role = *role;
  out.waypoints.resize(in.waypoints().size());
  for (std::size_t i = 0; i < in.waypoints().size(); ++i) {
    copy_in(in.waypoints()[i].p_W().data(), out.waypoints[i].p_W);
    out.waypoints[i].stamp = in.waypoints()[i].stamp();
  }
  out.expected_cost = in.expected_cost();
  out.expected_position_cov_trace = in.expected_position_cov_trace();
  out.expected_calibration_cov_trace = in.expected_calibration_cov_trace();
  return out;
}

void to_idl(const msg::TeamMember& in, idl::TeamMember& out) {
  out.robot_id(in.robot_id);
  out.name(in.name);
  out.role(static_cast<idl::RobotRole>(in.role));
  copy_out(in.goal_W, out.goal_W().data());
  out.speed(in.speed);
  idl::CameraModel& c = out.camera();
  c.fx(in.camera.fx);
  c.fy(in.camera.fy);
  c.cx(in.camera.cx);
  c.cy(in.camera.cy);
  c.width(in.camera.width);
  c.height(in.camera.height);
  c.pixel_sigma(in.camera.pixel_sigma);
  quaternion_out(in.camera.q_BC, c.q_BC().data());
  copy_out(in.camera.p_BC, c.p_BC().data());
  idl::ImuModel& m = out.imu();
  m.rate(in.imu.rate);
  m.accel_noise_density(in.imu.accel_noise_density);
  m.gyro_noise_density(in.imu.gyro_noise_density);
  m.accel_bias_random_walk(in.imu.accel_bias_random_walk);
  m.gyro_drift_random_walk(in.imu.gyro_drift_random_walk);
}

Result<msg::TeamMember> from_idl(const idl::TeamMember& in) {
  msg::TeamMember out;
  out.robot_id = in.robot_id();
  out.name = in.name().to_string();
  auto role = convert::enum_in<msg::RobotRole>(static_cast<std::uint32_t>(in.role()),
                                               msg::kRobotRoleCount, "TeamMember.role");
  if (!role) return role.status();
  out.role = *role;
  copy_in(in.goal_W().data(), out.goal_W);
  out.speed = in.speed();
  const idl::CameraModel& c = in.camera();
  out.camera.fx = c.fx();
  out.camera.fy = c.fy();
  out.camera.cx = c.cx();
  out.camera.cy = c.cy();
  out.camera.width = c.width();
  out.camera.height = c.height();
  out.camera.pixel_sigma = c.pixel_sigma();
  out.camera.q_BC = quaternion_in(c.q_BC().data());
  copy_in(c.p_BC().data(), out.camera.p_BC);
  const idl::ImuModel& m = in.imu();
  out.imu.rate = m.rate();
  out.imu.accel_noise_density = m.accel_noise_density();
  out.imu.gyro_noise_density = m.gyro_noise_density();
  out.imu.accel_bias_random_walk = m.accel_bias_random_walk();
  out.imu.gyro_drift_random_walk = m.gyro_drift_random_walk();
  return out;
}

void to_idl(const msg::KnownRegion& in, idl::KnownRegion& out) {
  out.region_id(in.region_id);
  out.name(in.name);
  out.prior_sigma(in.prior_sigma);
  out.landmarks().resize(in.landmarks.size());
  for (std::size_t i = 0; i < in.landmarks.size(); ++i) {
    out.landmarks()[i].landmark_id(in.landmarks[i].landmark_id);
    copy_out(in.landmarks[i].p_W, out.landmarks()[i].p_W().data());
  }
}

Result<msg::KnownRegion> from_idl(const idl::KnownRegion& in) {
  msg::KnownRegion out;
  out.region_id = in.region_id();
  out.name = in.name().to_string();
  out.prior_sigma = in.prior_sigma();
  out.landmarks.resize(in.landmarks().size());
  for (std::size_t i = 0; i < in.landmarks().size(); ++i) {
    out.landmarks[i].landmark_id = in.landmarks()[i].landmark_id();
    copy_in(in.landmarks()[i].p_W().data(), out.landmarks[i].p_W);
  }
  return out;
}

void to_idl(const msg::ImuSamples& in, idl::ImuSamples& out) {
  out.robot_id(in.robot_id);
  out.seq(in.seq);
  out.samples().resize(in.samples.size());
  for (std::size_t i = 0; i < in.samples.size(); ++i) {
    idl::ImuSample& o = out.samples()[i];
    o.stamp(in.samples[i].stamp);
    copy_out(in.samples[i].specific_force_B, o.specific_force_B().data());
    copy_out(in.samples[i].angular_rate_B, o.angular_rate_B().data());
  }
}

Result<msg::ImuSamples> from_idl(const idl::ImuSamples& in) {
  msg::ImuSamples out;
  out.robot_id = in.robot_id();
  out.seq = in.seq();
  out.samples.resize(in.samples().size());
  for (std::size_t i = 0; i < in.samples().size(); ++i) {
    const idl::ImuSample& s = in.samples()[i];
    out.samples[i].stamp = s.stamp();
    copy_in(s.specific_force_B().data(), out.samples[i].specific_force_B);
    copy_in(s.angular_rate_B().data(), out.samples[i].angular_rate_B);
  }
  return out;
}

void to_idl(const msg::CameraFrame& in, idl::CameraFrame& out) {
  out.robot_id(in.robot_id);
  out.seq(in.seq);
  out.stamp(in.stamp);
  out.features().resize(in.features.size());
  for (std::size_t i = 0; i < in.features.size(); ++i) {
    observation_out(in.features[i], out.features()[i]);
  }
}

Result<msg::CameraFrame> from_idl(const idl::CameraFrame& in) {
  msg::CameraFrame out;
  out.robot_id = in.robot_id();
  out.seq = in.seq();
  out.stamp = in.stamp();
  out.features.reserve(in.features().size());
  for (const idl::LandmarkObservation& o : in.features()) {
    out.features.push_back(observation_in(o));
  }
  return out;
}

void to_idl(const msg::SensorFrame& in, idl::SensorFrame& out) {
  out.robot_id(in.robot_id);
  out.seq(in.seq);
  out.keyframe(in.keyframe);
  out.stamp(in.stamp);
  out.has_initial_state(in.has_initial_state);
  initial_state_out(in.initial_state, out.initial_state());
  raw_imu_out(in.imu, out.imu());
  out.observations().resize(in.observations.size());
  for (std::size_t i = 0; i < in.observations.size(); ++i) {
    observation_out(in.observations[i], out.observations()[i]);
  }
  out.mutual().resize(in.mutual.size());
  for (std::size_t i = 0; i < in.mutual.size(); ++i) {
    idl::MutualObservation& o = out.mutual()[i];
    o.other_robot_id(in.mutual[i].other_robot_id);
    copy_out(in.mutual[i].p_AB, o.p_AB().data());
    copy_out(in.mutual[i].R_AB, o.R_AB().data());
    copy_out(in.mutual[i].sigmas, o.sigmas().data());
  }
}

Result<msg::SensorFrame> from_idl(const idl::SensorFrame& in) {
  msg::SensorFrame out;
  out.robot_id = in.robot_id();
  out.seq = in.seq();
  out.keyframe = in.keyframe();
  out.stamp = in.stamp();
  out.has_initial_state = in.has_initial_state();
  out.initial_state = initial_state_in(in.initial_state());
  out.imu = raw_imu_in(in.imu());
  out.observations.reserve(in.observations().size());
  for (const idl::LandmarkObservation& o : in.observations()) {
    out.observations.push_back(observation_in(o));
  }
  out.mutual.resize(in.mutual().size());
  for (std::size_t i = 0; i < in.mutual().size(); ++i) {
    const idl::MutualObservation& m = in.mutual()[i];
    out.mutual[i].other_robot_id = m.other_robot_id();
    copy_in(m.p_AB().data(), out.mutual[i].p_AB);
    copy_in(m.R_AB().data(), out.mutual[i].R_AB);
    copy_in(m.sigmas().data(), out.mutual[i].sigmas);
  }
  return out;
}

void to_idl(const msg::TeamDecision& in, idl::TeamDecision& out) {
  out.planner_id(in.planner_id);
  out.seq(in.seq);
  out.keyframe(in.keyframe);
  out.arrived(in.arrived);
  out.routes().resize(in.routes.size());
  for (std::size_t i = 0; i < in.routes.size(); ++i) {
    const msg::RouteCommand& r = in.routes[i];
    idl::RouteCommand& o = out.routes()[i];
    o.robot_id(r.robot_id);
    o.keyframe(r.keyframe);
    o.waypoints().resize(r.waypoints.size());
    for (std::size_t n = 0; n < r.waypoints.size(); ++n) {
      copy_out(r.waypoints[n], o.waypoints()[n].xy().data());
    }
    copy_out(r.p_estimate, o.p_estimate().data());
  }
  out.mission_over(in.mission_over);
  out.has_plan(in.has_plan);
  out.plan_record(in.plan_record);
}

Result<msg::TeamDecision> from_idl(const idl::TeamDecision& in) {
  msg::TeamDecision out;
  out.planner_id = in.planner_id();
  out.seq = in.seq();
  out.keyframe = in.keyframe();
  out.arrived = in.arrived();
  out.routes.resize(in.routes().size());
  for (std::size_t i = 0; i < in.routes().size(); ++i) {
    const idl::RouteCommand& r = in.routes()[i];
    msg::RouteCommand& o = out.routes[i];
    o.robot_id = r.robot_id();
    o.keyframe = r.keyframe();
    o.waypoints.resize(r.waypoints().size());
    for (std::size_t n = 0; n < r.waypoints().size(); ++n) {
      copy_in(r.waypoints()[n].xy().data(), o.waypoints[n]);
    }
    copy_in(r.p_estimate().data(), o.p_estimate);
  }
  out.mission_over = in.mission_over();
  out.has_plan = in.has_plan();
  out.plan_record = in.plan_record();
  return out;
}

void to_idl(const msg::RepairRequest& in, idl::RepairRequest& out) {
  out.requester_id(in.requester_id);
  out.seq(in.seq);
  out.robot_id(in.robot_id);
  out.first_keyframe(in.first_keyframe);
  out.last_keyframe(in.last_keyframe);
  out.attempt(in.attempt);
  out.requester(in.requester);  // validated: fits
}

void to_idl(const msg::GroundTruth& in, idl::GroundTruth& out) {
  out.robot_id(in.robot_id);
  out.seq(in.seq);
  out.keyframe(in.keyframe);
  out.stamp(in.stamp);
  initial_state_out(in.state, out.state());
  copy_out(in.gyro_drift, out.gyro_drift().data());
  copy_out(in.accel_bias, out.accel_bias().data());
}

Result<msg::GroundTruth> from_idl(const idl::GroundTruth& in) {
  msg::GroundTruth out;
  out.robot_id = in.robot_id();
  out.seq = in.seq();
  out.keyframe = in.keyframe();
  out.stamp = in.stamp();
  out.state = initial_state_in(in.state());
  copy_in(in.gyro_drift().data(), out.gyro_drift);
  copy_in(in.accel_bias().data(), out.accel_bias);
  return out;
}

Result<msg::RepairRequest> from_idl(const idl::RepairRequest& in) {
  msg::RepairRequest out;
  out.requester_id = in.requester_id();
  out.seq = in.seq();
  out.robot_id = in.robot_id();
  out.first_keyframe = in.first_keyframe();
  out.last_keyframe = in.last_keyframe();
  out.attempt = in.attempt();
  out.requester = in.requester().to_string();
  return out;
}

}  // namespace cobsp::transport::fastdds
