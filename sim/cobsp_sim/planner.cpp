#include "cobsp_sim/planner.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include "cobsp_sim/passive_run.hpp"

namespace cobsp::sim {

using graph::Key;

estimation::TeamReplicaOptions team_replica_options(const Scenario& scenario, const World& world,
                                                    std::uint64_t seed, bool live) {
  estimation::TeamReplicaOptions o;
  o.live = live;
  o.smoother.incremental = scenario.estimator.incremental;
  o.smoother.incremental_options = scenario.estimator.incremental_options;
  for (const RobotScenario& r : scenario.robots) o.robots.push_back(robot_options(scenario, r));
  o.landmarks = world.estimator_map(seed);
  return o;
}

Planner::Planner(const Scenario& scenario, const ClosedLoopOptions& options,
                 ScenarioPlanner planner, std::shared_ptr<estimation::TeamReplica> replica)
    : scenario_(&scenario),
      options_(options),
      planner_(std::move(planner)),
      replica_(std::move(replica)) {}

Result<Planner> Planner::create(const Scenario& scenario, const World& world, std::uint64_t seed,
                                const ClosedLoopOptions& options,
                                std::shared_ptr<estimation::TeamReplica> replica) {
  auto planner = ScenarioPlanner::create(scenario, world, options);
  if (!planner) return planner.status().with_context("planner");
  if (!replica) {
    auto own =
        estimation::TeamReplica::create(team_replica_options(scenario, world, seed, options.live));
    if (!own) return own.status().with_context("planner");
    replica = std::make_shared<estimation::TeamReplica>(std::move(*own));
  }
  const Region* team_goal = nullptr;
  for (const RobotScenario& r : scenario.robots) {
    if (r.role == RobotRole::kStrategic && !r.goal.empty()) {
      team_goal = world.spec.region(r.goal);
      break;
    }
  }
  if (team_goal == nullptr) return invalid_argument("closed loop: no strategic robot has a goal");
  Planner p(scenario, options, std::move(*planner), std::move(replica));
  for (const RobotScenario& r : scenario.robots) {
    p.members_.push_back({&r, r.goal.empty() ? team_goal : world.spec.region(r.goal)});
    p.robot_options_[r.id] = robot_options(scenario, r);
  }
  // As the sensors count time: samples of dt = 1 / rate.
  p.dt_ = 1.0 / scenario.imu.rate_hz;
  p.per_keyframe_ = scenario.imu_per_keyframe();
  p.keyframe_period_ = p.per_keyframe_ * p.dt_;
  p.replan_every_ =
      std::max(1, static_cast<int>(std::lround(options.replan_period / p.keyframe_period_)));
  p.keyframes_ = scenario.keyframes();
  return p;
}

Status Planner::on_batch(const msg::MeasurementBatch& batch) {
  if (Status s = replica_->offer(batch); !s) return s.with_context("planner");
  auto fused = replica_->advance();
  if (!fused) return fused.status().with_context("planner's replica");
  return Status::ok();
}

planning::CandidateEvaluator::JointMarginal Planner::marginals() const {
  return [this](const std::vector<Key>& ks) {
    return replica_->estimator().joint_marginal(ks, options_.decision.threads);
  };
}

std::string Planner::belief_trigger(const Eigen::MatrixXd& joint,
                                    std::vector<std::pair<double, double>>& alpha) const {
  const planning::ObjectiveOptions& objective = options_.decision.objective;
  std::string moved;
  for (std::size_t i = 0; i < members_.size(); ++i) {
    const PlannedMember& m = members_[i];
    const auto o = static_cast<Eigen::Index>(15 * i);
    alpha[i] = {
        planning::adaptive_alpha(joint.block<3, 3>(o, o).trace(), objective.beta_x),
        planning::adaptive_alpha(joint.block<3, 3>(o + 12, o + 12).trace(), objective.beta_c)};
    const planning::AdaptiveWeightsUsed used = planning::adaptive_weights_used(
        options_.method, m.spec->role == RobotRole::kStrategic, objective);
    const double dx = used.alpha_x ? std::abs(alpha[i].first - m.alpha.first) : 0.0;
    const double dc = used.alpha_c ? std::abs(alpha[i].second - m.alpha.second) : 0.0;
    if (m.planned && options_.replan_on_alpha_change > 0 && last_plan_ >= 0 && moved.empty() &&
        std::max(dx, dc) > options_.replan_on_alpha_change) {
      char why[160];
      const bool x = dx >= dc;
      std::snprintf(why, sizeof why, "belief: robot %u alpha_%c %.2f -> %.2f", m.spec->id,
                    x ? 'x' : 'c', x ? m.alpha.first : m.alpha.second,
                    x ? alpha[i].first : alpha[i].second);
      moved = why;
    }
  }
  return moved;
}

Result<PlannerOutput> Planner::decide(int k) {
  // Live: keyframes complete in order and the planner decides each, but
  // plans only at the newest (a plan for a keyframe already behind it
  // would start robots where they no longer are).
  const bool live = replica_->options().live;
  const bool behind = live && replica_->keyframes_complete() > k + 1;
  if (replica_->keyframes_complete() < k + 1 ||
      (!live && replica_->keyframes_complete() != k + 1)) {
    return invalid_argument("planner: keyframe " + std::to_string(k) + " is not fused (" +
                            std::to_string(replica_->keyframes_complete()) + " are)");
  }
  PlannerOutput out;
  out.keyframe = k;
  const auto kf = static_cast<std::uint64_t>(k);
  std::vector<Key> keys;
  for (const PlannedMember& m : members_) {
    keys.push_back(Key::nav_state(m.spec->id, kf));
    keys.push_back(Key::calibration(m.spec->id, kf));
  }
  auto joint = replica_->estimator().joint_marginal(keys);
  if (!joint) return joint.status().with_context("marginal at keyframe " + std::to_string(k));
  out.joint = std::move(*joint);
  out.estimate = replica_->estimator().estimate();
  // Arrivals: a strategic robot whose estimate entered its goal flies on straight.
  for (std::size_t i = 0; i < members_.size(); ++i) {
    PlannedMember& m = members_[i];
    if (m.spec->role != RobotRole::kStrategic || m.arrived || m.goal == nullptr) continue;
    const auto& x = out.estimate.get<geometry::NavState>(keys[2 * i]);
    if (m.goal->area.contains(x.p_WB.x(), x.p_WB.y())) {
      m.arrived = true;
      m.planned = false;
      out.arrived.push_back(m.spec->id);
      out.routes.push_back({m.spec->id, k, {}, x.p_WB});
    }
  }
  bool any_strategic_planned = false, all_arrived = true;
  for (const PlannedMember& m : members_) {
    any_strategic_planned |= m.planned && m.spec->role == RobotRole::kStrategic;
    all_arrived &= m.spec->role != RobotRole::kStrategic || m.arrived;
  }
  std::vector<std::pair<double, double>> alpha(members_.size());
  const std::string moved = belief_trigger(out.joint, alpha);
  const bool timer = last_plan_ < 0 || k - last_plan_ >= replan_every_;
  if ((timer || !moved.empty()) && any_strategic_planned && k + 1 < keyframes_ && !behind) {
    PlanRecord record;
    record.trigger = last_plan_ < 0 ? "start" : timer ? "timer" : moved;
    last_plan_ = k;
    for (std::size_t i = 0; i < members_.size(); ++i) members_[i].alpha = alpha[i];
    if (Status s = plan(k, out.estimate, record, out.routes); !s) return s;
    out.plan = std::move(record);
  }
  out.mission_over = all_arrived;
  return out;
}

Status Planner::plan(int k, const graph::Values& estimate, PlanRecord& record,
                     std::vector<RouteCommand>& routes_out) {
  const auto plan_start = std::chrono::steady_clock::now();
  const std::string at = "plan at keyframe " + std::to_string(k);
  record.keyframe = k;
  record.t =
      static_cast<double>(static_cast<std::size_t>(k) * static_cast<std::size_t>(per_keyframe_)) *
      dt_;
  std::vector<PlannedRobot> planned;
  for (std::size_t i = 0; i < members_.size(); ++i) {
    if (members_[i].planned) planned.push_back({members_[i].spec, members_[i].goal, i});
  }
  for (const PlannedRobot& p : planned) record.robots.push_back(p.robot->id);
  auto problem = planner_.problem(estimate, k, planned);
  if (!problem) return problem.status().with_context(at);
  const auto& [candidates, routes, members, slots, future, invalid_start, dropped] = *problem;
  record.dropped_routes = dropped;
  bool expendables_stop = false;
  if (!invalid_start.empty()) {
    record.status = planning::PlanStatus::kInvalidStart;
    record.message = invalid_start;
  } else {
    const bool single = planning::single_robot(options_.method);
    if (single && candidates.size() != 1) {
      return invalid_argument(std::string("closed loop: ") + planning::to_string(options_.method) +
                              " plans one robot; the scenario has " +
                              std::to_string(candidates.size()) + " to plan");
    }
    auto evaluator = planning::CandidateEvaluator::create(
        candidates, robot_options_, estimate, future, marginals(), options_.decision.threads);
    if (!evaluator) return evaluator.status().with_context(at);
    record.setup_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - plan_start).count();
    auto plan = planning::plan(*evaluator, members, options_.method, options_.decision);
    if (!plan) return plan.status().with_context(at);
    record.search_seconds = plan->seconds;
    record.status = plan->search.status;
    record.message = plan->search.message;
    record.cost = plan->search.cost;
    record.evaluated = plan->search.evaluated;
    record.certified = plan->search.certified;
    record.pruned = plan->search.pruned;
    record.margin = plan->search.margin;
    record.ties = plan->search.ties;
    record.bounds = plan->search.bounds;
    record.summarised = evaluator->summaries_made();
    record.predicted = plan->outcomes;
    if (options_.check_against_naive &&
        options_.method != planning::PlanningMethod::kShortestPath) {
      if (Status s = check_against_naive(*evaluator, members, *plan, estimate, future, record);
          !s) {
        record.naive_check_error = s.message();  // a check, not the plan: the run goes on
      }
    }
    record.alternatives = std::move(plan->evaluated);
    for (const auto& robot_routes : routes) {
      auto& names = record.candidate_families.emplace_back();
      for (const planning::CandidateRoute& r : robot_routes) names.push_back(r.family);
    }
    record.refined_cost = plan->search.cost;
    // The stopping rule: the strategic robots will arrive localised well
    // enough without help.
    bool settled = options_.expendable_stop_sigma > 0;
    for (std::size_t j = 0; j < members.size() && j < plan->outcomes.size(); ++j) {
      if (members[j].strategic &&
          !(std::sqrt(plan->outcomes[j].position_trace / 3) < options_.expendable_stop_sigma)) {
        settled = false;
      }
    }
    expendables_stop = settled;
    std::vector<planning::CandidateRoute> chosen;
    for (std::size_t j = 0; j < plan->search.choice.size(); ++j) {
      chosen.push_back(routes[j][plan->search.choice[j]]);
    }
    if (single && options_.refine && !chosen.empty()) {
      auto refined = refine(k, estimate, *problem, planned, chosen[0], record);
      if (!refined) return refined.status();
      chosen[0] = std::move(*refined);
    }
    const auto kf = static_cast<std::uint64_t>(k);
    for (std::size_t j = 0; j < chosen.size(); ++j) {
      const std::uint32_t id = members_[slots[j]].spec->id;
      record.families.push_back(chosen[j].family);
      const auto& x = estimate.get<geometry::NavState>(Key::nav_state(id, kf));
      routes_out.push_back({id, k, chosen[j].waypoints, x.p_WB});
    }
  }
  if (expendables_stop) {
    for (PlannedMember& m : members_) {
      if (m.spec->role == RobotRole::kExpendable) m.planned = false;
    }
  }
  record.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - plan_start).count();
  return Status::ok();
}

