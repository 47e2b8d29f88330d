#include "cobsp_sim/closed_loop.hpp"

#include <chrono>
#include <cmath>
#include <optional>
#include <set>

#include "cobsp_sim/planner.hpp"
#include "cobsp_sim/sensor_simulator.hpp"
#include "core/parallel.hpp"

namespace cobsp::sim {

using graph::Key;

Status ClosedLoopOptions::validate() const {
  if (!(replan_period > 0 && std::isfinite(replan_period))) {
    return invalid_argument("closed loop: replan_period must be > 0 s");
  }
  if (!(replan_on_alpha_change >= 0 && replan_on_alpha_change <= 1)) {
    return invalid_argument("closed loop: replan_on_alpha_change must be in [0, 1] (0: off)");
  }
  if (!(expendable_stop_sigma >= 0)) {
    return invalid_argument("closed loop: expendable_stop_sigma must be >= 0 m");
  }
  if (roadmap_milestones < 2 || max_observations_per_keyframe < 0) {
    return invalid_argument(
        "closed loop: roadmap_milestones must be >= 2, max_observations_per_keyframe >= 0");
  }
  if (Status s = candidates.validate(); !s) return s;
  return decision.validate();
}

ClosedLoopOptions closed_loop_options(const Scenario& scenario, planning::PlanningMethod method) {
  ClosedLoopOptions o;
  o.method = method;
  o.decision.objective = scenario.planning.objective;
  if (scenario.planning.replan_period) o.replan_period = *scenario.planning.replan_period;
  if (scenario.planning.expendable_stop_sigma) {
    o.expendable_stop_sigma = *scenario.planning.expendable_stop_sigma;
  }
  return o;
}

namespace {

Eigen::AlignedBox2d box(const Rect& r) {
  return Eigen::AlignedBox2d(Eigen::Vector2d(r.x_min, r.y_min), Eigen::Vector2d(r.x_max, r.y_max));
}

double heading_of(const geometry::NavState& x) { return std::atan2(x.R_WB(1, 0), x.R_WB(0, 0)); }

}  // namespace

Result<ScenarioPlanner> ScenarioPlanner::create(const Scenario& scenario, const World& world,
                                                const ClosedLoopOptions& options) {
  if (Status s = options.validate(); !s) return s;
  ScenarioPlanner p;
  p.scenario_ = &scenario;
  p.world_ = &world;
  p.candidates_ = options.candidates;
  p.candidates_.imu_period = options.nominal_imu_period;
  p.candidates_.keyframe_period = scenario.imu_per_keyframe() / scenario.imu.rate_hz;
  if (Status s = p.candidates_.validate(); !s) {
    return s.with_context("closed loop: nominal_imu_period must divide the keyframe period");
  }
  p.max_observations_ = options.max_observations_per_keyframe;
  p.threads_ = options.decision.threads;
  // The roadmap over the world, with its obstacles; known regions as via regions.
  planning::RoadmapOptions ro;
  ro.bounds = box(world.spec.area);
  ro.milestones = options.roadmap_milestones;
  for (const Region& r : world.spec.regions) {
    if (r.kind == RegionKind::kObstacle) ro.obstacles.push_back(box(r.area));
    if (r.kind == RegionKind::kKnown) p.via_.push_back({r.name, box(r.area)});
  }
  auto roadmap = planning::Roadmap::build(ro);
  if (!roadmap) return roadmap.status();
  p.roadmap_ = std::make_shared<const planning::Roadmap>(std::move(*roadmap));
  return p;
}

Result<PlanningProblem> ScenarioPlanner::problem(const graph::Values& estimate, int keyframe,
                                                 const std::vector<PlannedRobot>& robots) const {
  PlanningProblem out;
  out.future.max_observations_per_keyframe = max_observations_;
  out.future.relative_pose_distance = scenario_->mutual.max_distance;
  out.future.relative_pose_sigmas = scenario_->mutual.sigmas;
  out.future.image_width = scenario_->camera.width;
  out.future.image_height = scenario_->camera.height;
  for (const Landmark& l : world_->landmarks) {
    const Key key = Key::landmark(l.id);
    if (estimate.contains(key)) {
      out.future.landmarks[l.id] = {estimate.get<graph::Point3>(key).p_W, 0.0};
    } else if (l.known_region >= 0) {
      out.future.landmarks[l.id] = {
          l.p_W, world_->spec.regions[static_cast<std::size_t>(l.known_region)].prior_sigma};
    }
  }
  const auto k = static_cast<std::uint64_t>(keyframe);
  for (const PlannedRobot& r : robots) {
    const auto& x = estimate.get<geometry::NavState>(Key::nav_state(r.robot->id, k));
    const Eigen::Vector2d xy = x.p_WB.head<2>();
    const Eigen::Vector2d goal = r.goal->area.center();
    auto rs = planning::candidate_routes(*roadmap_, xy, goal, via_, candidates_);
    if (!rs) {
      out.invalid_start = "robot " + std::to_string(r.robot->id) + ": " + rs.status().message();
      return out;
    }
    std::vector<std::optional<Result<planning::CandidatePath>>> flown(rs->size());
    parallel_for(rs->size(), threads_, [&](std::size_t i) {
      flown[i].emplace(path_of((*rs)[i], estimate, keyframe, r));
    });
    // A route whose flight gave a waypoint up (inside the turning circle:
    // motion::fly) is not the route its family names, and as flown it
    // circles a full turn first: it is left out, and counted.
    std::vector<planning::CandidatePath> list;
    std::vector<planning::CandidateRoute> kept;
    for (std::size_t i = 0; i < flown.size(); ++i) {
      if (!*flown[i]) return flown[i]->status();
      if ((*flown[i])->waypoints_missed > 0) {
        ++out.dropped_routes;
        continue;
      }
      list.push_back(std::move(**flown[i]));
      kept.push_back(std::move((*rs)[i]));
    }
    if (list.empty()) {
      out.invalid_start = "robot " + std::to_string(r.robot->id) + ": every one of its " +
                          std::to_string(rs->size()) +
                          " candidate routes gives a waypoint up (inside its turning circle)";
      return out;
    }
    out.candidates.push_back(std::move(list));
    out.routes.push_back(std::move(kept));
    out.members.push_back({r.robot->role == RobotRole::kStrategic, goal});
    out.slots.push_back(r.slot);
  }
  return out;
}

Result<planning::CandidatePath> ScenarioPlanner::path_of(const planning::CandidateRoute& route,
                                                         const graph::Values& estimate,
                                                         int keyframe,
                                                         const PlannedRobot& r) const {
  const auto k = static_cast<std::uint64_t>(keyframe);
  const auto& x = estimate.get<geometry::NavState>(Key::nav_state(r.robot->id, k));
  const auto& c = estimate.get<geometry::ImuCalibration>(Key::calibration(r.robot->id, k));
  return planning::discretise(route, {r.robot->id, keyframe, x.p_WB.head<2>(), heading_of(x)},
                              r.robot->motion, box(r.goal->area), c,
                              scenario_->imu.noise_model().gravity_W, candidates_);
}

Result<std::unique_ptr<PlanningSnapshot>> planning_snapshot(Scenario scenario, int keyframe,
                                                            int run) {
  auto s = std::make_unique<PlanningSnapshot>();
  s->scenario = std::move(scenario);
  s->scenario.estimator.incremental = false;
  auto world = generate_world(s->scenario.world, s->scenario.seed);
  if (!world) return world.status();
  s->world = std::move(*world);
  const std::uint64_t seed = run_seed(s->scenario, run);
  auto team = keyframe == 0 ? team_at_start(s->scenario, s->world, seed)
                            : team_after_passive(s->scenario, s->world, seed, keyframe);
  if (!team)
    return team.status().with_context("planning snapshot at keyframe " + std::to_string(keyframe));
  s->team = std::move(*team);
  auto planner = ScenarioPlanner::create(s->scenario, s->world, ClosedLoopOptions{});
  if (!planner) return planner.status();
  std::vector<PlannedRobot> planned;
  for (std::size_t i = 0; i < s->scenario.robots.size(); ++i) {
    const RobotScenario& r = s->scenario.robots[i];
    planned.push_back({&r, s->world.spec.region("goal"), i});
    s->robots[r.id] = robot_options(s->scenario, r);
  }
  auto problem = planner->problem(s->team->estimate(), keyframe, planned);
  if (!problem) return problem.status();
  if (!problem->invalid_start.empty()) return invalid_argument(problem->invalid_start);
  s->problem = std::move(*problem);
  return s;
}

Result<std::unique_ptr<estimation::TeamEstimator>> team_at_start(const Scenario& scenario,
                                                                 const World& world,
                                                                 std::uint64_t seed) {
  estimation::SmootherOptions smoother;
  smoother.incremental = scenario.estimator.incremental;
  smoother.incremental_options = scenario.estimator.incremental_options;
  auto team = std::make_unique<estimation::TeamEstimator>(smoother, world.estimator_map(seed));
  const double dt = 1.0 / scenario.imu.rate_hz;
  for (const RobotScenario& r : scenario.robots) {
    auto traj = motion::fly(r.motion, dt, dt, scenario.imu.noise_model().gravity_W);
    if (!traj) return traj.status();
    Rng camera_rng(seed, Stream::kCamera, r.id);
    const geometry::NavState& truth = traj->samples.front().x;
    const estimation::RobotOptions o = robot_options(scenario, r);
    if (Status s = team->add_robot(o, prior_mean(o, truth, seed),
                                   observe(r.camera, world, truth, camera_rng));
        !s) {
      return s;
    }
  }
  if (!smoother.incremental && !team->solve().ok()) {
    return invalid_argument("team at start: the first solve failed");
  }
  return team;
}

namespace {

// Lockstep: each robot's estimator makes its batch when its turn comes
// (after the robots before it), and every node with its own replica fuses
// it. Every replica must then hold the same graph.
Status fuse_keyframe(const SimulatedKeyframe& frame,
                     std::vector<estimation::RobotEstimator>& estimators, Planner& planner,
                     bool shared) {
  for (std::size_t i = 0; i < estimators.size(); ++i) {
    if (Status s = estimators[i].on_sensors(frame.sensors[i]); !s) return s;
  }
  for (std::size_t i = 0; i < estimators.size(); ++i) {
    auto batch = estimators[i].poll();
    if (!batch) return batch.status();
    COBSP_CHECK(batch->has_value(), "robot " + std::to_string(estimators[i].robot()) +
                                        "'s estimator made no batch in its turn");
    if (shared) continue;  // fused for all by poll()
    for (std::size_t j = 0; j < estimators.size(); ++j) {
      if (j == i) continue;
      if (Status s = estimators[j].on_batch(**batch); !s) return s;
    }
    if (Status s = planner.on_batch(**batch); !s) return s;
  }
  for (const estimation::RobotEstimator& e : estimators) {
    COBSP_CHECK(e.replica().digest() == planner.replica().digest(),
                "robot " + std::to_string(e.robot()) + "'s replica differs from the planner's");
  }
  return Status::ok();
}

}  // namespace

void record_robot(const SimulatedKeyframe& frame, std::size_t i, const graph::Values& estimate,
                  const Eigen::MatrixXd& joint, const std::vector<std::uint32_t>& arrived,
                  RunResult& run) {
  const std::size_t n = frame.truth.size();
  const RobotTruth& t = frame.truth[i];
  const auto kf = static_cast<std::uint64_t>(t.keyframe);
  const auto& x = estimate.get<geometry::NavState>(Key::nav_state(t.robot, kf));
  const auto& c = estimate.get<geometry::ImuCalibration>(Key::calibration(t.robot, kf));
  KeyframeRecord rec = make_record(t.robot, t.keyframe, t.t, t.x, t.calibration, x, c, joint, i, n);
  rec.observations = t.observations;
  rec.known_observations = t.known_observations;
  run.records.push_back(rec);
  RobotPath& path = run.paths[i];
  path.truth.push_back(rec.p_true);
  path.estimate.push_back(rec.p_est);
  if (path.truth.size() > 1)
    path.length += (path.truth.back() - path.truth[path.truth.size() - 2]).norm();
  for (std::uint32_t robot : arrived) {
    if (robot == t.robot) {
      path.goal_keyframe = t.keyframe;  // it believes it has arrived
      path.length_to_goal = path.length;
    }
  }
}

void record_keyframe(const SimulatedKeyframe& frame, const graph::Values& estimate,
                     const Eigen::MatrixXd& joint, const std::vector<std::uint32_t>& arrived,
                     RunResult& run) {
  for (std::size_t i = 0; i < frame.truth.size(); ++i) {
    record_robot(frame, i, estimate, joint, arrived, run);
  }
}

Result<ClosedLoopResult> run_closed_loop(const Scenario& scenario, const World& world,
                                         std::uint64_t seed, const ClosedLoopOptions& options,
                                         const Progress& progress) {
  if (Status s = options.validate(); !s) return s;
  if (options.live) {
    return invalid_argument("closed loop: live runs only as a team over DDS (cobsp run --live)");
  }
  const auto start_time = std::chrono::steady_clock::now();
  const double dt = 1.0 / scenario.imu.rate_hz;
  const int per_keyframe = scenario.imu_per_keyframe();
  const int keyframes = scenario.keyframes();
  const double keyframe_period = per_keyframe * dt;
  const int replan_every =
      std::max(1, static_cast<int>(std::lround(options.replan_period / keyframe_period)));
  // The nodes, wired in memory: the sensors, one estimator per robot, the
  // planner.
  const bool shared = options.replicas == ClosedLoopOptions::Replicas::kShared;
  std::shared_ptr<estimation::TeamReplica> replica;
  if (shared) {
    auto r = estimation::TeamReplica::create(team_replica_options(scenario, world, seed));
    if (!r) return r.status().with_context("closed loop");
    replica = std::make_shared<estimation::TeamReplica>(std::move(*r));
  }
  auto planner = Planner::create(scenario, world, seed, options, replica);
  if (!planner) return planner.status().with_context("closed loop");
  auto sensors =
      SensorSimulator::create(scenario, world, seed, (replan_every + 2) * keyframe_period);
  if (!sensors) return sensors.status().with_context("closed loop");
  std::vector<estimation::RobotEstimator> estimators;
  for (const RobotScenario& r : scenario.robots) {
    auto e = shared ? estimation::RobotEstimator::create(r.id, replica)
                    : estimation::RobotEstimator::create(
                          r.id, team_replica_options(scenario, world, seed));
    if (!e) return e.status().with_context("closed loop");
    estimators.push_back(std::move(*e));
  }
  ClosedLoopResult out;
  out.run.seed = seed;
  for (const RobotScenario& r : scenario.robots) {
    RobotPath path;
    path.robot = r.id;
    out.run.paths.push_back(path);
  }
  for (int k = 0; k < keyframes; ++k) {
    auto frame = sensors->sense(k);
    if (!frame) return frame.status();
    const auto handed_over = std::chrono::steady_clock::now();
    if (Status s = fuse_keyframe(*frame, estimators, *planner, shared); !s) return s;
    if (options.measure_belief_latency) {
      for (const estimation::RobotEstimator& e : estimators) {
        if (auto belief = e.belief(); !belief) return belief.status();
        out.belief_latency_ms.push_back(std::chrono::duration<double, std::milli>(
                                            std::chrono::steady_clock::now() - handed_over)
                                            .count());
      }
    }
    auto decision = planner->decide(k);
    if (!decision) return decision.status();
    record_keyframe(*frame, decision->estimate, decision->joint, decision->arrived, out.run);
    for (const RouteCommand& route : decision->routes) {
      if (Status s = sensors->steer(route); !s) return s;
    }
    if (decision->plan) out.plans.push_back(std::move(*decision->plan));
    if (progress) progress(k + 1, keyframes);
    if (decision->mission_over) break;
  }
  out.run.retired_landmarks = planner->replica().estimator().retired_landmarks();
  out.run.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return out;
}

}  // namespace cobsp::sim
