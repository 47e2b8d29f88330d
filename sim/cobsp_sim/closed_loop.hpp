// Closed-loop runs (planner + simulator + estimator in one process, no
// DDS), composed of the nodes the services run (SensorSimulator,
// estimation::RobotEstimator per robot, Planner) wired in memory in
// lockstep: every replan_period the planner builds candidates from each active
// robot's current estimate (roadmap routes to its goal: straight and
// through each known region), evaluates them on the current joint belief
// and picks one per robot with the chosen method; the robots then fly their
// chosen routes with real synthetic measurements, steering by their
// estimates (the true flight is the planned one shifted by the estimation
// error at planning time), until the next plan.
//
// A plan is also made early when the current belief has moved a planned
// robot's adaptive weights (replan_on_alpha_change).
//
// Expendable robots aim at the first strategic robot's goal; once a plan
// predicts every strategic robot at its goal with a position sigma below
// expendable_stop_sigma, they stop (no longer planned: they fly on along
// the route of that plan). A
// strategic robot has arrived when its estimate enters its goal region; it
// is no longer planned and flies on; the run ends when every strategic
// robot has arrived (or at the scenario's duration). Outputs are the passive
// runs' records plus the plans.
#pragma once

#include <memory>
#include <optional>

#include "cobsp_sim/passive_run.hpp"
#include "planning/decision.hpp"
#include "planning/refinement.hpp"

namespace cobsp::sim {

struct ClosedLoopOptions {
  planning::PlanningMethod method = planning::PlanningMethod::kExpendableMr;
  double replan_period = 20.0;  // s
  // Receding horizon on a new belief: plan before the period is up when a
  // planned robot's adaptive weight alpha_x or alpha_c (from its current
  // belief, ObjectiveOptions' bounds) has moved by more than this since the
  // last plan, e.g. once the accelerometers are calibrated. 0: timer only.
  // Only the weights the method's cost uses (planning::adaptive_weights_used).
  double replan_on_alpha_change = 0.25;
  double expendable_stop_sigma =
      0.0;  // m, predicted sqrt(trace P_position / 3) at the goal; 0: never
  planning::CandidateOptions candidates;
  planning::DecisionOptions decision;
  int roadmap_milestones = 500;
  int max_observations_per_keyframe = 10;  // planning's feature budget
  // s, period of the planner's nominal IMU samples (the estimator gets the
  // scenario's rate): the nominal motion is piecewise constant-rate, so a
  // coarser period changes the future IMU factors little and costs 10x less.
  double nominal_imu_period = 0.05;
  // Single-robot methods: the chosen route is refined by gradient descent
  // over its via points (thesis §5.1); teams choose among candidates only.
  bool refine = true;
  planning::RefinementOptions refinement;
  // The nodes (sensors, an estimator per robot, the planner) run in one
  // process: sharing one replica of the joint graph, as intra-process
  // communication shares memory, or each with its own, as the services
  // run (every replica fuses every batch: 1.62x the time of a 40 s E5 run,
  // docs/performance.md).
  // The results are the same bit for bit either way.
  enum class Replicas : std::uint8_t { kShared, kPerNode };
  Replicas replicas = Replicas::kShared;
  // The team over DDS with --live: every replica fuses batches as they
  // arrive (estimation::TeamReplicaOptions::live) and the planner plans at
  // the newest complete keyframe. run_closed_loop is lockstep: it refuses it.
  bool live = false;
  // Evaluation only (docs/performance.md, "Belief latency"): after each
  // keyframe every robot's estimator also forms its Belief, and the wall
  // time from handing its SensorFrame over to holding that Belief is
  // recorded (ClosedLoopResult::belief_latency_ms): the in-memory
  // counterpart of the team over DDS's latency. Changes no result.
  bool measure_belief_latency = false;
  // Evaluation only (the decision checks, docs/planning.md): every team
  // decision is also made by exhaustive search on the naive evaluator (the
  // whole graph re-factored per combination: ~5 s a plan at E5's start) and
  // the two compared (planning::compare_decisions, the extended-precision
  // reference judging where they differ; PlanRecord::naive_check). Changes
  // no plan.
  bool check_against_naive = false;
  Status validate() const;
};

// The library's defaults with the scenario's planning section applied.
ClosedLoopOptions closed_loop_options(const Scenario& scenario, planning::PlanningMethod method);

struct PlanRecord {
  int keyframe = 0;
  double t = 0.0;                     // s
  std::string trigger;                // "start", "timer" or what changed in the belief
  std::vector<std::uint32_t> robots;  // planned, in order
  std::vector<std::string> families;  // chosen route family per robot
  std::vector<planning::CandidateOutcome> predicted;
  // What else was evaluated (candidate indices into candidate_families).
  std::vector<planning::EvaluatedCombination> alternatives;
  std::vector<std::vector<std::string>> candidate_families;  // per planned robot
  int dropped_routes = 0;  // left out: their flight gave a waypoint up (PlanningProblem)
  planning::PlanStatus status = planning::PlanStatus::kSolved;
  std::string message;
  double cost = 0.0;
  double refined_cost = 0.0;  // after refinement (single robot), else = cost
  long evaluated = 0;
  // Certified search (planning::certified_search): the combinations pruned
  // by bounds, the relative error margin, and the ties within it.
  bool certified = false;
  long pruned = 0;
  double margin = 0.0;
  std::vector<std::vector<std::size_t>> ties;
  // The bounds it pruned by (SearchResult::bounds) and the candidates it
  // summarised (CandidateEvaluator::summaries_made: those the bounds left).
  std::string bounds;
  std::size_t summarised = 0;
  double seconds = 0.0;         // planning time, of which:
  double setup_seconds = 0.0;   // candidates and the evaluator (condensed belief)
  double search_seconds = 0.0;  // summarising candidates as needed, evaluating, choosing
  // With ClosedLoopOptions::check_against_naive: the decision against the
  // naive evaluator's exhaustive search, and that search's time (s); or why
  // they could not be compared (a plan without a choice, a combination the
  // naive evaluator failed on): recorded, the run goes on.
  std::optional<planning::DecisionAgreement> naive_check;
  double naive_seconds = 0.0;
  std::string naive_check_error;
};

struct ClosedLoopResult {
  RunResult run;
  std::vector<PlanRecord> plans;
  // With measure_belief_latency: per robot-keyframe, in keyframe and team
  // order (ms, wall clock).
  std::vector<double> belief_latency_ms;
};

// The planning problem of the robots planned at a keyframe: their
// candidates built from the current estimate, and what the evaluator needs.
struct PlannedRobot {
  const RobotScenario* robot;
  const Region* goal;  // where its candidates lead
  std::size_t slot;    // its place among the scenario's robots
};
struct PlanningProblem {
  std::vector<std::vector<planning::CandidatePath>> candidates;  // per planned robot
  std::vector<std::vector<planning::CandidateRoute>> routes;
  std::vector<planning::TeamMember> members;
  std::vector<std::size_t> slots;
  planning::FutureBeliefOptions future;
  std::string invalid_start;  // non-empty: no candidates from a robot's start (why)
  int dropped_routes = 0;     // routes left out: their flight gave a waypoint up
};
class ScenarioPlanner {
 public:
  // Builds the roadmap over the scenario's world (obstacles, known regions
  // as via regions). scenario and world must outlive the planner.
  static Result<ScenarioPlanner> create(const Scenario& scenario, const World& world,
                                        const ClosedLoopOptions& options);
  Result<PlanningProblem> problem(const graph::Values& estimate, int keyframe,
                                  const std::vector<PlannedRobot>& robots) const;
  // One route flown from a robot's current estimate into keyframes.
  Result<planning::CandidatePath> path_of(const planning::CandidateRoute& route,
                                          const graph::Values& estimate, int keyframe,
                                          const PlannedRobot& robot) const;
  const planning::Roadmap& roadmap() const { return *roadmap_; }

