// Closed-loop runs (planner + simulator + estimator in one process, no
// DDS): every replan_period the planner builds candidates from each active
// robot's current estimate (roadmap routes to its goal: straight and
// through each known region), evaluates them on the current joint belief
// and picks one per robot with the chosen method; the robots then fly their
// chosen routes with real synthetic measurements, steering by their
// estimates (the true flight is the planned one shifted by the estimation
// error at planning time), until the next plan.
//
// Expendable robots aim at the first strategic robot's goal; once every
// strategic robot's position sigma is below expendable_stop_sigma they stop
// cooperating (no longer planned; they fly on along their last route). A
// strategic robot has arrived when its estimate enters its goal region; it
// is no longer planned and flies on. Outputs are the passive runs' records
// plus the plans.
#pragma once

#include "cobsp_sim/passive_run.hpp"
#include "planning/decision.hpp"

namespace cobsp::sim {

struct ClosedLoopOptions {
  planning::PlanningMethod method = planning::PlanningMethod::kExpendableMr;
  double replan_period = 20.0;         // s
  double expendable_stop_sigma = 0.0;  // m, sqrt(trace P_position / 3); 0: never stop
  planning::CandidateOptions candidates;
  planning::DecisionOptions decision;
  int roadmap_milestones = 500;
  int max_observations_per_keyframe = 10;  // planning's feature budget
  Status validate() const;
};

struct PlanRecord {
  int keyframe = 0;
  double t = 0.0;                     // s
  std::vector<std::uint32_t> robots;  // planned, in order
  std::vector<std::string> families;  // chosen route family per robot
  std::vector<planning::CandidateOutcome> predicted;
  planning::PlanStatus status = planning::PlanStatus::kSolved;
  std::string message;
  double cost = 0.0;
  long evaluated = 0;
  double seconds = 0.0;  // planning time
};

struct ClosedLoopResult {
  RunResult run;
  std::vector<PlanRecord> plans;
};

Result<ClosedLoopResult> run_closed_loop(const Scenario& scenario, const World& world,
                                         std::uint64_t seed, const ClosedLoopOptions& options,
                                         const Progress& progress = {});

}  // namespace cobsp::sim
