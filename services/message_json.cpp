#include "message_json.hpp"

namespace cobsp::services {
namespace {

using nlohmann::json;

template <class Derived>
json matrix(const Eigen::MatrixBase<Derived>& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

template <class Derived>
json vector(const Eigen::MatrixBase<Derived>& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

json initial_state(const msg::InitialState& s) {
  return {{"R_WB", matrix(s.R_WB)}, {"p_WB", vector(s.p_WB)}, {"v_WB", vector(s.v_WB)}};
}

json imu_samples(const std::vector<msg::ImuIncrement>& samples) {
  json out = json::array();
  for (const msg::ImuIncrement& s : samples) {
    out.push_back({{"dt", s.dt},
                   {"specific_force_B", vector(s.specific_force_B)},
                   {"angular_rate_B", vector(s.angular_rate_B)}});
  }
  return out;
}

json observations(const std::vector<msg::LandmarkObservation>& obs) {
  json out = json::array();
  for (const msg::LandmarkObservation& o : obs) {
    out.push_back({{"landmark_id", o.landmark_id}, {"uv", vector(o.uv)}});
  }
  return out;
}

}  // namespace

json to_json(const msg::SensorFrame& m) {
  json mutual = json::array();
  for (const msg::MutualObservation& o : m.mutual) {
    mutual.push_back({{"other_robot_id", o.other_robot_id},
                      {"p_AB", vector(o.p_AB)},
                      {"R_AB", matrix(o.R_AB)},
                      {"sigmas", vector(o.sigmas)}});
  }
  json out{{"robot_id", m.robot_id},       {"seq", m.seq},
           {"keyframe", m.keyframe},       {"stamp", m.stamp},
           {"imu", imu_samples(m.imu)},    {"observations", observations(m.observations)},
           {"mutual", mutual}};
  if (m.has_initial_state) out["initial_state"] = initial_state(m.initial_state);
  return out;
}

json to_json(const msg::MeasurementBatch& m) {
  json out{{"robot_id", m.robot_id},
           {"incarnation", m.incarnation},
           {"seq", m.seq},
           {"keyframe", m.keyframe},
           {"stamp", m.stamp},
           {"observations", observations(m.observations)}};
  if (m.has_initial_state) out["initial_state"] = initial_state(m.initial_state);
  if (m.has_imu) {
    out["imu"] = {{"delta_t", m.imu.delta_t},
                  {"delta_theta", vector(m.imu.delta_theta)},
                  {"delta_p", vector(m.imu.delta_p)},
                  {"delta_v", vector(m.imu.delta_v)},
                  {"covariance", matrix(m.imu.covariance)},
                  {"lin_gyro_drift", vector(m.imu.lin_gyro_drift)},
                  {"lin_accel_bias", vector(m.imu.lin_accel_bias)},
                  {"bias_jacobian", matrix(m.imu.bias_jacobian)}};
  }
  if (!m.raw_imu.empty()) out["raw_imu"] = imu_samples(m.raw_imu);
  json poses = json::array();
  for (const msg::RelativePose& p : m.relative_poses) {
    poses.push_back({{"other_robot_id", p.other_robot_id},
                     {"other_keyframe", p.other_keyframe},
                     {"p_AB", vector(p.p_AB)},
                     {"R_AB", matrix(p.R_AB)},
                     {"covariance", matrix(p.covariance)}});
  }
  out["relative_poses"] = poses;
  return out;
}

json to_json(const msg::Belief& m) {
  json cross = json::array();
  for (const msg::CrossCovariance& c : m.cross) {
    cross.push_back({{"other_robot_id", c.other_robot_id},
                     {"other_keyframe", c.other_keyframe},
                     {"block", matrix(c.block)}});
  }
  char digest[19];
  std::snprintf(digest, sizeof digest, "0x%016llx", static_cast<unsigned long long>(m.digest));
  return {{"robot_id", m.robot_id},
          {"seq", m.seq},
          {"keyframe", m.keyframe},
          {"stamp", m.stamp},
          {"p_WB", vector(m.p_WB)},
          {"v_WB", vector(m.v_WB)},
          {"q_WB", {m.q_WB.w(), m.q_WB.x(), m.q_WB.y(), m.q_WB.z()}},
          {"gyro_drift", vector(m.gyro_drift)},
          {"accel_bias", vector(m.accel_bias)},
          {"covariance", matrix(m.covariance)},
          {"cross", cross},
          {"health", msg::to_string(m.health)},
          {"digest", digest}};
}

json to_json(const msg::TeamDecision& m) {
  json routes = json::array();
  for (const msg::RouteCommand& r : m.routes) {
    json waypoints = json::array();
    for (const Eigen::Vector2d& w : r.waypoints) waypoints.push_back(vector(w));
    routes.push_back({{"robot_id", r.robot_id},
                      {"keyframe", r.keyframe},
                      {"waypoints", waypoints},
                      {"p_estimate", vector(r.p_estimate)}});
  }
  json out{{"planner_id", m.planner_id}, {"seq", m.seq},       {"keyframe", m.keyframe},
           {"arrived", m.arrived},       {"routes", routes},   {"mission_over", m.mission_over},
           {"has_plan", m.has_plan}};
  if (m.has_plan) {
    json plan = json::parse(m.plan_record, nullptr, false);
    out["plan_record"] = plan.is_discarded() ? json(m.plan_record) : plan;
  }
  return out;
}

json to_json(const msg::GroundTruth& m) {
  return {{"robot_id", m.robot_id},
          {"seq", m.seq},
          {"keyframe", m.keyframe},
          {"stamp", m.stamp},
          {"state", initial_state(m.state)},
          {"gyro_drift", vector(m.gyro_drift)},
          {"accel_bias", vector(m.accel_bias)}};
}

json to_json(const msg::RepairRequest& m) {
  return {{"requester_id", m.requester_id},     {"seq", m.seq},
          {"robot_id", m.robot_id},             {"first_keyframe", m.first_keyframe},
          {"last_keyframe", m.last_keyframe},   {"attempt", m.attempt},
          {"requester", m.requester}};
}

}  // namespace cobsp::services
