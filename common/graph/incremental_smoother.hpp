// Incremental smoothing in the spirit of iSAM (Kaess et al.) on a sparse
// LDL' factor that is modified in place rather than recomputed:
//
//  * The factor is of A = J^T J over all variables at their linearisation
//    points, plus `reserve_dims` rows ordered last (constrained AMD for the
//    rest, the most recent variables after the others) that hold a tiny
//    diagonal. New variables take reserved rows: the new
//    factors' Jacobians (on old and new variables) enter by one rank-k
//    update, and a downdate removes the reserved diagonal. No
//    re-factorisation per keyframe. (Row additions, cholmod_rowadd per new
//    dimension, cost twice as much on scenario_full.)
//  * After each update the Gauss-Newton step d = -A^-1 g is solved, the
//    back-substitution only along the paths of the variables asked for
//    (estimate(key)) until the whole step is needed; at the checks,
//    variables whose step exceeds its threshold are re-linearised, and only
//    the factors that touch them are swapped in the factor (update with the
//    new Jacobians, downdate with the old).
//  * When the reserve is used up, or too many factors would be swapped, the
//    whole system is re-linearised and re-ordered (a batch Gauss-Newton
//    step), which also bounds the fill that appending variables causes.
//    Far from the optimum such steps are iterated. A step that goes uphill
//    is never linearised at: at every check (swaps or batch step) the cost
//    at the estimate is compared with the cost at the linearisation point,
//    and an uphill step is replaced by a Levenberg-Marquardt solve
//    (undamped Gauss-Newton diverges from a bad initial value, and can throw
//    a landmark behind its cameras, which the projection factors make
//    expensive).
//
// converge() iterates such batch steps to the Gauss-Newton fixed point: the
// batch solution.
#pragma once

#include <mutex>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include "graph/factor_graph.hpp"

namespace cobsp::graph {

// Re-linearise a variable when its step exceeds, in any component (near
// GTSAM's ISAM2 default of 0.1 for poses, velocities and points; tighter for
// the calibration, whose values are small):
struct RelinearizationThresholds {
  double position = 0.1;  // m
  double velocity = 0.1;  // m/s
  double rotation = 0.1;  // rad
  double drift = 1e-4;    // rad/s (gyro drift)
  double bias = 1e-2;     // m/s^2 (accelerometer bias)
  double landmark = 0.1;  // m
  Status validate() const;
  static RelinearizationThresholds all(double value);
};

struct IncrementalOptions {
  RelinearizationThresholds thresholds;
  int reserve_dims = 1500;  // scalar rows for new variables between re-orderings
  // Check for re-linearisation every this many updates (GTSAM's
  // relinearizeSkip, default 10 there); in between, updates only add. A
  // check that finds moved variables usually costs a batch step here (no
  // partial re-factorisation), so the default is sparser than GTSAM's:
  // on scenario_full, 25 against 10 takes 1000 keyframes from 24 s to
  // 14.5 s and the per-keyframe p95 from 120 to 32 ms. The price: between
  // checks the online estimate lags the batch optimum more (worst mid-cycle
  // 2.6% in cost, 0.29 sigma in the newest position, against 0.17%, 0.04
  // sigma; docs/estimation.md, "Accuracy between checks").
  int relinearize_every = 25;
  // At a batch step, the variables of the last this many updates' factors
  // are ordered after all others (constrained AMD, as iSAM2 orders recent
  // variables last): the next updates mostly touch them, and a rank update
  // only modifies the factor on the paths from the rows it touches to the
  // root. 0: plain AMD.
  int recent_updates_last = 2;
  // Re-linearise everything (one batch step) instead of swapping factors when
  // more than this fraction of them would be swapped.
  double batch_fraction = 0.01;
  // Re-factor afresh once this many swaps (times the number of factors)
  // accumulated since the last batch step: downdates add rounding error.
  double refresh_after_swaps = 1.0;
  // A batch step whose Gauss-Newton model predicts a decrease above this
  // fraction of the cost is far from the optimum (a bad initial value, a
  // large correction): iterate; when a step goes uphill, or after
  // max_batch_iterations steps still far, Levenberg-Marquardt from the
  // linearisation point. Infinity: one undamped step, never iterate.
  double iterate_above = 0.1;
  int max_batch_iterations = 5;
  // At a check, a step that raised the cost by more than this fraction of
  // the cost the update started from is not linearised at (Levenberg-
  // Marquardt instead). Smaller rises are the linearisation lag the checks
  // tolerate anyway (up to ~2.6% of the cost between checks every 25
  // updates, docs/estimation.md; scenario_full rises 0.015% once); a
  // landmark thrown behind its cameras adds ~2.6e6 per observation.
  double uphill_tolerance = 0.01;
  Status validate() const;
};

struct UpdateSummary {
  int new_factors = 0;
  int new_variables = 0;
  int relinearized_variables = 0;
  int swapped_factors = 0;  // re-linearised in place (update + downdate)
  bool batch_step = false;  // re-linearised and re-ordered everything
  double seconds = 0.0;
};

class IncrementalSmoother {
 public:
  explicit IncrementalSmoother(IncrementalOptions options = {});

  // Adds variables (their values are initial estimates) and factors, and
  // optionally replaces existing factors (e.g. an IMU factor re-integrated
  // with a new bias estimate). On an error (bad keys, an unconstrained
  // variable) nothing of this update is kept (the graph and the values
  // before it; when the last step was only half solved and the failing
  // update had already modified the factor, from the linearisation point
  // before it: the step is re-solved, nothing is lost).
  Result<UpdateSummary> update(const std::vector<FactorPtr>& new_factors, const Values& new_values,
                               const std::vector<std::pair<FactorPtr, FactorPtr>>& replaced = {});

