// Local refinement of a single robot's chosen route (thesis §5.1: gradient
// descent in the outer layer, inference in the inner one). The controls are
// the heading commands, which the motion model derives from the route's via
// points, so the descent moves the via points: central-difference gradient
// of the cost of the path they produce, a step along its negative of at
// most `max_step`, halved until the cost decreases (backtracking), until no
// step of at least `min_step` helps. A direct route gets one via point
// half-way, so that it can bend. Moves that leave the roadmap's free space
// are refused. The result is never worse than the start.
#pragma once

#include <functional>

#include "planning/candidates.hpp"
#include "planning/decision.hpp"

namespace cobsp::planning {

struct RefinementOptions {
  int max_iterations = 8;
  double difference_step = 20.0;  // m, central differences
  double max_step = 150.0;        // m, first trial step per iteration
  double min_step = 10.0;         // m
  Status validate() const;
};

struct RefinementResult {
  CandidateRoute route;
  double initial_cost = 0.0, cost = 0.0;
  int iterations = 0;
  int evaluations = 0;
  PlanStatus status = PlanStatus::kSolved;  // kApproximate: stopped at max_iterations
  std::string message;
};

using RouteCost = std::function<Result<double>(const CandidateRoute&)>;

Result<RefinementResult> refine_route(const CandidateRoute& route, const Eigen::Vector2d& start,
                                      const RouteCost& cost, const Roadmap& roadmap,
                                      const RefinementOptions& options);

}  // namespace cobsp::planning
