#include "planning/objectives.hpp"

#include <algorithm>
#include <cmath>

namespace cobsp::planning {

const char* to_string(SingleRobotMethod method) {
  switch (method) {
    case SingleRobotMethod::kShortestPath:
      return "Shortest-Path";
    case SingleRobotMethod::kBsp:
      return "BSP";
    case SingleRobotMethod::kBspCalib:
      return "BSP-Calib";
  }
  return "unknown";
}

Status ObjectiveOptions::validate() const {
  for (double v : {beta_x, beta_c, distance_scale, position_scale, calibration_scale}) {
    if (!(v > 0 && std::isfinite(v))) {
      return invalid_argument(
          "ObjectiveOptions: beta_x, beta_c, distance_scale, position_scale and "
          "calibration_scale must be finite and > 0");
    }
  }
  for (double v : {control_weight, bsp_mr_path_weight, bsp_mr_position_weight}) {
    if (!(v >= 0 && std::isfinite(v))) {
      return invalid_argument(
          "ObjectiveOptions: control_weight, bsp_mr_path_weight and bsp_mr_position_weight must "
          "be finite and >= 0");
    }
  }
  return Status::ok();
}

ObjectiveOptions ObjectiveOptions::thesis_units() const {
  ObjectiveOptions o = *this;
  o.distance_scale = 1.0;                         // m
  o.position_scale = 1.0;                         // m^2
  o.calibration_scale = 9.80665e-3 * 9.80665e-3;  // 1 mg^2 in (m/s^2)^2
  return o;
}

double adaptive_alpha(double trace, double beta) {
  return std::clamp(1.0 - trace / beta, 0.0, 1.0);
}

double alpha_x(const CandidateOutcome& o, const ObjectiveOptions& options) {
  return adaptive_alpha(
      options.alpha_from == AlphaFrom::kCandidate ? o.position_trace : o.current_position_trace,
      options.beta_x);
}

double alpha_c(const CandidateOutcome& o, const ObjectiveOptions& options) {
  return adaptive_alpha(
      options.alpha_from == AlphaFrom::kCandidate ? o.accel_bias_trace : o.current_accel_bias_trace,
      options.beta_c);
}

CostTerms single_robot_cost(SingleRobotMethod method, const CandidateOutcome& o,
                            const ObjectiveOptions& options) {
  CostTerms c;
  c.alpha_x = alpha_x(o, options);
  c.alpha_c = alpha_c(o, options);
  const double path = (o.path_length + o.goal_distance) / options.distance_scale;
  const double position = o.position_trace / options.position_scale;
  const double calibration = o.accel_bias_trace / options.calibration_scale;
  c.control = options.control_weight * o.heading_change;
  switch (method) {
    case SingleRobotMethod::kShortestPath:
      c.goal = path;
      break;
    case SingleRobotMethod::kBsp:
      c.goal = c.alpha_x * path;
      c.position = (1 - c.alpha_x) * position;
      break;
    case SingleRobotMethod::kBspCalib:
      c.goal = std::min(c.alpha_x, c.alpha_c) * path;
      c.position = c.alpha_c * (1 - c.alpha_x) * position;
      c.calibration = (1 - c.alpha_c) * calibration;
      break;
  }
  return c;
}

double bsp_mr_cost(const std::vector<TeamMemberOutcome>& team, const ObjectiveOptions& options) {
  double total = 0;
  for (const TeamMemberOutcome& m : team) {
    const CandidateOutcome& o = m.outcome;
    const double alpha = alpha_x(o, options);
    const double path_weight = options.bsp_mr_fixed_weights ? options.bsp_mr_path_weight : alpha;
    const double position_weight =
        options.bsp_mr_fixed_weights ? options.bsp_mr_position_weight : 1 - alpha;
    total += path_weight * (o.path_length + o.goal_distance) / options.distance_scale +
             position_weight * o.position_trace / options.position_scale +
             options.control_weight * o.heading_change;
  }
  return total;
}

double expendable_mr_cost(const std::vector<TeamMemberOutcome>& team,
                          const ObjectiveOptions& options) {
  double total = 0;
  for (const TeamMemberOutcome& m : team) {
    if (!m.strategic) continue;
    const auto& o = m.outcome;
    total += (o.path_length + o.goal_distance) / options.distance_scale +
             options.control_weight * o.heading_change;
    // The expendable robots' share: the strategic robot's uncertainty.
    const double alpha = alpha_x(o, options);
    bool any_expendable = false;
    for (const TeamMemberOutcome& e : team) any_expendable = any_expendable || !e.strategic;
    if (any_expendable) total += (1 - alpha) * o.position_trace / options.position_scale;
  }
  return total;
}

}  // namespace cobsp::planning
