// Compares an estimate of a reference case with GTSAM's results in the same
// folder: cost function, MAP estimate, and the marginals map_summary.json
// lists. Used by the reference tests and by the cobsp-reference tool.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "graph/batch_solver.hpp"
#include "io/reference_case.hpp"

namespace cobsp::io {

struct MarginalComparison {
  std::string name;           // map_summary.json key
  double relative_error = 0;  // Frobenius, ours vs GTSAM's (converted)
  double trace_ours = 0, trace_gtsam = 0;
};

struct ReferenceComparison {
  double cost = 0;               // ours at our MAP (0.5 chi-square)
  double gtsam_cost = 0;         // GTSAM's final error
  double cost_at_gtsam_map = 0;  // our cost function at GTSAM's MAP
  double newton_decrement = 0;   // at our MAP: what the cost could still fall
  double newton_decrement_at_gtsam_map = 0;
  double whitened_distance = 0;  // sqrt(d^T H d) between the two MAPs
  double max_position_diff = 0;  // m
  double max_rotation_diff = 0;  // rad
  double max_velocity_diff = 0;  // m/s
  double max_calibration_diff = 0;
  double max_landmark_diff = 0;  // m
  // At GTSAM's MAP (same linearisation point): each listed marginal, and the
  // joint of every robot's last state and calibration (cobsp layout).
  std::vector<MarginalComparison> marginals;
  Eigen::MatrixXd joint_last, joint_last_gtsam;
  // Largest difference of the robots' cross-correlation coefficients.
  double max_cross_correlation_diff = 0;
};

Result<ReferenceComparison> compare_with_gtsam(const ReferenceCase& rc, const graph::Values& map);

// GTSAM's MAP where it has one, else the initial values (for linearising).
graph::Values gtsam_map_values(const ReferenceCase& rc);

}  // namespace cobsp::io
