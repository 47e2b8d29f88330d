#include "planning/refinement.hpp"

#include <cmath>

namespace cobsp::planning {

Status RefinementOptions::validate() const {
  if (max_iterations < 1) return invalid_argument("RefinementOptions.max_iterations must be >= 1");
  if (!(difference_step > 0) || !(min_step > 0) || !(max_step >= min_step)) {
    return invalid_argument(
        "RefinementOptions: difference_step and min_step must be > 0 m, max_step >= min_step");
  }
  return Status::ok();
}

Result<RefinementResult> refine_route(const CandidateRoute& route, const Eigen::Vector2d& start,
                                      const RouteCost& cost, const Roadmap& roadmap,
                                      const RefinementOptions& options) {
  if (Status s = options.validate(); !s) return s;
  if (route.waypoints.empty()) return invalid_argument("refine_route: the route has no goal");
  RefinementResult out;
  out.route = route;
  if (out.route.waypoints.size() == 1) {  // a via point to move
    out.route.waypoints.insert(out.route.waypoints.begin(),
                               0.5 * (start + out.route.waypoints.back()));
  }
  const std::size_t n = out.route.waypoints.size() - 1;  // movable via points
  auto valid = [&](const CandidateRoute& r) {
    Eigen::Vector2d from = start;
    for (const Eigen::Vector2d& w : r.waypoints) {
      if (!roadmap.valid_segment(from, w)) return false;
      from = w;
    }
    return true;
  };
  auto evaluate = [&](const CandidateRoute& r) -> Result<double> {
    ++out.evaluations;
    return cost(r);
  };
  auto c0 = evaluate(route);  // the route as given
  if (!c0) return c0.status().with_context("refine_route: the starting route");
  out.initial_cost = *c0;
  out.cost = *c0;
  if (out.route.waypoints.size() != route.waypoints.size()) {  // the same path, bendable
    auto c = evaluate(out.route);
    if (!c) return c.status().with_context("refine_route");
    out.cost = *c;
  }
  for (; out.iterations < options.max_iterations; ++out.iterations) {
    Eigen::VectorXd g(static_cast<Eigen::Index>(2 * n));
    for (std::size_t i = 0; i < n; ++i) {
      for (int a = 0; a < 2; ++a) {
        CandidateRoute plus = out.route, minus = out.route;
        plus.waypoints[i](a) += options.difference_step;
        minus.waypoints[i](a) -= options.difference_step;
        if (!valid(plus) || !valid(minus)) {
          g(static_cast<Eigen::Index>(2 * i) + a) = 0;
          continue;
        }
        auto cp = evaluate(plus), cm = evaluate(minus);
        if (!cp || !cm) return (cp ? cm : cp).status().with_context("refine_route: gradient");
        g(static_cast<Eigen::Index>(2 * i) + a) = (*cp - *cm) / (2 * options.difference_step);
      }
    }
    if (!(g.norm() > 0) || !g.allFinite()) {
      out.message = "zero gradient";
      break;
    }
    const Eigen::VectorXd dir = -g / g.norm();
    bool improved = false;
    for (double step = options.max_step; step >= options.min_step; step /= 2) {
      CandidateRoute trial = out.route;
      for (std::size_t i = 0; i < n; ++i) {
        trial.waypoints[i] += step * dir.segment<2>(static_cast<Eigen::Index>(2 * i));
      }
      if (!valid(trial)) continue;
      auto c = evaluate(trial);
      if (!c) return c.status().with_context("refine_route: line search");
      if (*c < out.cost) {
        out.cost = *c;
        out.route = trial;
        improved = true;
        break;
      }
    }
    if (!improved) {
      out.message = "no step of at least min_step lowers the cost";
      break;
    }
  }
  if (out.iterations == options.max_iterations) {
    out.status = PlanStatus::kApproximate;
    out.message = "max_iterations reached";
  }
  if (!(out.cost < out.initial_cost)) {  // never worse than the start
    out.route = route;
    out.cost = out.initial_cost;
  } else {
    out.route.family = route.family + " (refined)";
  }
  return out;
}

}  // namespace cobsp::planning
