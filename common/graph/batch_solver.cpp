#include "graph/batch_solver.hpp"

#include <chrono>
#include <cmath>

namespace cobsp::graph {

const char* to_string(SolveStatus status) {
  switch (status) {
    case SolveStatus::kConverged:
      return "converged";
    case SolveStatus::kMaxIterations:
      return "max iterations";
    case SolveStatus::kNoProgress:
      return "no progress";
    case SolveStatus::kFailed:
      return "failed";
  }
  return "unknown";
}

Status SolverOptions::validate() const {
  if (max_iterations < 1) return invalid_argument("SolverOptions.max_iterations must be >= 1");
  if (!(relative_tolerance >= 0.0) || !(absolute_tolerance >= 0.0) || !(step_tolerance >= 0.0)) {
    return invalid_argument("SolverOptions tolerances must be >= 0");
  }
  if (!(initial_lambda > 0.0) || !(lambda_factor > 1.0) || !(max_lambda > initial_lambda)) {
    return invalid_argument(
        "SolverOptions: need initial_lambda > 0, lambda_factor > 1, max_lambda > initial_lambda");
  }
  return Status::ok();
}

namespace {

void retract_all(Values& values, const Ordering& ordering, const Eigen::VectorXd& delta) {
  for (Key k : ordering.keys()) values.retract_in_place(k, delta.data() + ordering.offset(k));
}

std::string singular_message(const Ordering& ordering, int column, const Status& s) {
  if (column < 0) return s.message();
  const Key k = ordering.key_at(column);
  return "the system is singular or ill-posed at variable " + k.str() + " (component " +
         std::to_string(column - ordering.offset(k)) + "): it is not constrained by its factors (" +
         s.message() + ")";
}

}  // namespace

SolveSummary solve(const FactorGraph& graph, Values& values, const SolverOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  SolveSummary summary;
  auto finish = [&](SolveStatus status, std::string message) {
    summary.status = status;
    summary.message = std::move(message);
    summary.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return summary;
  };
  if (Status s = options.validate(); !s) return finish(SolveStatus::kFailed, s.message());
  if (Status s = graph.check_keys(values); !s) return finish(SolveStatus::kFailed, s.message());

  const Ordering ordering = Ordering::of(values);
  SparseCholesky cholesky;
  const bool lm = options.method == SolverOptions::Method::kLevenbergMarquardt;
  double lambda = options.initial_lambda;
  const Linearizer linearizer(graph, ordering);
  LinearSystem sys = linearizer.linearize(values);
  summary.initial_cost = summary.final_cost = sys.cost;

  for (summary.iterations = 0; summary.iterations < options.max_iterations;) {
    ++summary.iterations;
    bool accepted = false;
    while (!accepted) {
      SparseMatrix A = sys.H;
      if (lm) linearizer.add_to_diagonal(A, lambda);
      Status fs = cholesky.factorize(A);
      ++summary.linear_solves;
      if (!fs) {
        if (lm && lambda < options.max_lambda) {
          lambda *= options.lambda_factor;
          continue;
        }
        return finish(SolveStatus::kFailed,
                      singular_message(ordering, cholesky.failed_column(), fs));
      }
      const Eigen::VectorXd delta = cholesky.solve(Eigen::VectorXd(-sys.g));
      // Decrease the local quadratic model predicts for this step.
      const double predicted =
          -sys.g.dot(delta) - 0.5 * delta.dot(sys.H.selfadjointView<Eigen::Upper>() * delta);
      const double tolerance =
          std::max(options.absolute_tolerance, options.relative_tolerance * summary.final_cost);
      Values candidate = values;
      retract_all(candidate, ordering, delta);
      const double new_cost = graph.cost(candidate);
      if (!lm || new_cost <= summary.final_cost) {
        const double decrease = summary.final_cost - new_cost;
        values = std::move(candidate);
        summary.final_cost = new_cost;
        if (lm) lambda = std::max(lambda / options.lambda_factor, 1e-20);
        accepted = true;
        const bool converged =
            std::abs(decrease) <= options.absolute_tolerance ||
            std::abs(decrease) <= options.relative_tolerance * std::max(new_cost, 1e-300);
        if (converged) return finish(SolveStatus::kConverged, "cost change below tolerance");
        if (delta.cwiseAbs().maxCoeff() <= options.step_tolerance) {
          return finish(SolveStatus::kConverged, "step below step_tolerance");
        }
      } else {
        // Rejected, but the model promises less than the tolerance: the
        // minimum is reached and rounding decides the sign of the change.
        if (predicted <= tolerance || new_cost - summary.final_cost <= tolerance) {
          return finish(SolveStatus::kConverged, "predicted cost decrease below tolerance");
        }

        lambda *= options.lambda_factor;
        if (lambda > options.max_lambda) {
          return finish(SolveStatus::kNoProgress,
                        "no step decreases the cost (lambda above max_lambda)");
        }
      }
    }
    sys = linearizer.linearize(values);
  }
  return finish(SolveStatus::kMaxIterations, "reached max_iterations");
}

Result<Marginals> Marginals::compute(const FactorGraph& graph, const Values& values) {
  if (Status s = graph.check_keys(values); !s) return s;
  Marginals m;
  m.ordering_ = Ordering::of(values);
  m.cholesky_ = std::make_shared<SparseCholesky>();
  const LinearSystem sys = linearize(graph, values, m.ordering_);
  if (Status s = m.cholesky_->factorize(sys.H); !s) {
    return invalid_argument(singular_message(m.ordering_, m.cholesky_->failed_column(), s));
  }
  return m;
}

Eigen::MatrixXd Marginals::joint(const std::vector<Key>& keys, int threads) const {
  std::vector<int> rows;
  for (Key k : keys) {
    const int o = ordering_.offset(k);
    for (int i = 0; i < dim_of(k.kind()); ++i) rows.push_back(o + i);
  }
  const Eigen::MatrixXd out = cholesky_->inverse_block(rows, threads);
  return 0.5 * (out + out.transpose());
}

}  // namespace cobsp::graph
