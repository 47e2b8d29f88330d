// Planning objectives (thesis 4.7, 4.8, §5.1.3, 5.1, 5.2) over what a
// candidate's future belief predicts. Where the thesis leaves units open,
// the choices are ours (docs/planning.md):
//  - the soft bounds are on traces of covariances: beta_x = 150^2 m^2 on the
//    position, beta_c = (2 mg)^2 on the accelerometer bias;
//  - alpha = 1 - trace / beta, saturated to [0, 1] as the thesis defines it;
//  - each term is divided by its scale before they are added: distances
//    by distance_scale, the position trace by position_scale, the
//    accelerometer-bias trace by calibration_scale. The defaults make the
//    terms unitless (1 km; the traces by their bounds); thesis_units()
//    gives the thesis's literal (4.7)/(5.1)/(5.2), where M_Theta pathlen is
//    in m and tr(M_Sigma Lambda^-1 M_Sigma^T) in m^2 (and mg^2).
#pragma once

#include <vector>

#include "core/status.hpp"

namespace cobsp::planning {

enum class SingleRobotMethod : std::uint8_t { kShortestPath, kBsp, kBspCalib };
const char* to_string(SingleRobotMethod method);

// Which belief sets the adaptive weights alpha_x and alpha_c (thesis
// §5.1.3, alpha_k): the current one, the same for every candidate at a
// planning step, or each candidate's own predicted final belief. With the
// latter a candidate's uncertainty also switches its own goal term off, so
// the more uncertain of two candidates can cost less (docs/planning.md).
enum class AlphaFrom : std::uint8_t { kCurrentBelief, kCandidate };

struct ObjectiveOptions {
  AlphaFrom alpha_from = AlphaFrom::kCurrentBelief;
  double beta_x = 150.0 * 150.0;                        // m^2, position covariance trace bound
  double beta_c = (2 * 9.80665e-3) * (2 * 9.80665e-3);  // (m/s^2)^2, accel-bias trace bound
  double distance_scale = 1000.0;                       // m, divides path terms
  double position_scale = 150.0 * 150.0;                // m^2, divides the position term
  double calibration_scale = (2 * 9.80665e-3) * (2 * 9.80665e-3);  // (m/s^2)^2, the bias term
  double control_weight = 0.0;                                     // M_u, per rad of heading change
  // BSP-MR as the multi-robot BSP literature states (5.2) ("generally
  // considered with non-zero weights", thesis §5.2.2): constant M_Theta and
  // M_Sigma_x instead of the adaptive alpha_x (per distance_scale and per
  // position_scale).
  bool bsp_mr_fixed_weights = false;
  double bsp_mr_path_weight = 1.0;
  double bsp_mr_position_weight = 1.0;
  Status validate() const;
  // The thesis's own units: distances in m, position traces in m^2,
  // accelerometer-bias traces in mg^2 (bounds and control weight kept).
  ObjectiveOptions thesis_units() const;
};

// What a candidate leads to, from its future belief.
struct CandidateOutcome {
  double path_length = 0.0;       // m
  double goal_distance = 0.0;     // m, from the final nominal position to the goal
  double heading_change = 0.0;    // rad, sum of |heading changes| (control effort)
  double position_trace = 0.0;    // m^2, final position covariance trace
  double accel_bias_trace = 0.0;  // (m/s^2)^2, final accelerometer-bias covariance trace
  // The same traces in the current belief, at planning time.
  double current_position_trace = 0.0;    // m^2
  double current_accel_bias_trace = 0.0;  // (m/s^2)^2
};

struct CostTerms {
  double alpha_x = 0.0, alpha_c = 0.0;
  double goal = 0.0, control = 0.0, position = 0.0, calibration = 0.0;
  double total() const { return goal + control + position + calibration; }
};

// 1 - trace / beta in [0, 1].
double adaptive_alpha(double trace, double beta);
// alpha_x and alpha_c of an outcome, from the belief options.alpha_from names.
double alpha_x(const CandidateOutcome& outcome, const ObjectiveOptions& options);
double alpha_c(const CandidateOutcome& outcome, const ObjectiveOptions& options);

// (4.7) with the weights of §5.1.3: Shortest-Path (M_Theta = 1, the rest 0);
// BSP (M_Theta = alpha_x, M_Sigma_x^2 = 1 - alpha_x; calibration not in the
// belief); BSP-Calib (M_Theta = min(alpha_x, alpha_c), M_Sigma_x^2 =
// alpha_c (1 - alpha_x), M_Sigma_c^2 = 1 - alpha_c). The goal term is the
// way to the goal along the candidate: its length plus the distance left
// from its final position (||E Theta* - Theta^G||), so that candidates
// ending at the goal compare by length and shorter ones by what is left.
CostTerms single_robot_cost(SingleRobotMethod method, const CandidateOutcome& outcome,
                            const ObjectiveOptions& options);

// Teams. BSP-MR (4.13)/(5.2): every robot for itself, M_Theta pathlen^r +
// M_Sigma_x tr(Sigma^r) with its own alpha_x. Expendable-MR (4.14)/(5.1):
// strategic robots count their path (and remaining distance); expendable
// robots count the strategic robots' position uncertainty, weighted by
// (1 - alpha_x) of each strategic robot.
struct TeamMemberOutcome {
  bool strategic = true;
  CandidateOutcome outcome;
};
double bsp_mr_cost(const std::vector<TeamMemberOutcome>& team, const ObjectiveOptions& options);
double expendable_mr_cost(const std::vector<TeamMemberOutcome>& team,
                          const ObjectiveOptions& options);

}  // namespace cobsp::planning
