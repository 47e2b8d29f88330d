// Choosing one candidate per robot. Team methods search by certified
// branch and bound (certified_search on trace bounds: the exhaustive optimum
// with a certificate, docs/planning.md) where their cost allows; otherwise,
// or with `certified` off: two robots (20 x 20 by default) are
// searched exhaustively; above `max_exhaustive` combinations (three robots
// with 20 candidates each, 8000, would take ~20 s a plan), coordinate
// descent: from every robot's first candidate (the direct route), sweep the
// robots, each taking its best candidate with the others held, until a sweep
// changes nothing (every step is an exact joint evaluation; the result is a
// coordinate-wise minimum, not always the global one: tested against
// exhaustive search on small cases). A planner never hangs: it stops at its
// time limit with the best combination so far (kApproximate), or kTimeout
// if none was evaluated. Evaluations run on `threads` threads; the search
// takes their results in its own order, so the plan does not depend on the
// thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "planning/candidate_evaluator.hpp"
#include "planning/candidates.hpp"
#include "planning/objectives.hpp"

namespace cobsp::planning {

enum class PlanStatus : std::uint8_t { kSolved, kApproximate, kTimeout, kInvalidStart };
const char* to_string(PlanStatus status);

// The planning methods of the thesis: single robot (§5.1.3) and teams (§5.2.3).
enum class PlanningMethod : std::uint8_t { kShortestPath, kBsp, kBspCalib, kBspMr, kExpendableMr };
const char* to_string(PlanningMethod method);
Result<PlanningMethod> planning_method_from_string(const std::string& name);

// The trace lower bounds of a certified search where traces at zero prune
// no candidate (CandidateEvaluator): each candidate's own, from its summary
// alone (position_trace_own_lower_bound), or every other robot's
// candidates as copies beside it (position_trace_lower_bound: a little
// tighter, every summary needed, and 0 where relative poses join two other
// robots).
enum class LowerTraceBounds : std::uint8_t { kOwnSummary, kCopies };

struct DecisionOptions {
  ObjectiveOptions objective;
  double time_limit = 30.0;    // s
  long max_exhaustive = 1000;  // combinations searched exhaustively, at most
  int max_sweeps = 20;         // coordinate descent
  // Combinations evaluated at once (the same plan for any count: results
  // are taken in search order). Above 1 the cost must be safe to call
  // concurrently; plan()'s is.
  int threads = 1;
  static constexpr int kMaxThreads = 256;
  // Team methods whose cost is monotone in the robots' position traces (the
  // adaptive weights from the current belief): best-first search on exact
  // trace bounds (certified_search), the exhaustive optimum for any robot
  // count. Off: exhaustive, or coordinate descent above max_exhaustive.
  bool certified = true;
  // Combinations a certified search enumerates bounds for, at most; and
  // how many it evaluates between two pruning checks (a fixed number, so
  // that the search does not depend on `threads`).
  long max_certified = 1000000;
  int certified_batch = 4;
  // Where the certified search bounds with every trace at zero: a
  // candidate summarised for an evaluation also gets its own lower trace
  // bound (CandidateEvaluator::position_trace_own_lower_bound), and a
  // combination with it that comes up later is not evaluated when that
  // bound already puts it above the best. Only where the condensed belief
  // has at most this many dimensions (0: never): the bound needs the
  // whole belief's information, one inversion of that size (E5 keyframe
  // 120: 1230 dimensions, 116 ms, ~25 evaluations there; keyframe 60: 156,
  // under 1 ms).
  int own_bounds_max_prior = 600;
  // Own: on E5 within a few per cent of the copies' bounds and a tenth of
  // their cost (keyframe 0, BSP-MR: the decision 376 -> 263 ms), and only
  // the candidates whose traces count are summarised for them.
  LowerTraceBounds lower_trace_bounds = LowerTraceBounds::kOwnSummary;
  // Where own bounds apply (own_bounds_max_prior): first the noiseless
  // lower trace bound (CandidateEvaluator::position_trace_noiseless_lower_
  // bound: no summary), then the own one, each made for a candidate when a
  // combination with it comes up and the bounds made so far do not prune
  // it; with own trace bounds a candidate is then summarised for its bound
  // only where the cheaper one does not prune. On E5 at keyframe 0 the
  // straight routes' dead reckoning alone prunes them. Off: the own bounds
  // of every candidate whose trace counts, made before the search (as
  // before 2026-12-24).
  bool noiseless_bounds = true;
  // Where own bounds apply, on either route, after the noiseless bound and
  // instead of the own one (unless the candidate is summarised already),
  // the known-map bound
  // (CandidateEvaluator::position_trace_known_map_lower_bound: the IMU
  // chain as it is, every landmark known, no summary; its future factors
  // are kept for the candidate's summary): on E5 the own bound at keyframe
  // 0 and within 0.1% of it in the thesis layout, so the routes through the
  // known region stay unsummarised unless an evaluation needs them. Off: as
  // before 2026-12-25.
  bool known_map_bounds = true;
  Status validate() const;
};

using CombinationCost = std::function<Result<double>(const std::vector<std::size_t>&)>;

struct SearchResult {
  PlanStatus status = PlanStatus::kTimeout;
  std::string message;
  std::vector<std::size_t> choice;
  double cost = 0.0;
  long evaluated = 0;
  // The combinations evaluated, in search order (`evaluated` of them).
  std::vector<std::vector<std::size_t>> order;
  bool exhaustive = true;
  // certified_search: every combination not evaluated has a lower bound
  // above the best cost by more than the error margin, so the choice is
  // exhaustive search's (when status is kSolved).
  bool certified = false;
  long pruned = 0;
  // Noiseless lower trace bounds the search made (DecisionOptions::
  // noiseless_bounds).
  long noiseless_bounds = 0;
  long known_map_bounds = 0;  // and known-map ones (DecisionOptions::known_map_bounds)
  double margin = 0.0;        // relative: the evaluator's and the bounds' error, 10 kappa u
  // A team plan's certified search: the lower bounds it pruned by, "traces
  // at zero" (no belief needed: candidates it pruned are never summarised;
  // refined by the summarised candidates' own bounds, see
  // DecisionOptions::own_bounds_max_prior), "own trace bounds"
  // (CandidateEvaluator::position_trace_own_lower_bound) or "trace lower
  // bounds" (the copies': position_trace_lower_bound).
  std::string bounds;
  // Other evaluated combinations within the margin of the best: ties the
  // evaluator cannot order.
  std::vector<std::vector<std::size_t>> ties;
};

// Minimises cost over one index per robot (sizes[i] candidates for robot i).
SearchResult search_combinations(const std::vector<std::size_t>& sizes, const CombinationCost& cost,
                                 const DecisionOptions& options);

// Best-first branch and bound: `lower(c)` bounds combination c's cost from
// below (exactly, up to a relative error `margin` it reports with it, as
// `cost` reports its own through `error`); combinations are evaluated in
// increasing lower bound, in batches of options.threads, until the next
// lower bound exceeds the best cost by more than both errors: the result is
// the minimum exhaustive search finds (ties in cost broken as it breaks
// them, by the first in its order), certified. Time limit as above.
// `refined` (optional) is asked for a combination's bound again when it
// comes up for evaluation (once a best cost is known): a valid lower bound
// too, tighter as the search goes on (it may use what evaluations made);
// a combination it puts above the best by more than both errors is pruned
// without evaluation.
struct BoundedCost {
  double cost = 0.0;
  double error = 0.0;  // relative
};
// `refined` is asked for a combination's bound one step tighter than
// `current` (the one it came up at) each time it comes up: a valid lower
// bound (the search keeps the larger of it and the last), after which the
// combination goes back in the order at it; or nullopt when it can be
// tightened no further, and the combination is evaluated. So a bound is
// made only for a combination that is the least left (each call should do
// one step of work).
using CombinationBound = std::function<BoundedCost(const std::vector<std::size_t>&)>;
using RefinedBound = std::function<std::optional<BoundedCost>(const std::vector<std::size_t>&,
                                                              const BoundedCost& current)>;
using CertifiedCost = std::function<Result<BoundedCost>(const std::vector<std::size_t>&)>;
SearchResult certified_search(const std::vector<std::size_t>& sizes, const CombinationBound& lower,
                              const CertifiedCost& cost, const DecisionOptions& options,
                              const RefinedBound* refined = nullptr);

// A robot's part in the plan.
struct TeamMember {
  bool strategic = true;
  Eigen::Vector2d goal = Eigen::Vector2d::Zero();  // m
};

// One combination the search evaluated: what it predicts and costs.
struct EvaluatedCombination {
  std::vector<std::size_t> choice;         // candidate index per robot
  std::vector<CandidateOutcome> outcomes;  // per robot
  double cost = 0.0;
  double condition = 0.0;  // of its system (CombinationCovariance), 0 when none was solved
};

struct TeamPlan {
  SearchResult search;
  std::vector<CandidateOutcome> outcomes;  // per robot, for the chosen combination
  // Every combination evaluated, in search order (why the choice won).
  std::vector<EvaluatedCombination> evaluated;
  double seconds = 0.0;
};

// The outcome of robot slot r in a combination's joint final covariance;
// `current` is the robot's current covariance (CandidateEvaluator::
// current_covariance).
CandidateOutcome outcome_of(const CandidatePath& path, const Eigen::MatrixXd& final_covariance,
                            std::size_t slot, const Eigen::Vector2d& goal,
                            const Eigen::Matrix<double, 15, 15>& current);

// Shortest-Path, BSP and BSP-Calib plan one robot.
bool single_robot(PlanningMethod method);

// Which of a team member's adaptive weights, taken from the current belief,
// the method's cost uses: what re-planning on a new belief watches. None
// when the weights come from each candidate (AlphaFrom::kCandidate).
struct AdaptiveWeightsUsed {
  bool alpha_x = false, alpha_c = false;
};
AdaptiveWeightsUsed adaptive_weights_used(PlanningMethod method, bool strategic,
                                          const ObjectiveOptions& options);
// The method's cost of a combination's outcomes (one per team member).
double method_cost(PlanningMethod method, const std::vector<TeamMember>& team,
                   const std::vector<CandidateOutcome>& outcomes, const ObjectiveOptions& options);

// Plans with the evaluator's candidates. Single-robot methods need one robot.
Result<TeamPlan> plan(const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team,
                      PlanningMethod method, const DecisionOptions& options);

// A combination's joint final covariance (final_keys order) from another
// evaluator than the fast one: the naive one, the extended-precision
// reference.
using FinalCovariance =
    std::function<Result<Eigen::MatrixXd>(const std::vector<std::size_t>& choice)>;
// The same plan with every combination's covariance from `covariance`, by
// exhaustive search (options.certified ignored: the bounds are the fast
// evaluator's); the evaluator gives the candidates and current covariances.
Result<TeamPlan> plan_with(const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team,
                           PlanningMethod method, const DecisionOptions& options,
                           const FinalCovariance& covariance);
// The method's cost of one combination from its covariance (what both
// plans minimise).
Result<double> combination_cost(const CandidateEvaluator& evaluator,
                                const std::vector<TeamMember>& team, PlanningMethod method,
                                const ObjectiveOptions& options,
                                const std::vector<std::size_t>& choice,
                                const FinalCovariance& covariance);

// A decision against another's (the certified plan against the naive
// evaluator's exhaustive search), judged by a reference evaluator (extended
// precision) where they differ: the same choice; a tie (the reference costs
// of the two choices within twice the decision's margin of each other); the
// other wrong (the decision's choice better by more than that: the other
// evaluator's error, at least half the gap, ordered them otherwise); or the
// decision wrong.
struct DecisionAgreement {
  enum class Verdict : std::uint8_t { kSame, kTie, kOtherWrong, kDecisionWrong };
  Verdict verdict = Verdict::kSame;
  std::vector<std::size_t> other_choice;
  // Where they differ: the reference cost of the decision's choice less the
  // other's, relative to it, and the other evaluator's largest relative
  // error against the reference on the two.
  double reference_gap = 0.0;
  double other_error = 0.0;
};
const char* to_string(DecisionAgreement::Verdict verdict);
Result<DecisionAgreement> compare_decisions(const CandidateEvaluator& evaluator,
                                            const std::vector<TeamMember>& team,
                                            PlanningMethod method, const ObjectiveOptions& options,
                                            const TeamPlan& decision, const TeamPlan& other,
                                            const FinalCovariance& reference);

}  // namespace cobsp::planning
