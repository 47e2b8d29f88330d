#include "cobsp_sim/passive_run.hpp"

#include <chrono>
#include <set>

#include "geometry/so3.hpp"

namespace cobsp::sim {

using graph::Key;

std::uint64_t run_seed(const Scenario& scenario, int run) {
  return mix_seed(scenario.seed * 1000003ull + static_cast<std::uint64_t>(run));
}

namespace {

double nees(const Eigen::Vector3d& e, const Eigen::Matrix3d& P) { return e.dot(P.ldlt().solve(e)); }

}  // namespace

estimation::RobotOptions robot_options(const Scenario& scenario, const RobotScenario& r) {
  estimation::RobotOptions o;
  o.robot = r.id;
  o.imu = r.imu.noise_model();
  o.camera = r.camera.intrinsics_extrinsics;
  o.pixel_sigma = r.camera.pixel_sigma;
  o.pixel_loss = scenario.estimator.pixel_loss;
  o.pixel_loss_threshold = scenario.estimator.pixel_loss_threshold;
  o.outlier_gate_px = scenario.estimator.outlier_gate_px;
  o.pose_prior_sigmas = r.pose_prior_sigmas;
  o.velocity_prior_sigma = r.velocity_prior_sigma;
  const double sd = std::max(r.imu.gyro_drift_sigma, 1e-12);
  const double sb = std::max(r.imu.accel_bias_sigma, 1e-12);
  o.calibration_prior_sigmas << sd, sd, sd, sb, sb, sb;
  return o;
}

geometry::NavState prior_mean(const estimation::RobotOptions& o, const geometry::NavState& truth,
                              std::uint64_t seed) {
  Rng prior_rng(seed, Stream::kPrior, o.robot);
  Eigen::Matrix<double, 9, 1> e;
  for (int n = 0; n < 9; ++n) e(n) = prior_rng.normal();
  geometry::NavState x0 = truth;
  x0.R_WB =
      truth.R_WB * geometry::so3::exp(e.head<3>().cwiseProduct(o.pose_prior_sigmas.head<3>()));
  x0.p_WB = truth.p_WB + e.segment<3>(3).cwiseProduct(o.pose_prior_sigmas.tail<3>());
  x0.v_WB = truth.v_WB + o.velocity_prior_sigma * e.tail<3>();
  return x0;
}

KeyframeRecord make_record(std::uint32_t robot, int k, double t, const geometry::NavState& truth,
                           const geometry::ImuCalibration& true_c, const geometry::NavState& x,
                           const geometry::ImuCalibration& c, const Eigen::MatrixXd& joint,
                           std::size_t slot, std::size_t slots) {
  const int o = static_cast<int>(15 * slot);
  KeyframeRecord rec;
  rec.robot = robot;
  rec.keyframe = k;
  rec.t = t;
  rec.p_true = truth.p_WB;
  rec.p_est = x.p_WB;
  rec.v_true = truth.v_WB;
  rec.v_est = x.v_WB;
  rec.rotation_error = geometry::so3::log(truth.R_WB.transpose() * x.R_WB).norm();
  rec.P_position = joint.block<3, 3>(o, o);
  rec.drift_true = true_c.gyro_drift;
  rec.drift_est = c.gyro_drift;
  rec.bias_true = true_c.accel_bias;
  rec.bias_est = c.accel_bias;
  rec.P_drift = joint.block<3, 3>(o + 9, o + 9);
  rec.P_bias = joint.block<3, 3>(o + 12, o + 12);
  rec.nees_position = nees(rec.p_est - rec.p_true, rec.P_position);
  rec.nees_bias = nees(rec.bias_est - rec.bias_true, rec.P_bias);
  rec.nees_drift = nees(rec.drift_est - rec.drift_true, rec.P_drift);
  if (slots > 1) {
    const int other = slot == 0 ? 15 : 0;
    rec.cross_position = joint.block<3, 3>(o, other).norm();
  }
  return rec;
}

Status add_robot_keyframe(estimation::TeamEstimator& team, const estimation::RobotOptions& robot,
                          int keyframe, const geometry::NavState& truth, const ImuSample* imu,
                          std::size_t count, const std::vector<estimation::Observation>& obs,
                          std::uint64_t seed) {
  Status s;
  if (keyframe == 0) {
    s = team.add_robot(robot, prior_mean(robot, truth, seed), obs);
  } else {
    for (std::size_t n = 0; n < count && s; ++n) {
      s = team.feed_imu(robot.robot, imu[n].f_B, imu[n].w_B, imu[n].dt);
    }
    if (s) s = team.add_keyframe(robot.robot, obs);
  }
  if (!s) {
    return s.with_context("robot " + std::to_string(robot.robot) + ", keyframe " +
                          std::to_string(keyframe));
  }
  return Status::ok();
}

std::set<std::uint64_t> known_landmark_ids(const World& world) {
  std::set<std::uint64_t> ids;
  for (const Landmark& l : world.landmarks) {
    if (l.known_region >= 0) ids.insert(l.id);
  }
  return ids;
}

Result<TeamKeyframeObservations> add_team_keyframe(estimation::TeamEstimator& team,
                                                   const Scenario& scenario, const World& world,
                                                   const std::set<std::uint64_t>& known_ids,
                                                   const std::vector<RobotKeyframeInput>& robots,
                                                   Rng& mutual_rng, int keyframe,
                                                   std::uint64_t seed) {
  TeamKeyframeObservations seen;
  seen.observed.resize(robots.size());
  seen.observed_known.resize(robots.size());
  std::vector<std::uint32_t> ids;
  std::vector<const geometry::NavState*> states;
  for (std::size_t i = 0; i < robots.size(); ++i) {
    const RobotKeyframeInput& r = robots[i];
    const auto obs = observe(r.spec->camera, world, *r.truth, *r.camera_rng);
    seen.observed[i] = static_cast<int>(obs.size());
    for (const auto& o : obs) seen.observed_known[i] += known_ids.count(o.landmark_id) ? 1 : 0;
    if (Status s =
            add_robot_keyframe(team, *r.options, keyframe, *r.truth, r.imu, r.imu_count, obs, seed);
        !s) {
      return s;
    }
    ids.push_back(r.spec->id);
    states.push_back(r.truth);
  }
  if (Status s = add_mutual_observations(scenario, ids, states, team, mutual_rng, keyframe); !s) {
    return s;
  }
  if (!scenario.estimator.incremental) {
    if (Status s = team.solve_keyframe(keyframe); !s) return s;
  }
  return seen;
}

Status add_mutual_observations(const Scenario& scenario, const std::vector<std::uint32_t>& robots,
                               const std::vector<const geometry::NavState*>& truth,
                               estimation::TeamEstimator& team, Rng& rng, int keyframe) {
  if (scenario.mutual.max_distance <= 0) return Status::ok();
  for (std::size_t a = 0; a < robots.size(); ++a) {
    for (std::size_t b = a + 1; b < robots.size(); ++b) {
      const geometry::NavState& xa = *truth[a];
      const geometry::NavState& xb = *truth[b];
      if ((xa.p_WB - xb.p_WB).norm() > scenario.mutual.max_distance) continue;
      const RelativePose m = measure_relative_pose(scenario.mutual, xa, xb, rng);
      if (Status s =
              team.add_relative_pose(robots[a], robots[b], m.p_AB, m.R_AB, scenario.mutual.sigmas);
          !s) {
        return s.with_context("mutual observation at keyframe " + std::to_string(keyframe));
      }
    }
  }
  return Status::ok();
}

namespace {

// The scenario's passive flight: every robot's true trajectory and IMU, and
// the team's estimator fed keyframe by keyframe (add_team_keyframe).
struct PassiveFlight {
  struct RobotRun {
    const RobotScenario* spec;
    motion::Trajectory truth;
    ImuRun imu;
    Rng camera_rng;
    estimation::RobotOptions options;
  };
  const Scenario* scenario = nullptr;
  const World* world = nullptr;
  std::uint64_t seed = 0;
  int per_keyframe = 0;
  std::vector<RobotRun> robots;
  std::set<std::uint64_t> known_ids;
  std::unique_ptr<estimation::TeamEstimator> team;
  Rng mutual_rng{0, Stream::kRelativePose};  // seeded by start()
  int next_keyframe = 0;

