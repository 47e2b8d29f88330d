#include "sample_messages.hpp"

#include <random>

#include "msg/limits.hpp"

namespace cobsp::testing {
namespace {

// A fixed generator per (type, key, seq) keeps samples reproducible
// across processes and vendors.
std::mt19937_64 generator(std::uint64_t type_tag, std::uint64_t key, std::uint64_t seq) {
  std::seed_seq s{type_tag, key, seq};
  return std::mt19937_64(s);
}

double uniform(std::mt19937_64& g, double lo = -1.0, double hi = 1.0) {
  return std::uniform_real_distribution<double>(lo, hi)(g);
}

template <class M>
M random_matrix(std::mt19937_64& g, double scale = 1.0) {
  M m;
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = scale * uniform(g);
  return m;
}

// A A^T + 1e-3 I: symmetric positive definite, bit-for-bit reproducible.
template <class M>
M random_covariance(std::mt19937_64& g) {
  const M a = random_matrix<M>(g);
  M c = a * a.transpose();
  c += 1e-3 * M::Identity();
  return 0.5 * (c + c.transpose());
}

Eigen::Quaterniond random_rotation(std::mt19937_64& g) {
  Eigen::Quaterniond q(uniform(g), uniform(g), uniform(g), uniform(g));
  q.normalize();
  return q;
}

std::size_t pick(SampleSize size, std::size_t typical, std::size_t maximal) {
  switch (size) {
    case SampleSize::kEmpty:
      return 0;
    case SampleSize::kTypical:
      return typical;
    case SampleSize::kMaximal:
      return maximal;
  }
  return 0;
}

msg::LandmarkObservation random_observation(std::mt19937_64& g) {
  msg::LandmarkObservation o;
  o.landmark_id = g() % 100000;
  o.uv = {uniform(g, 0, 640), uniform(g, 0, 480)};
  return o;
}

}  // namespace

msg::Belief make_belief(std::uint32_t robot, std::uint64_t seq, SampleSize size) {
  auto g = generator(1, robot, seq);
  msg::Belief b;
  b.robot_id = robot;
  b.seq = seq;
  b.stamp = 0.5 * static_cast<double>(seq);
  b.keyframe = static_cast<std::uint32_t>(seq);
  b.p_WB = random_matrix<Eigen::Vector3d>(g, 100.0);
  b.v_WB = random_matrix<Eigen::Vector3d>(g, 15.0);
  b.q_WB = random_rotation(g);
  b.gyro_drift = random_matrix<Eigen::Vector3d>(g, 5e-5);
  b.accel_bias = random_matrix<Eigen::Vector3d>(g, 0.1);
  b.covariance = random_covariance<msg::Matrix15>(g);
  const std::size_t n = pick(size, 2, msg::kMaxOtherRobots);
  for (std::size_t i = 0; i < n; ++i) {
    msg::CrossCovariance c;
    c.other_robot_id = robot + 1 + static_cast<std::uint32_t>(i);
    c.other_keyframe = static_cast<std::uint32_t>(seq + i);
    c.block = random_matrix<msg::Matrix15>(g, 0.01);
    b.cross.push_back(c);
  }
  b.health = static_cast<msg::EstimatorHealth>(seq % msg::kEstimatorHealthCount);
  b.digest = g();
  return b;
}

msg::MeasurementBatch make_batch(std::uint32_t robot, std::uint64_t seq, SampleSize size) {
  auto g = generator(2, robot, seq);
  msg::MeasurementBatch m;
  m.robot_id = robot;
  m.seq = seq;
  m.keyframe = static_cast<std::uint32_t>(seq);
  m.stamp = static_cast<double>(seq);
  m.incarnation = static_cast<std::uint32_t>(seq % 3);
  // Keyframe 0 carries the prior mean, every later one the IMU.
  m.has_initial_state = m.keyframe == 0;
  m.has_imu = !m.has_initial_state;
  m.initial_state.R_WB = random_rotation(g).toRotationMatrix();
  m.initial_state.p_WB = random_matrix<Eigen::Vector3d>(g, 100.0);
  m.initial_state.v_WB = random_matrix<Eigen::Vector3d>(g, 15.0);
  m.imu.delta_t = 1.0;
  m.imu.delta_theta = random_matrix<Eigen::Vector3d>(g, 0.5);
  m.imu.delta_p = random_matrix<Eigen::Vector3d>(g, 15.0);
  m.imu.delta_v = random_matrix<Eigen::Vector3d>(g, 1.0);
  m.imu.covariance = random_covariance<msg::Matrix15>(g);
  m.imu.lin_gyro_drift = random_matrix<Eigen::Vector3d>(g, 5e-5);
  m.imu.lin_accel_bias = random_matrix<Eigen::Vector3d>(g, 0.1);
  m.imu.bias_jacobian = random_matrix<msg::Matrix9x6>(g);
  const std::size_t n_raw = m.has_imu ? pick(size, 10, msg::kMaxImuSamples) : 0;
  for (std::size_t i = 0; i < n_raw; ++i) {
    msg::ImuIncrement r;
    r.dt = 0.005;
    r.specific_force_B = random_matrix<Eigen::Vector3d>(g, 10.0);
    r.angular_rate_B = random_matrix<Eigen::Vector3d>(g, 0.5);
    m.raw_imu.push_back(r);
  }
  const std::size_t n_obs = pick(size, 45, msg::kMaxObservations);
  for (std::size_t i = 0; i < n_obs; ++i) {
    m.observations.push_back(random_observation(g));
  }
  const std::size_t n_rel = pick(size, 1, msg::kMaxRelativePoses);
  for (std::size_t i = 0; i < n_rel; ++i) {
    msg::RelativePose r;
    r.other_robot_id = robot + 1 + static_cast<std::uint32_t>(i);
    r.other_keyframe = static_cast<std::uint32_t>(seq);
    r.p_AB = random_matrix<Eigen::Vector3d>(g, 20.0);
    r.R_AB = random_rotation(g).toRotationMatrix();
    r.covariance = random_covariance<msg::Matrix6>(g);
    m.relative_poses.push_back(r);
  }
  return m;
}

msg::Plan make_plan(std::uint32_t robot, std::uint64_t seq, SampleSize size) {
  auto g = generator(3, robot, seq);
  msg::Plan p;
  p.robot_id = robot;
  p.seq = seq;
  p.stamp = static_cast<double>(seq);
  p.based_on_keyframe = static_cast<std::uint32_t>(seq);
  p.method = static_cast<msg::PlanMethod>(seq % msg::kPlanMethodCount);
  p.role = static_cast<msg::RobotRole>(robot % msg::kRobotRoleCount);
  const std::size_t n = pick(size, 25, msg::kMaxWaypoints);
  for (std::size_t i = 0; i < n; ++i) {
    msg::Waypoint w;
    w.p_W = random_matrix<Eigen::Vector3d>(g, 500.0);
    w.stamp = p.stamp + static_cast<double>(i);
    p.waypoints.push_back(w);
  }
  p.expected_cost = uniform(g, 0, 100);
  p.expected_position_cov_trace = uniform(g, 0, 400);
  p.expected_calibration_cov_trace = uniform(g, 0, 1e-3);
  return p;
}

msg::TeamMember make_team_member(std::uint32_t robot, SampleSize size) {
  auto g = generator(4, robot, 0);
  msg::TeamMember t;
  t.robot_id = robot;
  t.name = std::string(pick(size, 8, msg::kMaxNameLength), 'r');
  if (!t.name.empty()) t.name[0] = static_cast<char>('A' + robot % 26);
  t.role = static_cast<msg::RobotRole>(robot % msg::kRobotRoleCount);
  t.goal_W = random_matrix<Eigen::Vector3d>(g, 1000.0);
  t.speed = uniform(g, 5, 20);
  t.camera.q_BC = random_rotation(g);
  t.camera.p_BC = random_matrix<Eigen::Vector3d>(g, 0.1);
  t.imu.rate = 200.0 + uniform(g, 0, 10);
  return t;
}

msg::KnownRegion make_known_region(std::uint32_t region, SampleSize size) {
  const std::size_t n = pick(size, 162, msg::kMaxKnownLandmarks);
  return make_known_region_of_bytes(region, n * 32);
}

msg::KnownRegion make_known_region_of_bytes(std::uint32_t region, std::size_t bytes) {
  auto g = generator(5, region, bytes);
  msg::KnownRegion r;
  r.region_id = region;
  r.name = "region-" + std::to_string(region);
  r.prior_sigma = 1e-5;
  const std::size_t n = std::min(bytes / 32, msg::kMaxKnownLandmarks);
  r.landmarks.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    r.landmarks[i].landmark_id = i;
    r.landmarks[i].p_W = random_matrix<Eigen::Vector3d>(g, 150.0);
  }
  return r;
}

