#include "graph/incremental_smoother.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <set>

#include "graph/batch_solver.hpp"

namespace cobsp::graph {

namespace {

// Whether a step on `key` exceeds its thresholds (tangent layouts of
// geometry/nav_state.hpp: nav [dp, dv, dtheta], calibration [drift, bias]).
bool exceeds(const RelinearizationThresholds& t, Key key, const double* d) {
  const auto over = [d](int first, double limit) {
    for (int i = first; i < first + 3; ++i) {
      if (!(std::abs(d[i]) <= limit)) return true;
    }
    return false;
  };
  switch (key.kind()) {
    case VariableKind::kNavState:
      return over(0, t.position) || over(3, t.velocity) || over(6, t.rotation);
    case VariableKind::kCalibration:
      return over(0, t.drift) || over(3, t.bias);
    case VariableKind::kLandmark:
      return over(0, t.landmark);
  }
  return true;
}

}  // namespace

Status RelinearizationThresholds::validate() const {
  for (double v : {position, velocity, rotation, drift, bias, landmark}) {
    if (!(v >= 0.0)) return invalid_argument("RelinearizationThresholds must all be >= 0");
  }
  return Status::ok();
}

RelinearizationThresholds RelinearizationThresholds::all(double value) {
  return {value, value, value, value, value, value};
}

Status IncrementalOptions::validate() const {
  if (Status s = thresholds.validate(); !s) return s;
  if (reserve_dims < 1) return invalid_argument("IncrementalOptions.reserve_dims must be >= 1");
  if (relinearize_every < 1) {
    return invalid_argument("IncrementalOptions.relinearize_every must be >= 1");
  }
  if (!(batch_fraction >= 0.0 && batch_fraction <= 1.0)) {
    return invalid_argument("IncrementalOptions.batch_fraction must be in [0, 1]");
  }
  if (!(refresh_after_swaps > 0.0)) {
    return invalid_argument("IncrementalOptions.refresh_after_swaps must be > 0");
  }
  if (recent_updates_last < 0) {
    return invalid_argument("IncrementalOptions.recent_updates_last must be >= 0");
  }
  if (max_batch_iterations < 1) {
    return invalid_argument("IncrementalOptions.max_batch_iterations must be >= 1");
  }
  if (!(iterate_above > 0.0))
    return invalid_argument("IncrementalOptions.iterate_above must be > 0");
  if (!(uphill_tolerance >= 0.0 && std::isfinite(uphill_tolerance))) {
    return invalid_argument("IncrementalOptions.uphill_tolerance must be finite and >= 0");
  }
  return Status::ok();
}

IncrementalSmoother::IncrementalSmoother(IncrementalOptions options)
    : options_(std::move(options)) {}

IncrementalSmoother::Term IncrementalSmoother::linearize(const FactorPtr& factor) const {
  Term t;
  t.factor = factor;
  std::vector<Eigen::MatrixXd> J;
  t.r = factor->evaluate_error(lin_, &J);
  const NoiseModel& noise = factor->noise();
  noise.whiten(t.r);
  const double w = noise.robust_sqrt_weight(t.r.norm());
  t.r *= w;
  int cols = 0;
  for (const auto& Jk : J) cols += static_cast<int>(Jk.cols());
  t.J.resize(t.r.size(), cols);
  int c = 0;
  for (Eigen::MatrixXd& Jk : J) {
    noise.whiten(Jk);
    t.J.middleCols(c, Jk.cols()) = w * Jk;
    c += static_cast<int>(Jk.cols());
  }
  return t;
}

SparseMatrix IncrementalSmoother::transposed_jacobian(const std::vector<const Term*>& terms,
                                                      int reserved_columns) const {
  // Built column by column straight into compressed storage (a triplet
  // list and its sort cost as much as the re-linearisation at 1000
  // keyframes). Within a column the rows must be sorted: a term's keys are
  // visited in the order of their rows.
  int cols = reserved_columns;
  std::size_t nnz = static_cast<std::size_t>(reserved_columns);
  for (const Term* t : terms) {
    cols += static_cast<int>(t->J.rows());
    nnz += static_cast<std::size_t>(t->J.size());
  }
  SparseMatrix Ct(capacity_, cols);
  Ct.resizeNonZeros(static_cast<Eigen::Index>(nnz));
  int* outer = Ct.outerIndexPtr();
  int* inner = Ct.innerIndexPtr();
  double* value = Ct.valuePtr();
  int col = 0, at = 0;
  struct Block {
    int row0, dim, first_col;
  };
  std::vector<Block> blocks;
  for (const Term* t : terms) {
    blocks.clear();
    int c = 0;
    for (Key k : t->factor->keys()) {
      const int dim = dim_of(k.kind());
      blocks.push_back({row_.at(k), dim, c});
      c += dim;
    }
    std::sort(blocks.begin(), blocks.end(),
              [](const Block& a, const Block& b) { return a.row0 < b.row0; });
    for (Eigen::Index rho = 0; rho < t->J.rows(); ++rho) {
      outer[col++] = at;
      for (const Block& b : blocks) {
        for (int i = 0; i < b.dim; ++i) {
          const double v = t->J(rho, b.first_col + i);
          if (v != 0.0) {
            inner[at] = b.row0 + i;
            value[at++] = v;
          }
        }
      }
    }
  }
  // Unit columns on the unused reserved rows: A has a small identity there.
  for (int k = 0; k < reserved_columns; ++k) {
    outer[col++] = at;
    inner[at] = used_ + k;
    value[at++] = std::sqrt(kReservedDiagonal);
  }
  outer[col] = at;
  Ct.resizeNonZeros(at);
  return Ct;
}

void IncrementalSmoother::add_gradient(const Term& t, double sign) {
  int c = 0;
  for (Key k : t.factor->keys()) {
    const int dim = dim_of(k.kind());
    // Straight into g (no temporary J^T r: this runs for every factor at
    // every batch step).
    g_.segment(row_.at(k), dim).noalias() += sign * (t.J.middleCols(c, dim).transpose() * t.r);
    c += dim;
  }
}

std::string IncrementalSmoother::variable_at(int row) {
  auto it = std::upper_bound(row_keys_.begin(), row_keys_.end(), std::make_pair(row, Key()),
                             [](const auto& a, const auto& b) { return a.first < b.first; });
  if (it == row_keys_.begin() || row >= used_) return "a reserved row";
  --it;
  singular_variable_ = it->second;
  return it->second.str() + " (component " + std::to_string(row - it->first) + ")";
}

SparseMatrix IncrementalSmoother::reserved_columns(int first, int last) const {
  SparseMatrix E(capacity_, last - first);
  E.reserve(Eigen::VectorXi::Constant(last - first, 1));
  for (int k = first; k < last; ++k) E.insert(k, k - first) = std::sqrt(kReservedDiagonal);
  E.makeCompressed();
  return E;
}

Status IncrementalSmoother::solve_step() {
  // Only the forward half: most updates are asked for a few variables'
  // estimates (the newest state), whose back-substitution follows their
  // short paths to the root; step() completes the rest when needed.
  delta_full_ = false;
  if (!cholesky_.begin_solve(-g_)) return invalid_argument("the Gauss-Newton step is not finite");
  return Status::ok();
}

const Eigen::VectorXd& IncrementalSmoother::step() const {
  const std::lock_guard<std::mutex> lock(step_mutex_);
  complete_step();
  return delta_;
}

void IncrementalSmoother::complete_step() const {
  if (delta_full_) return;
  // An update that failed after modifying the factor (and goes on to a
  // batch step) has lost the previous step's back-substitution: the batch
  // step then starts from the linearisation point, a point the step would
  // only have moved further towards the optimum.
  delta_ = cholesky_.solution_valid() ? cholesky_.solution() : Eigen::VectorXd::Zero(capacity_);
  delta_full_ = true;
}

std::vector<int> IncrementalSmoother::fill_reducing_ordering() const {
  // A fresh (C)AMD ordering at every batch step, computed on groups of three
  // rows: every tangent layout is made of 3-vectors (position, velocity,
  // rotation, drift, bias, landmark) whose rows have the same pattern, so
  // AMD would merge them as supervariables anyway. Each residual row
  // contributes the groups where it has non-zeros (identical consecutive
  // rows of a term once): exactly the group pattern of J'J, on ~7x fewer
  // entries than J' itself. (A factor's union of groups instead adds
  // couplings J'J does not have, e.g. bias to drift, and fills in more.)
  // Measured on scenario_full and dropped: AMD on the variables' adjacency,
  // and keeping the last ordering for every second batch step (the fill of
  // the variables appended since costs more than the ordering saves).
  constexpr int kGroup = 3;
  COBSP_CHECK(used_ % kGroup == 0, "rows come in groups of three");
  const int groups = used_ / kGroup;
  std::vector<int> outer{0}, inner;
  std::vector<int> pattern, previous;
  for (const Term& t : terms_) {
    previous.clear();
    for (Eigen::Index rho = 0; rho < t.J.rows(); ++rho) {
      pattern.clear();
      int c = 0;
      for (Key k : t.factor->keys()) {
        const int row0 = row_.at(k), dim = dim_of(k.kind());
        for (int g = 0; g < dim; g += kGroup) {
          if (!t.J.row(rho).segment(c + g, kGroup).isZero(0.0)) {
            pattern.push_back((row0 + g) / kGroup);
          }
        }
        c += dim;
      }
      std::sort(pattern.begin(), pattern.end());
      if (pattern.empty() || pattern == previous) continue;
      inner.insert(inner.end(), pattern.begin(), pattern.end());
      outer.push_back(static_cast<int>(inner.size()));
      previous = pattern;
    }
  }
  SparseMatrix incidence(groups, static_cast<Eigen::Index>(outer.size()) - 1);
  incidence.resizeNonZeros(static_cast<Eigen::Index>(inner.size()));
  std::copy(outer.begin(), outer.end(), incidence.outerIndexPtr());
  std::copy(inner.begin(), inner.end(), incidence.innerIndexPtr());
  std::fill_n(incidence.valuePtr(), inner.size(), 1.0);
  // The variables of the last recent_updates_last updates' factors are
  // constrained after all others.
  std::vector<int> recent;
  if (options_.recent_updates_last > 0 &&
      update_starts_.size() > static_cast<std::size_t>(options_.recent_updates_last)) {
    recent.assign(static_cast<std::size_t>(groups), 0);
    const std::size_t first =
        update_starts_[update_starts_.size() -
                       static_cast<std::size_t>(options_.recent_updates_last)];
    for (std::size_t i = first; i < terms_.size(); ++i) {
      for (Key k : terms_[i].factor->keys()) {
        const int row0 = row_.at(k);
        for (int g = 0; g < dim_of(k.kind()); g += kGroup) {
          recent[static_cast<std::size_t>((row0 + g) / kGroup)] = 1;
        }
      }
    }
  }
  // All recent, or none: no constraint (plain AMD).
  if (!recent.empty() && (std::count(recent.begin(), recent.end(), 1) == 0 ||
                          std::count(recent.begin(), recent.end(), 0) == 0)) {
    recent.clear();
  }
  const std::vector<int> order =
      SparseCholesky::amd_ordering_of_product(incidence, groups, std::move(recent));
  // Groups to rows; the reserved rows stay last, in their order.
  std::vector<int> perm;
  perm.reserve(static_cast<std::size_t>(capacity_));
  for (int g : order) {
    for (int i = 0; i < kGroup; ++i) perm.push_back(g * kGroup + i);
  }
  for (int r = used_; r < capacity_; ++r) perm.push_back(r);
  return perm;
}

Status IncrementalSmoother::refuse_dependent_rows(const SparseMatrix& Jt, int first_row) {
  // A pivot that is rounding noise next to its diagonal means the row is
  // (numerically) dependent on the rows eliminated before it: a singular
  // matrix, whatever sign the rounding gave the pivot (the factorisation
  // itself refuses only a pivot that is not positive).
  Eigen::VectorXd diagonal = Eigen::VectorXd::Zero(used_ - first_row);
  for (int j = 0; j < Jt.outerSize(); ++j) {
    for (SparseMatrix::InnerIterator it(Jt, j); it; ++it) {
      if (it.row() >= first_row && it.row() < used_) {
        diagonal(it.row() - first_row) += it.value() * it.value();
      }
    }
  }
  for (int k = first_row; k < used_; ++k) {
    if (!(cholesky_.pivot(k) > kDependentPivot * diagonal(k - first_row))) {
      return invalid_argument("the system is singular or ill-posed at variable " + variable_at(k) +
                              ": it is not constrained by its factors");
    }
  }
  return Status::ok();
}

Status IncrementalSmoother::batch_step() {
  ++batch_steps_;
  swaps_since_batch_ = 0;
  // Move every variable to its current estimate, lay the rows out again
  // (sorted keys), re-linearise all factors and factor with a fresh AMD
  // ordering and a fresh reserve.
  lin_ = estimate();
  const Ordering ordering = Ordering::of(lin_);
  row_.clear();
  row_keys_.clear();
  for (Key k : ordering.keys()) {
    row_.emplace(k, ordering.offset(k));
    row_keys_.emplace_back(ordering.offset(k), k);
  }
  used_ = ordering.dim();
  capacity_ = used_ + options_.reserve_dims;
  terms_.clear();
  terms_.reserve(graph_.size());
  // The factor indexes, kept up to date by apply(), are rebuilt only when
  // they do not describe graph_ (a refused update, factors added or
  // replaced by the update that overflowed the reserve): rebuilding 45k
  // hash entries at every batch step cost ~2% of a 1000-keyframe run.
  bool indexed = term_index_.size() == graph_.size();
  for (std::size_t i = 0; indexed && i < graph_.size(); ++i) {
    const auto it = term_index_.find(graph_.factors()[i].get());
    indexed = it != term_index_.end() && it->second == i;
  }
  if (!indexed) {
    term_index_.clear();
    factors_of_.clear();
    for (std::size_t i = 0; i < graph_.size(); ++i) {
      term_index_.emplace(graph_.factors()[i].get(), i);
      for (Key k : graph_.factors()[i]->keys()) factors_of_[k].push_back(i);
    }
  }
  std::vector<const Term*> all;
  for (std::size_t i = 0; i < graph_.size(); ++i) terms_.push_back(linearize(graph_.factors()[i]));
  for (const Term& t : terms_) all.push_back(&t);
  const SparseMatrix C_full = transposed_jacobian(all, options_.reserve_dims);
  const std::vector<int> perm = fill_reducing_ordering();
  factor_ok_ = false;
  g_ = Eigen::VectorXd::Zero(capacity_);
  delta_ = Eigen::VectorXd::Zero(capacity_);
  delta_full_ = true;
  if (Status s = cholesky_.factorize_product(C_full, perm); !s) {
    const int col = cholesky_.failed_column();
    if (col < 0) return s;
    return invalid_argument("the system is singular or ill-posed at variable " + variable_at(col) +
                            ": it is not constrained by its factors (" + s.message() + ")");
  }
  if (Status s = refuse_dependent_rows(C_full, 0); !s) return s;
  factor_ok_ = true;
  linearized_cost_ = 0.0;
  for (const Term& t : terms_) {
    add_gradient(t, 1.0);
    linearized_cost_ += 0.5 * t.r.squaredNorm();
  }
  return solve_step();
}

bool IncrementalSmoother::step_goes_uphill() const {
  // Against the estimate this update started from (its new variables at
  // their initial values) where known: the linearisation point lags the
  // estimate by the steps below the thresholds, which on stiff variables
  // (1e-5 m landmark priors) can cost more than a step that throws a
  // landmark behind its cameras.
  const double before = graph_.cost(update_start_ ? *update_start_ : lin_);
  return graph_.cost(estimate()) > before * (1.0 + options_.uphill_tolerance);
}

Status IncrementalSmoother::damped_relinearize() {
  if (!entry_estimate_) entry_estimate_ = estimate();
  Values values = lin_;
  const SolveSummary lm = solve(graph_, values);
  if (!lm.ok()) return invalid_argument("damped re-solve failed: " + lm.message);
  lin_ = std::move(values);
  delta_.setZero();
  delta_full_ = true;
  ++damped_solves_;
  return batch_step();
}

Status IncrementalSmoother::relinearize_all() {
  // Where a refused update goes back to (the steps below move it).
  if (!entry_estimate_) entry_estimate_ = estimate();
  // Never linearise at a point the undamped step made worse (e.g. a
  // landmark thrown behind its cameras, whose projections then cost more
  // than any in front and carry no information).
  if (step_goes_uphill()) return damped_relinearize();
  if (Status s = batch_step(); !s) return s;
  // The Gauss-Newton model's decrease, -g'd / 2 (A d = -g), against the cost
  // at the linearisation point (of the linearised, robust-weighted
  // residuals): small once near the optimum.
  const auto far = [this] {
    return -0.5 * g_.dot(step()) > options_.iterate_above * linearized_cost_;
  };
  for (int i = 1; far(); ++i) {
    if (i == options_.max_batch_iterations || !(graph_.cost(estimate()) < graph_.cost(lin_))) {
      // Still far after the allowed steps, or the undamped step went uphill
      // (a bad initial value, a strongly non-linear correction).
      return damped_relinearize();
    }
    if (Status s = batch_step(); !s) return s;
  }
  return Status::ok();
}

Status IncrementalSmoother::relinearize(UpdateSummary& summary) {
  std::vector<Key> moved;
  const Eigen::VectorXd& d = step();
  for (const auto& [row, key] : row_keys_) {
    if (exceeds(options_.thresholds, key, d.data() + row)) moved.push_back(key);
  }
  if (moved.empty()) return Status::ok();
  if (step_goes_uphill()) {  // swapping would linearise where the step made things worse
    summary.batch_step = true;
    summary.relinearized_variables = static_cast<int>(row_keys_.size());
    return damped_relinearize();
  }
  std::set<std::size_t> affected;
  for (Key k : moved) {
    const auto it = factors_of_.find(k);
    if (it != factors_of_.end()) affected.insert(it->second.begin(), it->second.end());
  }
  summary.relinearized_variables = static_cast<int>(moved.size());
  const double factors = static_cast<double>(terms_.size());
  if (static_cast<double>(affected.size()) > options_.batch_fraction * factors ||
      static_cast<double>(swaps_since_batch_ + affected.size()) >
          options_.refresh_after_swaps * factors) {
    summary.batch_step = true;
    summary.relinearized_variables = static_cast<int>(row_keys_.size());
    return relinearize_all();
  }
  for (Key k : moved) {
    const int row = row_.at(k), dim = dim_of(k.kind());
    lin_.retract_in_place(k, delta_.data() + row);
    delta_.segment(row, dim).setZero();
  }
  std::vector<Term> fresh;
  std::vector<const Term*> olds, news;
  fresh.reserve(affected.size());
  for (std::size_t i : affected) fresh.push_back(linearize(terms_[i].factor));
  std::size_t n = 0;
  for (std::size_t i : affected) {
    const Term& now = fresh[n++];
    add_gradient(terms_[i], -1.0);
    add_gradient(now, 1.0);
    if (now.J != terms_[i].J) {  // e.g. linear priors keep their Jacobian
      olds.push_back(&terms_[i]);
      news.push_back(&now);
    }
  }
  summary.swapped_factors = static_cast<int>(news.size());
  swaps_since_batch_ += news.size();
  // Update before downdating keeps every intermediate matrix definite.
  Status s = cholesky_.update(transposed_jacobian(news));
  if (s) s = cholesky_.update(transposed_jacobian(olds), /*downdate=*/true);
  n = 0;
  for (std::size_t i : affected) terms_[i] = std::move(fresh[n++]);
  if (!s) {  // rounding broke the factor: start it afresh
    summary.batch_step = true;
    return relinearize_all();
  }
  return solve_step();
}

Status IncrementalSmoother::apply(const std::vector<FactorPtr>& new_factors,
                                  const Values& new_values,
                                  const std::vector<std::pair<FactorPtr, FactorPtr>>& replaced,
                                  UpdateSummary& summary) {
  // Everything is checked before anything changes.
  int new_dims = 0;
  std::set<Key> unconstrained;
  for (const auto& [key, value] : new_values) {
    if (lin_.contains(key)) return invalid_argument(key.str() + " is already a variable");
    new_dims += dim_of(key.kind());
    unconstrained.insert(key);
  }
  for (std::size_t i = 0; i < new_factors.size(); ++i) {
    if (new_factors[i] == nullptr)
      return invalid_argument("new factor " + std::to_string(i) + " is null");
    for (Key k : new_factors[i]->keys()) {
      if (!lin_.contains(k) && !new_values.contains(k)) {
        return invalid_argument("new factor " + std::to_string(i) + " uses " + k.str() +
                                ", which has no value");
      }
      unconstrained.erase(k);
    }
  }
  if (!unconstrained.empty()) {
    return invalid_argument("new variable " + unconstrained.begin()->str() + " has no factor");
  }
  for (const auto& [old, now] : replaced) {
    if (old == nullptr || now == nullptr || !term_index_.count(old.get())) {
      return invalid_argument("a replaced factor is not in the graph");
    }
    if (old->keys() != now->keys()) {
      return invalid_argument("a replacing factor must have the keys of the one it replaces");
    }
  }
  summary.new_factors = static_cast<int>(new_factors.size());
  summary.new_variables = static_cast<int>(new_values.size());

  const std::size_t first_new = graph_.size();
  for (const auto& [key, value] : new_values) lin_.insert_or_assign(key, value);
  for (const FactorPtr& f : new_factors) graph_.add(f);
  for (const auto& [old, now] : replaced) graph_.replace(old, now);
  if (!factor_ok_ || used_ + new_dims > capacity_) {
    summary.batch_step = true;
    return relinearize_all();
  }

  // New variables take the next reserved rows.
  const int first_row = used_;
  const Ordering new_ordering = Ordering::of(new_values);
  for (Key k : new_ordering.keys()) {
    row_.emplace(k, used_);
    row_keys_.emplace_back(used_, k);
    used_ += dim_of(k.kind());
  }
  std::vector<const Term*> added;
  for (std::size_t i = first_new; i < graph_.size(); ++i) {
    terms_.push_back(linearize(graph_.factors()[i]));
    term_index_.emplace(graph_.factors()[i].get(), i);
    for (Key k : graph_.factors()[i]->keys()) factors_of_[k].push_back(i);
  }
  for (std::size_t i = first_new; i < terms_.size(); ++i) added.push_back(&terms_[i]);
  // One rank-k update with the new factors' Jacobians on all rows; the new
  // variables' rows held kReservedDiagonal, which a downdate then removes.
  Status s;
  if (used_ > first_row) {
    const SparseMatrix Jt = transposed_jacobian(added);
    s = cholesky_.update(Jt);
    if (s) s = cholesky_.update(reserved_columns(first_row, used_), /*downdate=*/true);
    if (s) s = refuse_dependent_rows(Jt, first_row);
  } else {
    s = cholesky_.update(transposed_jacobian(added));
  }
  // Replaced factors: update with the new linearisation, downdate the old.
  std::vector<Term> replacing;
  replacing.reserve(replaced.size());
  std::vector<const Term*> olds, news;
  for (const auto& [old, now] : replaced) {
    replacing.push_back(linearize(now));
    olds.push_back(&terms_[term_index_.at(old.get())]);
    news.push_back(&replacing.back());
  }
  swaps_since_batch_ += replaced.size();
  if (s && !replaced.empty()) {
    s = cholesky_.update(transposed_jacobian(news));
    if (s) s = cholesky_.update(transposed_jacobian(olds), /*downdate=*/true);
  }
  for (std::size_t n = 0; n < replaced.size(); ++n) {
    const std::size_t i = term_index_.at(replaced[n].first.get());
    add_gradient(terms_[i], -1.0);
    add_gradient(replacing[n], 1.0);
    terms_[i] = std::move(replacing[n]);
    term_index_.erase(replaced[n].first.get());
    term_index_.emplace(replaced[n].second.get(), i);
  }
  for (const Term* t : added) add_gradient(*t, 1.0);
  if (!s) {  // rounding or an ill-posed addition: factor afresh, which names it
    summary.batch_step = true;
    return relinearize_all();
  }
  return solve_step();
}

Result<UpdateSummary> IncrementalSmoother::update(
    const std::vector<FactorPtr>& new_factors, const Values& new_values,
    const std::vector<std::pair<FactorPtr, FactorPtr>>& replaced) {
  const auto start = std::chrono::steady_clock::now();
  if (Status s = options_.validate(); !s) return s;
  UpdateSummary summary;
  const std::size_t factors_before = graph_.size();
  entry_estimate_.reset();
  singular_variable_.reset();
  update_starts_.push_back(factors_before);
  if (update_starts_.size() > static_cast<std::size_t>(options_.recent_updates_last) + 1) {
    update_starts_.erase(update_starts_.begin());
  }
  const bool check = (updates_ + 1) % options_.relinearize_every == 0 || !replaced.empty();
  update_start_.reset();
  if (check && factor_ok_) {
    update_start_ = estimate();
    for (const auto& [key, value] : new_values) update_start_->insert_or_assign(key, value);
  }
  Status s = apply(new_factors, new_values, replaced, summary);
  ++updates_;
  if (s && check && !summary.batch_step) s = relinearize(summary);
  update_start_.reset();
  if (!s && (graph_.size() != factors_before || !replaced.empty())) {
    // Keep nothing of this update: back to the graph before it, linearised
    // at the estimate before it.
    FactorGraph kept;
    for (std::size_t i = 0; i < factors_before; ++i) kept.add(graph_.factors()[i]);
    for (const auto& [old, now] : replaced) kept.replace(now, old);
    graph_ = std::move(kept);
    std::erase_if(row_keys_, [&](const auto& rk) { return new_values.contains(rk.second); });
    Values lin;
    for (const auto& [key, value] : entry_estimate_ ? *entry_estimate_ : estimate()) {
      if (!new_values.contains(key)) lin.insert_or_assign(key, value);
    }
    lin_ = std::move(lin);
    delta_.resize(0);
    delta_full_ = true;
    row_keys_.clear();
    if (Status again = batch_step(); !again) {
      return Status(again.code(),
                    s.message() + "; and the system before it failed too: " + again.message());
    }
  }
  if (!s) return s;
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

Result<UpdateSummary> IncrementalSmoother::converge(int max_iterations, double step_tolerance) {
  const auto start = std::chrono::steady_clock::now();
  UpdateSummary summary;
  // Always from a fresh linearisation, factor and gradient: the gradient
  // kept by updates accumulates rounding, which matters in flat directions.
  for (int i = 0; i < max_iterations; ++i) {
    if (Status s = batch_step(); !s) return s;
    summary.batch_step = true;
    summary.relinearized_variables = static_cast<int>(row_keys_.size());
    if (step().head(used_).cwiseAbs().maxCoeff() <= step_tolerance) break;
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

Values IncrementalSmoother::estimate() const {
  Values out = lin_;
  const Eigen::VectorXd& d = step();
  if (d.size() == 0) return out;
  for (const auto& [row, key] : row_keys_) out.retract_in_place(key, d.data() + row);
  return out;
}

Variable IncrementalSmoother::estimate(Key key) const {
  Variable v = lin_.at(key);
  const auto it = row_.find(key);
  if (it == row_.end()) return v;
  Eigen::VectorXd d;
  {
    const std::lock_guard<std::mutex> lock(step_mutex_);
    if (!delta_full_ && !cholesky_.solution_valid()) complete_step();
    if (delta_full_) {
      if (delta_.size() == 0) return v;
      d = delta_.segment(it->second, dim_of(key.kind()));
    } else {  // this variable's path to the root only
      std::vector<int> rows(static_cast<std::size_t>(dim_of(key.kind())));
      std::iota(rows.begin(), rows.end(), it->second);
      d = cholesky_.solution_at(rows);
    }
  }
  std::visit(
      [&](auto& x) {
        using T = std::decay_t<decltype(x)>;
        x = x.retract(Eigen::Map<const typename T::Tangent>(d.data()));
      },
      v);
  return v;
}

Result<Eigen::MatrixXd> IncrementalSmoother::joint_marginal(const std::vector<Key>& keys,
                                                            int threads) const {
  if (!factor_ok_) return invalid_argument("joint_marginal before a successful update");
  std::vector<int> rows;
  for (Key k : keys) {
    const auto it = row_.find(k);
    if (it == row_.end()) return invalid_argument(k.str() + " is not a variable of the smoother");
    for (int i = 0; i < dim_of(k.kind()); ++i) rows.push_back(it->second + i);
  }
  const Eigen::MatrixXd out = cholesky_.inverse_block(rows, threads);
  return Eigen::MatrixXd(0.5 * (out + out.transpose()));
}

}  // namespace cobsp::graph