  // Batch Gauss-Newton steps until the largest step component is below
  // `step_tolerance` (in the tangent units of each variable).
  Result<UpdateSummary> converge(int max_iterations = 20, double step_tolerance = 1e-9);

  // The linearisation point retracted by the current step.
  Values estimate() const;
  Variable estimate(Key key) const;  // COBSP_CHECK: a variable
  const Values& linearization_point() const { return lin_; }
  const FactorGraph& graph() const { return graph_; }
  // Joint covariance of keys (tangent layouts, in this order) of the system
  // linearised at linearization_point(), from the factor.
  Result<Eigen::MatrixXd> joint_marginal(const std::vector<Key>& keys, int threads = 1) const;
  long factor_nonzeros() const { return cholesky_.factor_nonzeros(); }
  int batch_steps() const { return batch_steps_; }
  // Levenberg-Marquardt re-solves after a batch step went uphill.
  int damped_solves() const { return damped_solves_; }
  // The variable the last update was refused as singular at, if that was
  // why (e.g. a landmark whose projections lost their information).
  const std::optional<Key>& singular_variable() const { return singular_variable_; }

 private:
  // One factor linearised: whitened (and robust-weighted) residual and
  // Jacobian, columns in the order of the factor's keys.
  struct Term {
    FactorPtr factor;
    Eigen::MatrixXd J;
    Eigen::VectorXd r;
  };
  Term linearize(const FactorPtr& factor) const;
  // J^T of the terms as an A-rows x residual-rows matrix, followed by
  // `reserved_columns` unit columns (sqrt(kReservedDiagonal)) on the rows
  // after used_.
  SparseMatrix transposed_jacobian(const std::vector<const Term*>& terms,
                                   int reserved_columns = 0) const;
  void add_gradient(const Term& term, double sign);
  // sqrt(kReservedDiagonal) e_k for the reserved rows first..last-1.
  SparseMatrix reserved_columns(int first, int last) const;
  // The rows' elimination order for a batch step (A's rows, then the
  // reserved rows in place), from terms_ in the current row layout.
  std::vector<int> fill_reducing_ordering() const;
  Status batch_step();
  // batch_step(), iterated while far from the optimum (IncrementalOptions).
  Status relinearize_all();
  // The cost at the estimate is above the cost at the linearisation point.
  bool step_goes_uphill() const;
  // Levenberg-Marquardt from the linearisation point, then a batch step at
  // its solution.
  Status damped_relinearize();
  Status solve_step();
  const Eigen::VectorXd& step() const;  // the whole step (completed if needed)
  void complete_step() const;           // step() under step_mutex_
  Status relinearize(UpdateSummary& summary);
  Status apply(const std::vector<FactorPtr>& new_factors, const Values& new_values,
               const std::vector<std::pair<FactorPtr, FactorPtr>>& replaced,
               UpdateSummary& summary);
  // An error naming the first row in [first_row, used_) whose pivot is at
  // most kDependentPivot times its diagonal in Jt Jt^T (the rows' new
  // factors' Jacobian, transposed): numerically dependent on the rows before.
  static constexpr double kDependentPivot = 1e-12;
  Status refuse_dependent_rows(const SparseMatrix& Jt, int first_row);
  // Names the variable at a row of A (and records it as singular_variable_:
  // only called to explain a singular system).
  std::string variable_at(int row);
  int dim_used() const { return used_; }

  IncrementalOptions options_;
  FactorGraph graph_;
  std::vector<Term> terms_;  // parallel to graph_.factors()
  std::unordered_map<const Factor*, std::size_t> term_index_;
  Values lin_;
  std::unordered_map<Key, int, KeyHash> row_;  // first row of each variable in A
  std::vector<std::pair<int, Key>> row_keys_;  // (first row, key), by row
  std::unordered_map<Key, std::vector<std::size_t>, KeyHash> factors_of_;
  // A's diagonal on reserved rows: small, so that removing it when a
  // variable takes the row cancels no digits of the variable's information.
  static constexpr double kReservedDiagonal = 1e-9;
  int used_ = 0;      // rows of A holding variables
  int capacity_ = 0;  // rows of A
  SparseCholesky cholesky_;
  bool factor_ok_ = false;
  Eigen::VectorXd g_;  // J^T r, A's rows
  // The Gauss-Newton step, A's rows: whole when delta_full_, else only the
  // factor's forward half is done (solve_step) and step() or estimate(key)
  // back-substitute what they need.
  mutable Eigen::VectorXd delta_;
  mutable bool delta_full_ = true;
  mutable std::mutex step_mutex_;
  int batch_steps_ = 0;
  int damped_solves_ = 0;
  double linearized_cost_ = 0.0;  // 0.5 |r|^2 of the terms at the last batch step
  std::optional<Key> singular_variable_;
  // The estimate before this update, with its new variables' initial
  // values: what a step must improve on (set when the update checks).
  std::optional<Values> update_start_;
  std::optional<Values> entry_estimate_;  // the estimate before this update's batch steps
  std::size_t swaps_since_batch_ = 0;
  std::vector<std::size_t> update_starts_;  // graph_.size() when each update began
  int updates_ = 0;
};

}  // namespace cobsp::graph