msg::ImuSamples make_imu_samples(std::uint32_t robot, std::uint64_t seq, SampleSize size) {
  auto g = generator(6, robot, seq);
  msg::ImuSamples s;
  s.robot_id = robot;
  s.seq = seq;
  const std::size_t n = pick(size, 20, msg::kMaxImuSamples);
  for (std::size_t i = 0; i < n; ++i) {
    msg::ImuSample x;
    x.stamp = static_cast<double>(seq) + 0.005 * static_cast<double>(i);
    x.specific_force_B = random_matrix<Eigen::Vector3d>(g, 0.5);
    x.specific_force_B.z() += 9.81;
    x.angular_rate_B = random_matrix<Eigen::Vector3d>(g, 0.1);
    s.samples.push_back(x);
  }
  return s;
}

msg::CameraFrame make_camera_frame(std::uint32_t robot, std::uint64_t seq, SampleSize size) {
  auto g = generator(7, robot, seq);
  msg::CameraFrame f;
  f.robot_id = robot;
  f.seq = seq;
  f.stamp = static_cast<double>(seq);
  const std::size_t n = pick(size, 45, msg::kMaxFeatures);
  for (std::size_t i = 0; i < n; ++i) f.features.push_back(random_observation(g));
  return f;
}

msg::SensorFrame make_sensor_frame(std::uint32_t robot, std::uint64_t seq, SampleSize size) {
  auto g = generator(8, robot, seq);
  msg::SensorFrame f;
  f.robot_id = robot;
  f.seq = seq;
  f.keyframe = size == SampleSize::kEmpty ? 0 : static_cast<std::uint32_t>(seq);
  f.stamp = static_cast<double>(seq);
  f.has_initial_state = f.keyframe == 0;
  f.initial_state.R_WB = random_rotation(g).toRotationMatrix();
  f.initial_state.p_WB = random_matrix<Eigen::Vector3d>(g, 100.0);
  f.initial_state.v_WB = random_matrix<Eigen::Vector3d>(g, 15.0);
  const std::size_t n_imu = f.keyframe == 0 ? 0 : pick(size, 200, msg::kMaxImuSamples);
  for (std::size_t i = 0; i < n_imu; ++i) {
    msg::ImuIncrement r;
    r.dt = 0.005;
    r.specific_force_B = random_matrix<Eigen::Vector3d>(g, 10.0);
    r.angular_rate_B = random_matrix<Eigen::Vector3d>(g, 0.5);
    f.imu.push_back(r);
  }
  const std::size_t n_obs = pick(size, 45, msg::kMaxFeatures);
  for (std::size_t i = 0; i < n_obs; ++i) f.observations.push_back(random_observation(g));
  const std::size_t n_mutual = pick(size, 1, msg::kMaxRelativePoses);
  for (std::size_t i = 0; i < n_mutual; ++i) {
    msg::MutualObservation m;
    m.other_robot_id = robot + 1 + static_cast<std::uint32_t>(i);
    m.p_AB = random_matrix<Eigen::Vector3d>(g, 20.0);
    m.R_AB = random_rotation(g).toRotationMatrix();
    m.sigmas << 1e-3, 2e-3, 3e-3, 0.1, 0.2, 0.3;
    f.mutual.push_back(m);
  }
  return f;
}

