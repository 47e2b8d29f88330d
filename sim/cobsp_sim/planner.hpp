// The planner node: a replica of the team's joint graph fed by the same
// MeasurementBatches as the estimators (the candidate evaluator needs
// landmarks and joint marginals that a Belief cannot carry). After every
// keyframe it has fused it reports the robots whose estimate entered their
// goal, and decides on the timer and on belief triggers (an adaptive
// weight that moved): one plan per team decision, a route per planned
// robot. Plain data in and out; the closed loop wires it in memory.
#pragma once

#include <optional>

#include "cobsp_sim/closed_loop.hpp"
#include "cobsp_sim/sensor_simulator.hpp"

namespace cobsp::sim {

struct PlannerOutput {
  int keyframe = 0;
  // The estimate and the joint marginal of every robot's [x, c] (15 each,
  // team order) at the keyframe, as the planner used them.
  graph::Values estimate;
  Eigen::MatrixXd joint;
  std::vector<std::uint32_t> arrived;  // strategic robots whose estimate entered the goal now
  std::vector<RouteCommand> routes;    // the arrived (straight on) and the newly planned
  std::optional<PlanRecord> plan;      // a team decision at this keyframe
  bool mission_over = false;           // every strategic robot has arrived
};

class Planner {
 public:
  // scenario and world must outlive it.
  // `replica`: one shared with the process's other nodes, or null for its own.
  static Result<Planner> create(const Scenario& scenario, const World& world, std::uint64_t seed,
                                const ClosedLoopOptions& options,
                                std::shared_ptr<estimation::TeamReplica> replica = nullptr);
  // Any robot's batch.
  Status on_batch(const msg::MeasurementBatch& batch);
  // After keyframe `keyframe` is fused (every robot's batch): arrivals and,
  // when due, a plan.
  Result<PlannerOutput> decide(int keyframe);
  const estimation::TeamReplica& replica() const { return *replica_; }

 private:
  struct PlannedMember {
    const RobotScenario* spec;
    const Region* goal;
    bool planned = true;  // not arrived, not stopped
    bool arrived = false;
    std::pair<double, double> alpha{-1.0, -1.0};  // (alpha_x, alpha_c) at the last plan
  };
  Planner(const Scenario& scenario, const ClosedLoopOptions& options, ScenarioPlanner planner,
          std::shared_ptr<estimation::TeamReplica> replica);
  // What moved a planned robot's adaptive weights since the last plan ("" if nothing).
  std::string belief_trigger(const Eigen::MatrixXd& joint,
                             std::vector<std::pair<double, double>>& alpha) const;
  Status plan(int keyframe, const graph::Values& estimate, PlanRecord& record,
              std::vector<RouteCommand>& routes);
  Result<planning::CandidateRoute> refine(int keyframe, const graph::Values& estimate,
                                          const PlanningProblem& problem,
                                          const std::vector<PlannedRobot>& planned,
                                          const planning::CandidateRoute& chosen,
                                          PlanRecord& record) const;
  planning::CandidateEvaluator::JointMarginal marginals() const;
  // ClosedLoopOptions::check_against_naive, into the record.
  Status check_against_naive(const planning::CandidateEvaluator& evaluator,
                             const std::vector<planning::TeamMember>& members,
                             const planning::TeamPlan& decision, const graph::Values& estimate,
                             const planning::FutureBeliefOptions& future, PlanRecord& record) const;

  const Scenario* scenario_;
  ClosedLoopOptions options_;
  ScenarioPlanner planner_;
  std::shared_ptr<estimation::TeamReplica> replica_;
  std::map<std::uint32_t, estimation::RobotOptions> robot_options_;
  std::vector<PlannedMember> members_;
  int replan_every_ = 1;  // keyframes
  int keyframes_ = 0;
  double dt_ = 0.0;               // s, IMU period
  int per_keyframe_ = 1;          // IMU samples
  double keyframe_period_ = 0.0;  // s
  int last_plan_ = -1;
};

// The team's replica options from the scenario: its robots in file order,
// the smoother, the estimator's map (drawn from the seed).
// `live`: the replica fuses batches as they arrive.
estimation::TeamReplicaOptions team_replica_options(const Scenario& scenario, const World& world,
                                                    std::uint64_t seed, bool live = false);

}  // namespace cobsp::sim
