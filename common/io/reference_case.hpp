// Loader for factor graphs in the reference format of
// ../shared/reference/gtsam (README.txt, README-two-robot.txt): the
// small_case layout (factors.txt, preintegrated.jsonl, initial_values.txt,
// landmarks.txt, truth_keyframes.txt) and its multi-robot form
// (two_robot_case: keys x<r>_<k>, per-robot files *_r<r>.*). GTSAM's
// variables map onto cobsp's: Pose3 x and velocity v of a keyframe are one
// NavState, bias b is the ImuCalibration (with [acc, gyro] reordered to
// [drift, bias]), l is a landmark. A single-robot case is robot 1.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "graph/factor_graph.hpp"

namespace cobsp::io {

struct ReferenceCase {
  std::string dir;
  graph::FactorGraph graph;
  graph::Values initial;
  std::vector<std::uint32_t> robots;
  std::uint32_t last_keyframe = 0;  // same for every robot
  // GTSAM's MAP estimate where the folder has one (map_estimate*.txt,
  // map_landmarks.txt), and map_summary.json.
  graph::Values gtsam_map;
  nlohmann::json summary;
  std::map<std::string, int> factor_counts;  // by factors.txt type
};

struct ReferenceCaseOptions {
  // Build the pose prior and between factors with GTSAM's Jacobian
  // shortcuts (graph::PoseJacobian::kGtsamShortcut), to reproduce GTSAM's
  // numbers; cobsp's estimator, and the default, use the exact Jacobians.
  bool gtsam_linearization = false;
};

Result<ReferenceCase> load_reference_case(const std::string& dir,
                                          const ReferenceCaseOptions& options = {});

// A variable name of the reference files ("x2_17", "v1_3", "b0", "l4758"):
// its kind letter (x pose, v velocity, b bias, l landmark) and the cobsp
// variable it is part of (x and v of a keyframe are one NavState).
struct ReferenceKey {
  char kind = 'l';
  graph::Key key;
};
Result<ReferenceKey> parse_reference_key(const std::string& name);

// A JSON vector, or row-major nested array, as a matrix (the reference
// files' format); 0x0 when it is not one (callers check the size).
Eigen::MatrixXd json_matrix(const nlohmann::json& j);

// GTSAM's tangent [rot, trans (body), vel, b_acc, b_gyro] of a robot state
// to cobsp's [dp_W, dv_W, dtheta, d, b]: x_cobsp = M x_gtsam at rotation
// R_WB. Covariances convert as M C M^T.
Eigen::Matrix<double, 15, 15> gtsam_to_cobsp_state(const Eigen::Matrix3d& R_WB);

}  // namespace cobsp::io