  static Result<PassiveFlight> start(const Scenario& scenario, const World& world,
                                     std::uint64_t seed) {
    PassiveFlight f;
    f.scenario = &scenario;
    f.world = &world;
    f.seed = seed;
    f.per_keyframe = scenario.imu_per_keyframe();
    const double dt = 1.0 / scenario.imu.rate_hz;
    const double duration = (scenario.keyframes() - 1) * f.per_keyframe * dt;
    for (const RobotScenario& r : scenario.robots) {
      auto traj = motion::fly(r.motion, duration, dt, scenario.imu.noise_model().gravity_W);
      if (!traj) return traj.status().with_context("robot " + std::to_string(r.id));
      Rng imu_rng(seed, Stream::kImuNoise, r.id);
      ImuRun imu = measure_imu(r.imu, *traj, imu_rng);
      f.robots.push_back({&r, std::move(*traj), std::move(imu), Rng(seed, Stream::kCamera, r.id),
                          robot_options(scenario, r)});
    }
    f.known_ids = known_landmark_ids(world);
    estimation::SmootherOptions smoother;
    smoother.incremental = scenario.estimator.incremental;
    smoother.incremental_options = scenario.estimator.incremental_options;
    f.team = std::make_unique<estimation::TeamEstimator>(smoother, world.estimator_map(seed));
    f.mutual_rng = Rng(seed, Stream::kRelativePose);
    return f;
  }

