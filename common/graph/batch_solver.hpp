// Nonlinear least squares over a factor graph: Gauss-Newton or
// Levenberg-Marquardt on the sparse normal equations (CHOLMOD), with a solve
// summary as Ceres gives one. Expected outcomes are statuses; a singular
// system is an error that names the variable it broke down at.
#pragma once

#include <string>

#include "graph/factor_graph.hpp"

namespace cobsp::graph {

struct SolverOptions {
  enum class Method : std::uint8_t { kGaussNewton, kLevenbergMarquardt };
  Method method = Method::kLevenbergMarquardt;
  int max_iterations = 100;
  double relative_tolerance = 1e-12;  // stop: relative cost decrease below
  double absolute_tolerance = 1e-12;  // stop: cost decrease below
  // Stop: an accepted step's largest component below this (tangent units);
  // resolves flat directions that the cost cannot (with Gauss-Newton: LM's
  // damped steps are small for other reasons). 0: off.
  double step_tolerance = 0.0;
  double initial_lambda = 1e-5;  // LM damping, H + lambda I
  double lambda_factor = 10.0;
  double max_lambda = 1e10;
  Status validate() const;
};

enum class SolveStatus : std::uint8_t { kConverged, kMaxIterations, kNoProgress, kFailed };
const char* to_string(SolveStatus status);

struct SolveSummary {
  SolveStatus status = SolveStatus::kFailed;
  int iterations = 0;
  int linear_solves = 0;
  double initial_cost = 0.0;  // 0.5 chi-square
  double final_cost = 0.0;
  double seconds = 0.0;
  std::string message;
  bool ok() const {
    return status == SolveStatus::kConverged || status == SolveStatus::kMaxIterations;
  }
};

// Optimises values in place.
SolveSummary solve(const FactorGraph& graph, Values& values, const SolverOptions& options = {});

// Marginal covariances at values (the Laplace approximation): blocks of
// H^-1 from the Cholesky factor, never by inverting H.
class Marginals {
 public:
  static Result<Marginals> compute(const FactorGraph& graph, const Values& values);
  // Joint covariance of keys, in the given order (tangent layouts of each).
  Eigen::MatrixXd joint(const std::vector<Key>& keys, int threads = 1) const;
  Eigen::MatrixXd marginal(Key key) const { return joint({key}); }

 private:
  Ordering ordering_;
  std::shared_ptr<SparseCholesky> cholesky_;
};

}  // namespace cobsp::graph
