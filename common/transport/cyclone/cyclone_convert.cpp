#include "transport/cyclone/cyclone_convert.hpp"

#include <cstring>

#include "msg/limits.hpp"
#include "transport/convert_util.hpp"

namespace cobsp::transport::cyclone {
namespace {

using convert::copy_in;
using convert::copy_in_exact;
using convert::copy_out;
using convert::quaternion_in;
using convert::quaternion_out;

static_assert(sizeof(cobsp_idl_TeamMember::name) == msg::kMaxNameLength + 1,
              "IDL string bound differs from msg::kMaxNameLength");

template <class Seq, class Elem>
void borrow(Seq& seq, Elem* data, std::size_t length) {
  seq._maximum = static_cast<std::uint32_t>(length);
  seq._length = static_cast<std::uint32_t>(length);
  seq._buffer = data;
  seq._release = false;
}

// dds_write only reads the sample; the const_cast lends it the matrix.
template <class Derived>
void borrow_matrix(dds_sequence_double& seq, const Eigen::DenseBase<Derived>& m) {
  borrow(seq, const_cast<double*>(m.derived().data()), static_cast<std::size_t>(m.size()));
}

template <class Derived>
Status matrix_in(const dds_sequence_double& seq, Eigen::DenseBase<Derived>& m, const char* what) {
  return copy_in_exact(seq._buffer, seq._length, m, what);
}

template <std::size_t N>
void name_out(const std::string& in, char (&out)[N]) {
  const std::size_t n = std::min(in.size(), N - 1);  // validated before
  std::memcpy(out, in.data(), n);
  out[n] = '\0';
}

template <std::size_t N>
std::string name_in(const char (&in)[N]) {
  return std::string(in, strnlen(in, N));
}

void observation_out(const msg::LandmarkObservation& in, cobsp_idl_LandmarkObservation& out) {
  out.landmark_id = in.landmark_id;
  out.u = in.uv.x();
  out.v = in.uv.y();
}

template <class Seq>
std::vector<msg::LandmarkObservation> observations_in(const Seq& seq) {
  std::vector<msg::LandmarkObservation> out(seq._length);
  for (std::uint32_t i = 0; i < seq._length; ++i) {
    out[i].landmark_id = seq._buffer[i].landmark_id;
    out[i].uv = {seq._buffer[i].u, seq._buffer[i].v};
  }
  return out;
}

template <class Seq>
void raw_imu_out(const std::vector<msg::ImuIncrement>& in, std::vector<cobsp_idl_ImuIncrement>& scratch,
                 Seq& out) {
  scratch.resize(in.size());
  for (std::size_t i = 0; i < in.size(); ++i) {
    scratch[i].dt = in[i].dt;
    copy_out(in[i].specific_force_B, scratch[i].specific_force_B);
    copy_out(in[i].angular_rate_B, scratch[i].angular_rate_B);
  }
  borrow(out, scratch.data(), scratch.size());
}

template <class Seq>
std::vector<msg::ImuIncrement> raw_imu_in(const Seq& seq) {
  std::vector<msg::ImuIncrement> out(seq._length);
  for (std::uint32_t i = 0; i < seq._length; ++i) {
    out[i].dt = seq._buffer[i].dt;
    copy_in(seq._buffer[i].specific_force_B, out[i].specific_force_B);
    copy_in(seq._buffer[i].angular_rate_B, out[i].angular_rate_B);
  }
  return out;
}

void initial_state_out(const msg::InitialState& in, cobsp_idl_InitialState& out) {
  copy_out(in.R_WB, out.R_WB);
  copy_out(in.p_WB, out.p_WB);
  copy_out(in.v_WB, out.v_WB);
}

msg::InitialState initial_state_in(const cobsp_idl_InitialState& in) {
  msg::InitialState out;
  copy_in(in.R_WB, out.R_WB);
  copy_in(in.p_WB, out.p_WB);
  copy_in(in.v_WB, out.v_WB);
  return out;
}

}  // namespace

void to_idl(const msg::Belief& in, cobsp_idl_Belief& out, Scratch& scratch) {
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.stamp = in.stamp;
  out.keyframe = in.keyframe;
  copy_out(in.p_WB, out.p_WB);
  copy_out(in.v_WB, out.v_WB);
  quaternion_out(in.q_WB, out.q_WB);
  copy_out(in.gyro_drift, out.gyro_drift);
  copy_out(in.accel_bias, out.accel_bias);
  borrow_matrix(out.covariance, in.covariance);
  scratch.cross.resize(in.cross.size());
  for (std::size_t i = 0; i < in.cross.size(); ++i) {
    scratch.cross[i].other_robot_id = in.cross[i].other_robot_id;
    scratch.cross[i].other_keyframe = in.cross[i].other_keyframe;
    borrow_matrix(scratch.cross[i].block, in.cross[i].block);
  }
  borrow(out.cross, scratch.cross.data(), scratch.cross.size());
  out.health = static_cast<cobsp_idl_EstimatorHealth>(in.health);
  out.digest = in.digest;
}

Result<msg::Belief> from_idl(const cobsp_idl_Belief& in) {
  msg::Belief out;
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.stamp = in.stamp;
  out.keyframe = in.keyframe;
  copy_in(in.p_WB, out.p_WB);
  copy_in(in.v_WB, out.v_WB);
  out.q_WB = quaternion_in(in.q_WB);
  copy_in(in.gyro_drift, out.gyro_drift);
  copy_in(in.accel_bias, out.accel_bias);
  if (Status s = matrix_in(in.covariance, out.covariance, "Belief.covariance"); !s) {
    return s;
  }
  out.cross.resize(in.cross._length);
  for (std::uint32_t i = 0; i < in.cross._length; ++i) {
    const cobsp_idl_CrossCovariance& c = in.cross._buffer[i];
    out.cross[i].other_robot_id = c.other_robot_id;
    out.cross[i].other_keyframe = c.other_keyframe;
    if (Status s = matrix_in(c.block, out.cross[i].block, "Belief.cross.block"); !s) {
      return s.with_context("Belief.cross[" + std::to_string(i) + "]");
    }
  }
  auto health = convert::enum_in<msg::EstimatorHealth>(static_cast<std::uint32_t>(in.health),
                                                       msg::kEstimatorHealthCount, "Belief.health");
  if (!health) return health.status();
  out.health = *health;
  out.digest = in.digest;
  return out;
}

void to_idl(const msg::MeasurementBatch& in, cobsp_idl_MeasurementBatch& out, Scratch& scratch) {
  out.robot_id = in.robot_id;
  out.incarnation = in.incarnation;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  out.stamp = in.stamp;
  out.has_initial_state = in.has_initial_state;
  initial_state_out(in.initial_state, out.initial_state);
  out.has_imu = in.has_imu;
  cobsp_idl_PreintegratedImu& imu = out.imu;
  imu.delta_t = in.imu.delta_t;
  copy_out(in.imu.delta_theta, imu.delta_theta);
  copy_out(in.imu.delta_p, imu.delta_p);
  copy_out(in.imu.delta_v, imu.delta_v);
  borrow_matrix(imu.covariance, in.imu.covariance);
  copy_out(in.imu.lin_gyro_drift, imu.lin_gyro_drift);
  copy_out(in.imu.lin_accel_bias, imu.lin_accel_bias);
  borrow_matrix(imu.bias_jacobian, in.imu.bias_jacobian);
  raw_imu_out(in.raw_imu, scratch.raw_imu, out.raw_imu);
  scratch.observations.resize(in.observations.size());
  for (std::size_t i = 0; i < in.observations.size(); ++i) {
    observation_out(in.observations[i], scratch.observations[i]);
  }
  borrow(out.observations, scratch.observations.data(), scratch.observations.size());
  scratch.relative_poses.resize(in.relative_poses.size());
  for (std::size_t i = 0; i < in.relative_poses.size(); ++i) {
    const msg::RelativePose& r = in.relative_poses[i];
    cobsp_idl_RelativePose& o = scratch.relative_poses[i];
    o.other_robot_id = r.other_robot_id;
    o.other_keyframe = r.other_keyframe;
    copy_out(r.p_AB, o.p_AB);
    copy_out(r.R_AB, o.R_AB);
    borrow_matrix(o.covariance, r.covariance);
  }
  borrow(out.relative_poses, scratch.relative_poses.data(), scratch.relative_poses.size());
}

Result<msg::MeasurementBatch> from_idl(const cobsp_idl_MeasurementBatch& in) {
  msg::MeasurementBatch out;
  out.robot_id = in.robot_id;
  out.incarnation = in.incarnation;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  out.stamp = in.stamp;
  out.has_initial_state = in.has_initial_state;
  out.initial_state = initial_state_in(in.initial_state);
  out.has_imu = in.has_imu;
  const cobsp_idl_PreintegratedImu& imu = in.imu;
  out.imu.delta_t = imu.delta_t;
  copy_in(imu.delta_theta, out.imu.delta_theta);
  copy_in(imu.delta_p, out.imu.delta_p);
  copy_in(imu.delta_v, out.imu.delta_v);
  if (Status s = matrix_in(imu.covariance, out.imu.covariance, "MeasurementBatch.imu.covariance");
      !s) {
    return s;
  }
  copy_in(imu.lin_gyro_drift, out.imu.lin_gyro_drift);
  copy_in(imu.lin_accel_bias, out.imu.lin_accel_bias);
  if (Status s =
          matrix_in(imu.bias_jacobian, out.imu.bias_jacobian, "MeasurementBatch.imu.bias_jacobian");
      !s) {
    return s;
  }
  out.raw_imu = raw_imu_in(in.raw_imu);
  out.observations = observations_in(in.observations);
  out.relative_poses.resize(in.relative_poses._length);
  for (std::uint32_t i = 0; i < in.relative_poses._length; ++i) {
    const cobsp_idl_RelativePose& r = in.relative_poses._buffer[i];
    msg::RelativePose& o = out.relative_poses[i];
    o.other_robot_id = r.other_robot_id;
    o.other_keyframe = r.other_keyframe;
    copy_in(r.p_AB, o.p_AB);
    copy_in(r.R_AB, o.R_AB);
    if (Status s =
            matrix_in(r.covariance, o.covariance, "MeasurementBatch.relative_poses.covariance");
        !s) {
      return s;
    }
  }
  return out;
}

void to_idl(const msg::Plan& in, cobsp_idl_Plan& out, Scratch& scratch) {
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.stamp = in.stamp;
  out.based_on_keyframe = in.based_on_keyframe;
  out.method = static_cast<cobsp_idl_PlanMethod>(in.method);
  out.role = static_cast<cobsp_idl_RobotRole>(in.role);
  scratch.waypoints.resize(in.waypoints.size());
  for (std::size_t i = 0; i < in.waypoints.size(); ++i) {
    copy_out(in.waypoints[i].p_W, scratch.waypoints[i].p_W);
    scratch.waypoints[i].stamp = in.waypoints[i].stamp;
  }
  borrow(out.waypoints, scratch.waypoints.data(), scratch.waypoints.size());
  out.expected_cost = in.expected_cost;
  out.expected_position_cov_trace = in.expected_position_cov_trace;
  out.expected_calibration_cov_trace = in.expected_calibration_cov_trace;
}

Result<msg::Plan> from_idl(const cobsp_idl_Plan& in) {
  msg::Plan out;
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.stamp = in.stamp;
  out.based_on_keyframe = in.based_on_keyframe;
  auto method = convert::enum_in<msg::PlanMethod>(static_cast<std::uint32_t>(in.method),
                                                  msg::kPlanMethodCount, "Plan.method");
  if (!method) return method.status();
  out.method = *method;
  auto role = convert::enum_in<msg::RobotRole>(static_cast<std::uint32_t>(in.role),
                                               msg::kRobotRoleCount, "Plan.role");
  if (!role) return role.status();
  out.role = *role;
  out.waypoints.resize(in.waypoints._length);
  for (std::uint32_t i = 0; i < in.waypoints._length; ++i) {
    copy_in(in.waypoints._buffer[i].p_W, out.waypoints[i].p_W);
    out.waypoints[i].stamp = in.waypoints._buffer[i].stamp;
  }
  out.expected_cost = in.expected_cost;
  out.expected_position_cov_trace = in.expected_position_cov_trace;
  out.expected_calibration_cov_trace = in.expected_calibration_cov_trace;
  return out;
}

void to_idl(const msg::TeamMember& in, cobsp_idl_TeamMember& out, Scratch&) {
  out.robot_id = in.robot_id;
  name_out(in.name, out.name);
  out.role = static_cast<cobsp_idl_RobotRole>(in.role);
  copy_out(in.goal_W, out.goal_W);
  out.speed = in.speed;
  cobsp_idl_CameraModel& c = out.camera;
  c.fx = in.camera.fx;
  c.fy = in.camera.fy;
  c.cx = in.camera.cx;
  c.cy = in.camera.cy;
  c.width = in.camera.width;
  c.height = in.camera.height;
  c.pixel_sigma = in.camera.pixel_sigma;
  quaternion_out(in.camera.q_BC, c.q_BC);
  copy_out(in.camera.p_BC, c.p_BC);
  cobsp_idl_ImuModel& m = out.imu;
  m.rate = in.imu.rate;
  m.accel_noise_density = in.imu.accel_noise_density;
  m.gyro_noise_density = in.imu.gyro_noise_density;
  m.accel_bias_random_walk = in.imu.accel_bias_random_walk;
  m.gyro_drift_random_walk = in.imu.gyro_drift_random_walk;
}

Result<msg::TeamMember> from_idl(const cobsp_idl_TeamMember& in) {
  msg::TeamMember out;
  out.robot_id = in.robot_id;
  out.name = name_in(in.name);
  auto role = convert::enum_in<msg::RobotRole>(static_cast<std::uint32_t>(in.role),
                                               msg::kRobotRoleCount, "TeamMember.role");
  if (!role) return role.status();
  out.role = *role;
  copy_in(in.goal_W, out.goal_W);
  out.speed = in.speed;
  const cobsp_idl_CameraModel& c = in.camera;
  out.camera.fx = c.fx;
  out.camera.fy = c.fy;
  out.camera.cx = c.cx;
  out.camera.cy = c.cy;
  out.camera.width = c.width;
  out.camera.height = c.height;
  out.camera.pixel_sigma = c.pixel_sigma;
  out.camera.q_BC = quaternion_in(c.q_BC);
  copy_in(c.p_BC, out.camera.p_BC);
  const cobsp_idl_ImuModel& m = in.imu;
  out.imu.rate = m.rate;
  out.imu.accel_noise_density = m.accel_noise_density;
  out.imu.gyro_noise_density = m.gyro_noise_density;
  out.imu.accel_bias_random_walk = m.accel_bias_random_walk;
  out.imu.gyro_drift_random_walk = m.gyro_drift_random_walk;
  return out;
}

void to_idl(const msg::KnownRegion& in, cobsp_idl_KnownRegion& out, Scratch& scratch) {
  out.region_id = in.region_id;
  name_out(in.name, out.name);
  out.prior_sigma = in.prior_sigma;
  scratch.landmarks.resize(in.landmarks.size());
  for (std::size_t i = 0; i < in.landmarks.size(); ++i) {
    scratch.landmarks[i].landmark_id = in.landmarks[i].landmark_id;
    copy_out(in.landmarks[i].p_W, scratch.landmarks[i].p_W);
  }
  borrow(out.landmarks, scratch.landmarks.data(), scratch.landmarks.size());
}

Result<msg::KnownRegion> from_idl(const cobsp_idl_KnownRegion& in) {
  msg::KnownRegion out;
  out.region_id = in.region_id;
  out.name = name_in(in.name);
  out.prior_sigma = in.prior_sigma;
  out.landmarks.resize(in.landmarks._length);
  for (std::uint32_t i = 0; i < in.landmarks._length; ++i) {
    out.landmarks[i].landmark_id = in.landmarks._buffer[i].landmark_id;
    copy_in(in.landmarks._buffer[i].p_W, out.landmarks[i].p_W);
  }
  return out;
}

void to_idl(const msg::ImuSamples& in, cobsp_idl_ImuSamples& out, Scratch& scratch) {
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  scratch.imu_samples.resize(in.samples.size());
  for (std::size_t i = 0; i < in.samples.size(); ++i) {
    cobsp_idl_ImuSample& o = scratch.imu_samples[i];
    o.stamp = in.samples[i].stamp;
    copy_out(in.samples[i].specific_force_B, o.specific_force_B);
    copy_out(in.samples[i].angular_rate_B, o.angular_rate_B);
  }
  borrow(out.samples, scratch.imu_samples.data(), scratch.imu_samples.size());
}

Result<msg::ImuSamples> from_idl(const cobsp_idl_ImuSamples& in) {
  msg::ImuSamples out;
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.samples.resize(in.samples._length);
  for (std::uint32_t i = 0; i < in.samples._length; ++i) {
    const cobsp_idl_ImuSample& s = in.samples._buffer[i];
    out.samples[i].stamp = s.stamp;
    copy_in(s.specific_force_B, out.samples[i].specific_force_B);
    copy_in(s.angular_rate_B, out.samples[i].angular_rate_B);
  }
  return out;
}

void to_idl(const msg::CameraFrame& in, cobsp_idl_CameraFrame& out, Scratch& scratch) {
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.stamp = in.stamp;
  scratch.observations.resize(in.features.size());
  for (std::size_t i = 0; i < in.features.size(); ++i) {
    observation_out(in.features[i], scratch.observations[i]);
  }
  borrow(out.features, scratch.observations.data(), scratch.observations.size());
}

Result<msg::CameraFrame> from_idl(const cobsp_idl_CameraFrame& in) {
  msg::CameraFrame out;
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.stamp = in.stamp;
  out.features = observations_in(in.features);
  return out;
}

void to_idl(const msg::SensorFrame& in, cobsp_idl_SensorFrame& out, Scratch& scratch) {
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  out.stamp = in.stamp;
  out.has_initial_state = in.has_initial_state;
  initial_state_out(in.initial_state, out.initial_state);
  raw_imu_out(in.imu, scratch.raw_imu, out.imu);
  scratch.observations.resize(in.observations.size());
  for (std::size_t i = 0; i < in.observations.size(); ++i) {
    observation_out(in.observations[i], scratch.observations[i]);
  }
  borrow(out.observations, scratch.observations.data(), scratch.observations.size());
  scratch.mutual.resize(in.mutual.size());
  for (std::size_t i = 0; i < in.mutual.size(); ++i) {
    cobsp_idl_MutualObservation& o = scratch.mutual[i];
    o.other_robot_id = in.mutual[i].other_robot_id;
    copy_out(in.mutual[i].p_AB, o.p_AB);
    copy_out(in.mutual[i].R_AB, o.R_AB);
    copy_out(in.mutual[i].sigmas, o.sigmas);
  }
  borrow(out.mutual, scratch.mutual.data(), scratch.mutual.size());
}

Result<msg::SensorFrame> from_idl(const cobsp_idl_SensorFrame& in) {
  msg::SensorFrame out;
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  out.stamp = in.stamp;
  out.has_initial_state = in.has_initial_state;
  out.initial_state = initial_state_in(in.initial_state);
  out.imu = raw_imu_in(in.imu);
  out.observations = observations_in(in.observations);
  out.mutual.resize(in.mutual._length);
  for (std::uint32_t i = 0; i < in.mutual._length; ++i) {
    const cobsp_idl_MutualObservation& m = in.mutual._buffer[i];
    out.mutual[i].other_robot_id = m.other_robot_id;
    copy_in(m.p_AB, out.mutual[i].p_AB);
    copy_in(m.R_AB, out.mutual[i].R_AB);
    copy_in(m.sigmas, out.mutual[i].sigmas);
  }
  return out;
}

void to_idl(const msg::TeamDecision& in, cobsp_idl_TeamDecision& out, Scratch& scratch) {
  out.planner_id = in.planner_id;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  borrow(out.arrived, const_cast<std::uint32_t*>(in.arrived.data()), in.arrived.size());
  scratch.routes.resize(in.routes.size());
  scratch.route_waypoints.resize(in.routes.size());
  for (std::size_t i = 0; i < in.routes.size(); ++i) {
    const msg::RouteCommand& r = in.routes[i];
    cobsp_idl_RouteCommand& o = scratch.routes[i];
    o.robot_id = r.robot_id;
    o.keyframe = r.keyframe;
    std::vector<cobsp_idl_Point2>& points = scratch.route_waypoints[i];
    points.resize(r.waypoints.size());
    for (std::size_t n = 0; n < r.waypoints.size(); ++n) copy_out(r.waypoints[n], points[n].xy);
    borrow(o.waypoints, points.data(), points.size());
    copy_out(r.p_estimate, o.p_estimate);
  }
  borrow(out.routes, scratch.routes.data(), scratch.routes.size());
  out.mission_over = in.mission_over;
  out.has_plan = in.has_plan;
  out.plan_record = const_cast<char*>(in.plan_record.c_str());
}

Result<msg::TeamDecision> from_idl(const cobsp_idl_TeamDecision& in) {
  msg::TeamDecision out;
  out.planner_id = in.planner_id;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  out.arrived.assign(in.arrived._buffer, in.arrived._buffer + in.arrived._length);
  out.routes.resize(in.routes._length);
  for (std::uint32_t i = 0; i < in.routes._length; ++i) {
    const cobsp_idl_RouteCommand& r = in.routes._buffer[i];
    msg::RouteCommand& o = out.routes[i];
    o.robot_id = r.robot_id;
    o.keyframe = r.keyframe;
    o.waypoints.resize(r.waypoints._length);
    for (std::uint32_t n = 0; n < r.waypoints._length; ++n) {
      copy_in(r.waypoints._buffer[n].xy, o.waypoints[n]);
    }
    copy_in(r.p_estimate, o.p_estimate);
  }
  out.mission_over = in.mission_over;
  out.has_plan = in.has_plan;
  out.plan_record = in.plan_record != nullptr ? std::string(in.plan_record) : std::string();
  return out;
}

void to_idl(const msg::RepairRequest& in, cobsp_idl_RepairRequest& out, Scratch&) {
  out.requester_id = in.requester_id;
  out.seq = in.seq;
  out.robot_id = in.robot_id;
  out.first_keyframe = in.first_keyframe;
  out.last_keyframe = in.last_keyframe;
  out.attempt = in.attempt;
  name_out(in.requester, out.requester);
}

void to_idl(const msg::GroundTruth& in, cobsp_idl_GroundTruth& out, Scratch&) {
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  out.stamp = in.stamp;
  initial_state_out(in.state, out.state);
  copy_out(in.gyro_drift, out.gyro_drift);
  copy_out(in.accel_bias, out.accel_bias);
}

Result<msg::GroundTruth> from_idl(const cobsp_idl_GroundTruth& in) {
  msg::GroundTruth out;
  out.robot_id = in.robot_id;
  out.seq = in.seq;
  out.keyframe = in.keyframe;
  out.stamp = in.stamp;
  out.state = initial_state_in(in.state);
  copy_in(in.gyro_drift, out.gyro_drift);
  copy_in(in.accel_bias, out.accel_bias);
  return out;
}

Result<msg::RepairRequest> from_idl(const cobsp_idl_RepairRequest& in) {
  msg::RepairRequest out;
  out.requester_id = in.requester_id;
  out.seq = in.seq;
  out.robot_id = in.robot_id;
  out.first_keyframe = in.first_keyframe;
  out.last_keyframe = in.last_keyframe;
  out.attempt = in.attempt;
  out.requester = name_in(in.requester);
  return out;
}

}  // namespace cobsp::transport::cyclone