msg::TeamDecision make_team_decision(std::uint32_t planner, std::uint64_t seq, SampleSize size) {
  auto g = generator(9, planner, seq);
  msg::TeamDecision d;
  d.planner_id = planner;
  d.seq = seq;
  d.keyframe = static_cast<std::uint32_t>(seq);
  const std::size_t n = pick(size, 2, msg::kMaxTeamSize);
  for (std::size_t i = 0; i < n; ++i) {
    d.arrived.push_back(static_cast<std::uint32_t>(i + 1));
    msg::RouteCommand r;
    r.robot_id = static_cast<std::uint32_t>(i + 1);
    r.keyframe = d.keyframe;
    const std::size_t points = pick(size, 5, msg::kMaxRouteWaypoints);
    for (std::size_t p = 0; p < points; ++p) {
      r.waypoints.push_back(random_matrix<Eigen::Vector2d>(g, 1000.0));
    }
    r.p_estimate = random_matrix<Eigen::Vector3d>(g, 100.0);
    d.routes.push_back(r);
  }
  d.mission_over = seq % 2 == 1;
  d.has_plan = size != SampleSize::kEmpty;
  if (d.has_plan) {
    d.plan_record = "{\"keyframe\": " + std::to_string(seq) + "}";
    if (size == SampleSize::kMaximal) d.plan_record.resize(1u << 20, ' ');
  }
  return d;
}