  std::size_t sample(int k) const {
    return static_cast<std::size_t>(k) * static_cast<std::size_t>(per_keyframe);
  }

  // Keyframe k (the next one) of every robot into the team.
  Result<TeamKeyframeObservations> keyframe(int k) {
    COBSP_CHECK(k == next_keyframe, "passive flight: keyframes in order");
    ++next_keyframe;
    const std::size_t at = sample(k);
    std::vector<RobotKeyframeInput> inputs;
    for (RobotRun& r : robots) {
      const std::size_t first = k == 0 ? 0 : at - static_cast<std::size_t>(per_keyframe);
      inputs.push_back({r.spec, &r.truth.samples[at].x, r.imu.samples.data() + first, at - first,
                        &r.camera_rng, &r.options});
    }
    return add_team_keyframe(*team, *scenario, *world, known_ids, inputs, mutual_rng, k, seed);
  }
};

}  // namespace

Result<std::unique_ptr<estimation::TeamEstimator>> team_after_passive(const Scenario& scenario,
                                                                      const World& world,
                                                                      std::uint64_t seed,
                                                                      int last_keyframe) {
  if (last_keyframe < 0 || last_keyframe >= scenario.keyframes()) {
    return invalid_argument("passive flight: keyframe " + std::to_string(last_keyframe) +
                            " is outside the scenario's 0.." +
                            std::to_string(scenario.keyframes() - 1));
  }
  auto flight = PassiveFlight::start(scenario, world, seed);
  if (!flight) return flight.status();
  for (int k = 0; k <= last_keyframe; ++k) {
    if (auto seen = flight->keyframe(k); !seen) return seen.status();
  }
  return std::move(flight->team);
}

Result<RunResult> run_passive(const Scenario& scenario, const World& world, std::uint64_t seed,
                              const Progress& progress) {
  const auto start = std::chrono::steady_clock::now();
  const double dt = 1.0 / scenario.imu.rate_hz;
  const int keyframes = scenario.keyframes();
  auto flight = PassiveFlight::start(scenario, world, seed);
  if (!flight) return flight.status();
  const auto& robots = flight->robots;
  estimation::TeamEstimator& team = *flight->team;
  RunResult result;
  result.seed = seed;
  for (const auto& r : robots) {
    RobotPath path;
    path.robot = r.spec->id;
    path.length = r.truth.length();
    result.paths.push_back(path);
  }

  for (int k = 0; k < keyframes; ++k) {
    const std::size_t sample = flight->sample(k);
    auto seen = flight->keyframe(k);
    if (!seen) return seen.status();
    const std::vector<int>& observed = seen->observed;
    const std::vector<int>& observed_known = seen->observed_known;
    // Record the online estimate and the joint marginal of every robot's
    // current state and calibration.
    std::vector<Key> keys;
    for (const auto& r : robots) {
      keys.push_back(Key::nav_state(r.spec->id, k));
      keys.push_back(Key::calibration(r.spec->id, k));
    }
    auto joint = team.joint_marginal(keys);
    if (!joint) return joint.status().with_context("marginal at keyframe " + std::to_string(k));
    const graph::Values estimate = team.estimate();
    for (std::size_t i = 0; i < robots.size(); ++i) {
      const auto& r = robots[i];
      const geometry::NavState& truth = r.truth.samples[sample].x;
      const auto& x = estimate.get<geometry::NavState>(keys[2 * i]);
      const auto& c = estimate.get<geometry::ImuCalibration>(keys[2 * i + 1]);
      const geometry::ImuCalibration true_c =
          r.imu.truth_per_sample.empty()
              ? r.imu.truth
              : r.imu.truth_per_sample[std::min(sample, r.imu.truth_per_sample.size() - 1)];
      KeyframeRecord rec = make_record(r.spec->id, k, static_cast<double>(sample) * dt, truth,
                                       true_c, x, c, *joint, i, robots.size());
      rec.observations = observed[i];
      rec.known_observations = observed_known[i];
      result.records.push_back(rec);
      RobotPath& path = result.paths[i];
      path.truth.push_back(rec.p_true);
      path.estimate.push_back(rec.p_est);
      if (const Region* goal = world.spec.region(r.spec->goal);
          goal != nullptr && path.goal_keyframe < 0 &&
          goal->area.contains(truth.p_WB.x(), truth.p_WB.y())) {
        path.goal_keyframe = k;
        path.length_to_goal = 0;
        for (std::size_t n = 1; n <= sample; ++n) {
          path.length_to_goal += (r.truth.samples[n].x.p_WB - r.truth.samples[n - 1].x.p_WB).norm();
        }
      }
    }
    if (progress) progress(k + 1, keyframes);
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.retired_landmarks = team.retired_landmarks();
  return result;
}

}  // namespace cobsp::sim
