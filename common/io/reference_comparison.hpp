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

// Each factor's linearisation at GTSAM's MAP against GTSAM's own
// (map_linearization.jsonl, README.txt section 8), per factors.txt type.
// Ours is converted to GTSAM's tangents (Pose3 [rot, trans_body], velocity,
// bias [acc, gyro], point) and compared by what does not depend on how a
// noise model is square-rooted or the residual rows are ordered: the
// factor's information A'A, its gradient A'b and its cost |b|^2/2 (A, b
// whitened; b = -error).
struct FactorLinearizationComparison {
  std::string type;
  int factors = 0;
  double max_information_error = 0;  // relative Frobenius of A'A
  // |A'b (ours) - A'b (GTSAM)| / (|A| max(1, |b|)) and
  // ||b|^2 (ours) - |b|^2 (GTSAM)| / max(1, |b|^2): relative where the
  // whitened residual exceeds one sigma, in sigmas below it (at a MAP some
  // residuals are 1e-11 sigma, rounding on both sides).
  double max_gradient_error = 0;
  double max_cost_error = 0;
  int worst_factor = -1;  // factors.txt order (0-based), largest information error
};
Result<std::vector<FactorLinearizationComparison>> compare_linearization(const ReferenceCase& rc);

// GTSAM's MAP where it has one, else the initial values (for linearising).
graph::Values gtsam_map_values(const ReferenceCase& rc);

}  // namespace cobsp::io