Status Planner::check_against_naive(const planning::CandidateEvaluator& evaluator,
                                    const std::vector<planning::TeamMember>& members,
                                    const planning::TeamPlan& decision,
                                    const graph::Values& estimate,
                                    const planning::FutureBeliefOptions& future,
                                    PlanRecord& record) const {
  const auto start = std::chrono::steady_clock::now();
  const graph::FactorGraph& graph = replica_->estimator().graph();
  const planning::FinalCovariance naive = [&](const std::vector<std::size_t>& c) {
    return planning::naive_final_covariance(graph, estimate, evaluator.paths(c), robot_options_,
                                            future);
  };
  // A check runs to the end: the decision's time limit is not its own (on a
  // loaded machine the naive search of a late E5 plan passed 30 s).
  planning::DecisionOptions exhaustive = options_.decision;
  exhaustive.time_limit = std::numeric_limits<double>::max();
  auto by_naive = planning::plan_with(evaluator, members, options_.method, exhaustive, naive);
  if (!by_naive) return by_naive.status().with_context("the naive exhaustive search");
  record.naive_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const planning::FinalCovariance reference = [&](const std::vector<std::size_t>& c) {
    return planning::reference_final_covariance(marginals(), estimate, evaluator.paths(c),
                                                robot_options_, future);
  };
  auto agreement =
      planning::compare_decisions(evaluator, members, options_.method, options_.decision.objective,
                                  decision, *by_naive, reference);
  if (!agreement) return agreement.status();
  record.naive_check = std::move(*agreement);
  return Status::ok();
}