msg::GroundTruth make_ground_truth(std::uint32_t robot, std::uint64_t seq, SampleSize) {
  auto g = generator(11, robot, seq);
  msg::GroundTruth t;
  t.robot_id = robot;
  t.seq = seq;
  t.keyframe = static_cast<std::uint32_t>(seq);
  t.stamp = 0.25 * static_cast<double>(seq);
  t.state.R_WB = random_rotation(g).toRotationMatrix();
  t.state.p_WB = random_matrix<Eigen::Vector3d>(g, 1000.0);
  t.state.v_WB = random_matrix<Eigen::Vector3d>(g, 15.0);
  t.gyro_drift = random_matrix<Eigen::Vector3d>(g, 1e-4);
  t.accel_bias = random_matrix<Eigen::Vector3d>(g, 0.1);
  return t;
}

msg::RepairRequest make_repair_request(std::uint32_t requester, std::uint64_t seq,
                                       SampleSize size) {
  msg::RepairRequest r;
  r.requester_id = requester;
  r.seq = seq;
  r.robot_id = static_cast<std::uint32_t>(seq % 7 + 1);
  r.first_keyframe = static_cast<std::uint32_t>(seq);
  r.last_keyframe = r.first_keyframe + (size == SampleSize::kEmpty ? 0 : 40);
  if (size == SampleSize::kMaximal) {
    r.last_keyframe = r.first_keyframe + static_cast<std::uint32_t>(msg::kMaxRepairKeyframes) - 1;
  }
  r.attempt = static_cast<std::uint32_t>(seq % 3);
  if (size == SampleSize::kTypical) r.requester = "estimator of robot 2";
  if (size == SampleSize::kMaximal) r.requester.assign(msg::kMaxNameLength, 'r');
  return r;
}

template <>
msg::Belief make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_belief(key, seq, size);
}
template <>
msg::MeasurementBatch make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_batch(key, seq, size);
}
template <>
msg::Plan make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_plan(key, seq, size);
}
template <>
msg::TeamMember make_sample(std::uint32_t key, std::uint64_t, SampleSize size) {
  return make_team_member(key, size);
}
template <>
msg::KnownRegion make_sample(std::uint32_t key, std::uint64_t, SampleSize size) {
  return make_known_region(key, size);
}
template <>
msg::ImuSamples make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_imu_samples(key, seq, size);
}
template <>
msg::CameraFrame make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_camera_frame(key, seq, size);
}

template <>
msg::SensorFrame make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_sensor_frame(key, seq, size);
}
template <>
msg::TeamDecision make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_team_decision(key, seq, size);
}
template <>
msg::GroundTruth make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_ground_truth(key, seq, size);
}
template <>
msg::RepairRequest make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size) {
  return make_repair_request(key, seq, size);
}

}  // namespace cobsp::testing
