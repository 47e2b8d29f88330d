#include "cobsp_sim/closed_loop.hpp"

#include <chrono>
#include <cmath>
#include <optional>
#include <set>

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
    parallel_for(rs->size(), threads_,
                 [&](std::size_t i) { flown[i].emplace(path_of((*rs)[i], estimate, keyframe, r)); });
    std::vector<planning::CandidatePath> list;
    for (auto& p : flown) {
      if (!*p) return p->status();
      list.push_back(std::move(**p));
    }
    out.candidates.push_back(std::move(list));
    out.routes.push_back(std::move(*rs));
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

Result<ClosedLoopResult> run_closed_loop(const Scenario& scenario, const World& world,
                                         std::uint64_t seed, const ClosedLoopOptions& options,
                                         const Progress& progress) {
  if (Status s = options.validate(); !s) return s;
  const auto start_time = std::chrono::steady_clock::now();
  const double dt = 1.0 / scenario.imu.rate_hz;
  const int per_keyframe = scenario.imu_per_keyframe();
  const int keyframes = scenario.keyframes();
  const double keyframe_period = per_keyframe * dt;
  const int replan_every =
      std::max(1, static_cast<int>(std::lround(options.replan_period / keyframe_period)));
  const Eigen::Vector3d gravity = scenario.imu.noise_model().gravity_W;

  auto planner = ScenarioPlanner::create(scenario, world, options);
  if (!planner) return planner.status().with_context("closed loop");
  struct RobotRun {
    const RobotScenario* spec;
    const Region* goal;
    std::vector<Eigen::Vector2d> route;
    std::string family = "scenario";
    motion::Trajectory truth;  // samples[k] at t = k dt, extended as planned
    std::vector<ImuSample> imu;
    geometry::ImuCalibration calibration;
    Rng imu_rng, camera_rng;
    bool planned = true;  // still planned (not arrived, not stopped)
  };
  const Region* team_goal = nullptr;
  for (const RobotScenario& r : scenario.robots) {
    if (r.role == RobotRole::kStrategic && !r.goal.empty()) {
      team_goal = world.spec.region(r.goal);
      break;
    }
  }
  if (team_goal == nullptr) return invalid_argument("closed loop: no strategic robot has a goal");
  std::vector<RobotRun> robots;
  for (const RobotScenario& r : scenario.robots) {
    RobotRun run{&r,
                 r.goal.empty() ? team_goal : world.spec.region(r.goal),
                 r.motion.waypoints,
                 "scenario",
                 {},
                 {},
                 {},
                 Rng(seed, Stream::kImuNoise, r.id),
                 Rng(seed, Stream::kCamera, r.id)};
    for (int i = 0; i < 3; ++i)
      run.calibration.gyro_drift(i) = r.imu.gyro_drift_sigma * run.imu_rng.normal();
    for (int i = 0; i < 3; ++i)
      run.calibration.accel_bias(i) = r.imu.accel_bias_sigma * run.imu_rng.normal();
    run.truth.dt = dt;
    run.truth.gravity_W = gravity;
    robots.push_back(std::move(run));
  }
  // Flies robot r from sample `from` along its route for `seconds`,
  // replacing what followed; measures the new segment.
  auto extend = [&](RobotRun& r, std::size_t from, double seconds) -> Status {
    motion::MotionSpec m = r.spec->motion;
    if (from > 0 || !r.truth.samples.empty()) {
      const geometry::NavState& x = r.truth.samples[from].x;
      m.start_xy = x.p_WB.head<2>();
      m.start_heading = heading_of(x);
    }
    m.waypoints = r.route;
    auto seg = motion::fly(m, seconds, dt, gravity);
    if (!seg) return seg.status();
    const ImuRun imu = measure_imu(r.spec->imu, *seg, r.calibration, r.imu_rng);
    r.truth.samples.resize(from);
    r.imu.resize(from);
    for (std::size_t n = 0; n < seg->samples.size(); ++n) {
      motion::TruthSample s = seg->samples[n];
      s.t = static_cast<double>(from + n) * dt;
      r.truth.samples.push_back(s);
    }
    r.imu.insert(r.imu.end(), imu.samples.begin(), imu.samples.end());
    return Status::ok();
  };
  const double segment = (replan_every + 2) * keyframe_period;
  for (RobotRun& r : robots) {
    if (Status s = extend(r, 0, segment); !s)
      return s.with_context("robot " + std::to_string(r.spec->id));
  }

  const std::set<std::uint64_t> known_ids = known_landmark_ids(world);
  estimation::SmootherOptions smoother;
  smoother.incremental = scenario.estimator.incremental;
  smoother.incremental_options = scenario.estimator.incremental_options;
  estimation::TeamEstimator team(smoother, world.estimator_map(seed));
  std::map<std::uint32_t, estimation::RobotOptions> robot_opts;
  for (const RobotRun& r : robots) robot_opts[r.spec->id] = robot_options(scenario, *r.spec);
  Rng mutual_rng(seed, Stream::kRelativePose);
  ClosedLoopResult out;
  out.run.seed = seed;
  for (const RobotRun& r : robots) {
    RobotPath path;
    path.robot = r.spec->id;
    out.run.paths.push_back(path);
  }

  // The adaptive weights (alpha_x, alpha_c) of each robot at the last plan.
  std::vector<std::pair<double, double>> planned_alpha(robots.size(), {-1.0, -1.0});
  int last_plan = -1;
  const planning::ObjectiveOptions& objective = options.decision.objective;
  for (int k = 0; k < keyframes; ++k) {
    const std::size_t sample = static_cast<std::size_t>(k) * static_cast<std::size_t>(per_keyframe);
    for (RobotRun& r : robots) {
      if (r.truth.samples.size() <= sample + static_cast<std::size_t>(per_keyframe)) {
        if (Status s = extend(r, sample, segment); !s) return s;
      }
    }
    std::vector<RobotKeyframeInput> inputs;
    for (RobotRun& r : robots) {
      const std::size_t first = k == 0 ? 0 : sample - static_cast<std::size_t>(per_keyframe);
      inputs.push_back({r.spec, &r.truth.samples[sample].x, r.imu.data() + first, sample - first,
                        &r.camera_rng, &robot_opts.at(r.spec->id)});
    }
    auto seen = add_team_keyframe(team, scenario, world, known_ids, inputs, mutual_rng, k, seed);
    if (!seen) return seen.status();
    const std::vector<int>& observed = seen->observed;
    const std::vector<int>& observed_known = seen->observed_known;
    std::vector<Key> keys;
    for (const RobotRun& r : robots) {
      keys.push_back(Key::nav_state(r.spec->id, static_cast<std::uint64_t>(k)));
      keys.push_back(Key::calibration(r.spec->id, static_cast<std::uint64_t>(k)));
    }
    auto joint = team.joint_marginal(keys);
    if (!joint) return joint.status().with_context("marginal at keyframe " + std::to_string(k));
    const graph::Values estimate = team.estimate();
    for (std::size_t i = 0; i < robots.size(); ++i) {
      RobotRun& r = robots[i];
      const geometry::NavState& truth = r.truth.samples[sample].x;
      const auto& x = estimate.get<geometry::NavState>(keys[2 * i]);
      const auto& c = estimate.get<geometry::ImuCalibration>(keys[2 * i + 1]);
      KeyframeRecord rec = make_record(r.spec->id, k, static_cast<double>(sample) * dt, truth,
                                       r.calibration, x, c, *joint, i, robots.size());
      rec.observations = observed[i];
      rec.known_observations = observed_known[i];
      out.run.records.push_back(rec);
      RobotPath& path = out.run.paths[i];
      path.truth.push_back(rec.p_true);
      path.estimate.push_back(rec.p_est);
      if (path.truth.size() > 1)
        path.length += (path.truth.back() - path.truth[path.truth.size() - 2]).norm();
      if (r.spec->role == RobotRole::kStrategic) {
        if (path.goal_keyframe < 0 && r.goal != nullptr &&
            r.goal->area.contains(x.p_WB.x(), x.p_WB.y())) {
          path.goal_keyframe = k;  // it believes it has arrived
          path.length_to_goal = path.length;
          r.planned = false;
          r.route.clear();  // straight on from here
          if (Status s = extend(r, sample, segment); !s) return s;
        }
      }
    }
    // Plan.
    bool any_strategic_planned = false;
    for (const RobotRun& r : robots)
      any_strategic_planned |= r.planned && r.spec->role == RobotRole::kStrategic;
    // The current weights; a plan is due on the timer or when they moved.
    std::vector<std::pair<double, double>> alpha(robots.size());
    std::string moved;
    for (std::size_t i = 0; i < robots.size(); ++i) {
      const auto o = static_cast<Eigen::Index>(15 * i);
      alpha[i] = {
          planning::adaptive_alpha(joint->block<3, 3>(o, o).trace(), objective.beta_x),
          planning::adaptive_alpha(joint->block<3, 3>(o + 12, o + 12).trace(), objective.beta_c)};
      const planning::AdaptiveWeightsUsed used = planning::adaptive_weights_used(
          options.method, robots[i].spec->role == RobotRole::kStrategic, objective);
      const double dx = used.alpha_x ? std::abs(alpha[i].first - planned_alpha[i].first) : 0.0;
      const double dc = used.alpha_c ? std::abs(alpha[i].second - planned_alpha[i].second) : 0.0;
      if (robots[i].planned && options.replan_on_alpha_change > 0 && last_plan >= 0 &&
          moved.empty() && std::max(dx, dc) > options.replan_on_alpha_change) {
        char why[160];
        const bool x = dx >= dc;
        std::snprintf(why, sizeof why, "belief: robot %u alpha_%c %.2f -> %.2f", robots[i].spec->id,
                      x ? 'x' : 'c', x ? planned_alpha[i].first : planned_alpha[i].second,
                      x ? alpha[i].first : alpha[i].second);
        moved = why;
      }
    }
    const bool timer = last_plan < 0 || k - last_plan >= replan_every;
    if ((timer || !moved.empty()) && any_strategic_planned && k + 1 < keyframes) {
      const auto plan_start = std::chrono::steady_clock::now();
      PlanRecord record;
      record.trigger = last_plan < 0 ? "start" : timer ? "timer" : moved;
      last_plan = k;
      planned_alpha = alpha;
      bool expendables_stop = false;
      record.keyframe = k;
      record.t = static_cast<double>(sample) * dt;
      std::vector<PlannedRobot> planned;
      for (std::size_t i = 0; i < robots.size(); ++i) {
        if (robots[i].planned) planned.push_back({robots[i].spec, robots[i].goal, i});
      }
      auto problem = planner->problem(estimate, k, planned);
      if (!problem) return problem.status().with_context("plan at keyframe " + std::to_string(k));
      auto& [candidates, routes, members, slots, future, invalid_start] = *problem;
      for (const PlannedRobot& p : planned) record.robots.push_back(p.robot->id);
      if (!invalid_start.empty()) {
        record.status = planning::PlanStatus::kInvalidStart;
        record.message = invalid_start;
      }
      if (record.status != planning::PlanStatus::kInvalidStart) {
        const bool single = planning::single_robot(options.method);
        if (single && candidates.size() != 1) {
          return invalid_argument(std::string("closed loop: ") +
                                  planning::to_string(options.method) +
                                  " plans one robot; the scenario has " +
                                  std::to_string(candidates.size()) + " to plan");
        }
        auto evaluator = planning::CandidateEvaluator::create(
            candidates, robot_opts, estimate, future,
            [&](const std::vector<Key>& ks) {
              return team.joint_marginal(ks, options.decision.threads);
            },
            options.decision.threads);
        if (!evaluator)
          return evaluator.status().with_context("plan at keyframe " + std::to_string(k));
        record.setup_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - plan_start).count();
        auto plan = planning::plan(*evaluator, members, options.method, options.decision);
        if (!plan) return plan.status().with_context("plan at keyframe " + std::to_string(k));
        record.search_seconds = plan->seconds;
        record.status = plan->search.status;
        record.message = plan->search.message;
        record.cost = plan->search.cost;
        record.evaluated = plan->search.evaluated;
        record.predicted = plan->outcomes;
        record.alternatives = std::move(plan->evaluated);
        for (const auto& robot_routes : routes) {
          auto& names = record.candidate_families.emplace_back();
          for (const planning::CandidateRoute& r : robot_routes) names.push_back(r.family);
        }
        record.refined_cost = plan->search.cost;
        // The stopping rule: the strategic robots will arrive localised
        // well enough without help.
        bool settled = options.expendable_stop_sigma > 0;
        for (std::size_t j = 0; j < members.size() && j < plan->outcomes.size(); ++j) {
          if (members[j].strategic &&
              !(std::sqrt(plan->outcomes[j].position_trace / 3) < options.expendable_stop_sigma)) {
            settled = false;
          }
        }
        expendables_stop = settled;
        std::vector<planning::CandidateRoute> chosen_routes;
        for (std::size_t j = 0; j < plan->search.choice.size(); ++j) {
          chosen_routes.push_back(routes[j][plan->search.choice[j]]);
        }
        if (single && options.refine && !chosen_routes.empty()) {
          const PlannedRobot& robot = planned.front();
          // The cost of a route: its path's future belief on the current one.
          const planning::RouteCost route_cost =
              [&](const planning::CandidateRoute& route) -> Result<double> {
            auto path = planner->path_of(route, estimate, k, robot);
            if (!path) return path.status();
            auto ev = planning::CandidateEvaluator::create(
                {{*path}}, robot_opts, estimate, future, [&](const std::vector<Key>& ks) {
                  return team.joint_marginal(ks, options.decision.threads);
                });
            if (!ev) return ev.status();
            auto P = options.method == planning::PlanningMethod::kShortestPath
                         ? Result<Eigen::MatrixXd>(Eigen::MatrixXd::Zero(15, 15))
                         : ev->final_covariance({0});
            if (!P) return P.status();
            return planning::method_cost(
                options.method, members,
                {planning::outcome_of(ev->candidate(0, 0), *P, 0, members[0].goal,
                                      ev->current_covariance(0))},
                options.decision.objective);
          };
          auto x = estimate.get<geometry::NavState>(keys[2 * slots[0]]);
          auto refined = planning::refine_route(chosen_routes[0], x.p_WB.head<2>(), route_cost,
                                                planner->roadmap(), options.refinement);
          if (!refined)
            return refined.status().with_context("refinement at keyframe " + std::to_string(k));
          chosen_routes[0] = refined->route;
          record.refined_cost = refined->cost;
          record.evaluated += refined->evaluations;
        }
        for (std::size_t j = 0; j < chosen_routes.size(); ++j) {
          RobotRun& r = robots[slots[j]];
          const planning::CandidateRoute& chosen = chosen_routes[j];
          record.families.push_back(chosen.family);
          // Steering by the estimate: the true flight is the plan shifted
          // by the current estimation error.
          const auto& x = estimate.get<geometry::NavState>(keys[2 * slots[j]]);
          const Eigen::Vector2d shift = (r.truth.samples[sample].x.p_WB - x.p_WB).head<2>();
          r.route.clear();
          for (const auto& w : chosen.waypoints) r.route.push_back(w + shift);
          r.family = chosen.family;
          if (Status s = extend(r, sample, segment); !s) return s;
        }
      }
      if (expendables_stop) {
        for (RobotRun& r : robots) {
          if (r.spec->role == RobotRole::kExpendable) r.planned = false;
        }
      }
      record.seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - plan_start).count();
      out.plans.push_back(record);
    }
    if (progress) progress(k + 1, keyframes);
    bool all_arrived = true;
    for (std::size_t i = 0; i < robots.size(); ++i) {
      if (robots[i].spec->role == RobotRole::kStrategic && out.run.paths[i].goal_keyframe < 0) {
        all_arrived = false;
      }
    }
    if (all_arrived) break;  // the mission is over
  }
  out.run.retired_landmarks = team.retired_landmarks();
  out.run.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return out;
}

}  // namespace cobsp::sim