// Single-robot methods: the chosen route refined by gradient descent over
// its via points (thesis 5.1).
Result<planning::CandidateRoute> Planner::refine(int k, const graph::Values& estimate,
                                                 const PlanningProblem& problem,
                                                 const std::vector<PlannedRobot>& planned,
                                                 const planning::CandidateRoute& chosen,
                                                 PlanRecord& record) const {
  const PlannedRobot& robot = planned.front();
  // The cost of a route: its path's future belief on the current one.
  const planning::RouteCost route_cost =
      [&](const planning::CandidateRoute& route) -> Result<double> {
    auto path = planner_.path_of(route, estimate, k, robot);
    if (!path) return path.status();
    auto ev = planning::CandidateEvaluator::create({{*path}}, robot_options_, estimate,
                                                   problem.future, marginals());
    if (!ev) return ev.status();
    auto P = options_.method == planning::PlanningMethod::kShortestPath
                 ? Result<planning::CombinationCovariance>(
                       planning::CombinationCovariance{Eigen::MatrixXd::Zero(15, 15), 0.0})
                 : ev->final_covariance({0});
    if (!P) return P.status();
    return planning::method_cost(
        options_.method, problem.members,
        {planning::outcome_of(ev->candidate(0, 0), P->covariance, 0, problem.members[0].goal,
                              ev->current_covariance(0))},
        options_.decision.objective);
  };
  const auto& x = estimate.get<geometry::NavState>(
      Key::nav_state(members_[problem.slots[0]].spec->id, static_cast<std::uint64_t>(k)));
  auto refined = planning::refine_route(chosen, x.p_WB.head<2>(), route_cost, planner_.roadmap(),
                                        options_.refinement);
  if (!refined) return refined.status().with_context("refinement at keyframe " + std::to_string(k));
  record.refined_cost = refined->cost;
  record.evaluated += refined->evaluations;
  return refined->route;
}

}  // namespace cobsp::sim