 private:
  const Scenario* scenario_ = nullptr;
  const World* world_ = nullptr;
  std::shared_ptr<const planning::Roadmap> roadmap_;
  std::vector<planning::ViaRegion> via_;
  planning::CandidateOptions candidates_;
  int max_observations_ = 0;
  int threads_ = 1;  // routes flown at once
};

// Every robot's keyframe 0 (prior and first observations): a belief to plan
// from, for benchmarks and tests.
Result<std::unique_ptr<estimation::TeamEstimator>> team_at_start(const Scenario& scenario,
                                                                 const World& world,
                                                                 std::uint64_t seed);

// Every robot of a scenario planned at `keyframe` toward its "goal" region,
// as the closed loop builds the problem, on the belief at that keyframe (0:
// every robot's prior and first observations; later: after the passive
// flight so far) solved in batch, so that the naive evaluator re-linearises
// at the same estimate: for benchmarks and tests of the evaluators. Held by
// pointer (the problem points into the scenario and the world).
struct PlanningSnapshot {
  Scenario scenario;
  World world;
  std::unique_ptr<estimation::TeamEstimator> team;
  PlanningProblem problem;
  std::map<std::uint32_t, estimation::RobotOptions> robots;
};
Result<std::unique_ptr<PlanningSnapshot>> planning_snapshot(Scenario scenario, int keyframe,
                                                            int run = 0);

struct SimulatedKeyframe;
// A keyframe's records (the truth against the team's estimate and the
// joint marginal of every robot's [x, c], team order), the paths flown, and
// the arrivals (goal keyframe and path length to it).
void record_keyframe(const SimulatedKeyframe& frame, const graph::Values& estimate,
                     const Eigen::MatrixXd& joint, const std::vector<std::uint32_t>& arrived,
                     RunResult& run);
// The record of the robot in team slot i only (live: each robot's belief
// comes on its own).
void record_robot(const SimulatedKeyframe& frame, std::size_t i, const graph::Values& estimate,
                  const Eigen::MatrixXd& joint, const std::vector<std::uint32_t>& arrived,
                  RunResult& run);

Result<ClosedLoopResult> run_closed_loop(const Scenario& scenario, const World& world,
                                         std::uint64_t seed, const ClosedLoopOptions& options,
                                         const Progress& progress = {});

}  // namespace cobsp::sim
