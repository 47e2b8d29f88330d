#include "graph/sqrt_elimination.hpp"

#include <Eigen/Householder>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <type_traits>

#include "graph/dense_kernels.hpp"
#include "graph/householder.hpp"

namespace cobsp::graph {

namespace {
// M <- Q^T M with its first `pivots` columns reduced (all: R of its QR),
// in place: the dispatched kernel for double, the same algorithm in long
// double.
template <typename Derived>
void triangularise(Eigen::MatrixBase<Derived>& M, Eigen::Index pivots) {
  if constexpr (std::is_same_v<typename Derived::Scalar, double>) {
    dense_kernels().triangularise(static_cast<int>(M.rows()), static_cast<int>(M.cols()),
                                  static_cast<int>(pivots), M.derived().data(),
                                  static_cast<int>(M.derived().outerStride()));
  } else {
    householder_triangularise(M, pivots);
  }
}

// The same information, upper trapezoidal: min(rows, cols) rows.
template <typename Matrix>
Matrix trapezoidal(Matrix M) {
  triangularise(M, M.cols());
  if (M.rows() > M.cols()) M.conservativeResize(M.cols(), Eigen::NoChange);
  return M;
}

// M^T M's lower triangle (strict upper zero): the dispatched kernel for
// double, Eigen's rank update in long double.
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> gram_lower(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& M) {
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> G(M.cols(), M.cols());
  if constexpr (std::is_same_v<Scalar, double>) {
    dense_kernels().gram(static_cast<int>(M.rows()), static_cast<int>(M.cols()), M.data(),
                         static_cast<int>(M.rows()), G.data());
  } else {
    G.setZero();
    G.template selfadjointView<Eigen::Lower>().rankUpdate(M.transpose());
  }
  return G;
}

}  // namespace

template <typename Scalar>
SqrtEliminator<Scalar>::SqrtEliminator(std::vector<int> dims)
    : dims_(std::move(dims)), blocks_of_(dims_.size()) {}

template <typename Scalar>
Status SqrtEliminator<Scalar>::add(const std::vector<int>& vars, Matrix rows) {
  const auto n = static_cast<int>(dims_.size());
  std::vector<int> order(vars.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return vars[a] < vars[b]; });
  int cols = 0;
  for (std::size_t i = 0; i < vars.size(); ++i) {
    const int v = vars[static_cast<std::size_t>(order[i])];
    if (v < next_ || v >= n || (i > 0 && v == vars[static_cast<std::size_t>(order[i - 1])])) {
      return invalid_argument("square-root elimination: variable " + std::to_string(v) +
                              " is unknown, repeated or already eliminated");
    }
    cols += dims_[static_cast<std::size_t>(v)];
  }
  if (vars.empty() || rows.cols() != cols || rows.rows() == 0) {
    return invalid_argument("square-root elimination: a block of " + std::to_string(rows.rows()) +
                            "x" + std::to_string(rows.cols()) + " on variables of " +
                            std::to_string(cols) + " columns");
  }
  if (!rows.allFinite()) return invalid_argument("square-root elimination: a block is not finite");
  std::vector<int> at(vars.size());
  for (std::size_t i = 0, c = 0; i < vars.size(); ++i) {
    at[i] = static_cast<int>(c);
    c += static_cast<std::size_t>(dims_[static_cast<std::size_t>(vars[i])]);
  }
  Block b;
  for (int i : order) b.vars.push_back(vars[static_cast<std::size_t>(i)]);
  Matrix sorted;
  if (std::is_sorted(vars.begin(), vars.end())) {
    sorted = std::move(rows);
  } else {
    sorted.resize(rows.rows(), cols);
    int c = 0;
    for (int i : order) {
      const int d = dims_[static_cast<std::size_t>(vars[static_cast<std::size_t>(i)])];
      sorted.middleCols(c, d) = rows.middleCols(at[static_cast<std::size_t>(i)], d);
      c += d;
    }
  }
  // More rows than columns are reduced to as many; the rest stay as they
  // are (all of them join the elimination of the first variable).
  b.trapezoidal = sorted.rows() <= dims_[static_cast<std::size_t>(b.vars.front())];
  if (sorted.rows() > sorted.cols()) {
    b.rows = trapezoidal(std::move(sorted));
    b.trapezoidal = true;
  } else {
    b.rows = std::move(sorted);
  }
  for (int v : b.vars)
    blocks_of_[static_cast<std::size_t>(v)].push_back(static_cast<int>(blocks_.size()));
  blocks_.push_back(std::move(b));
  return Status::ok();
}

template <typename Scalar>
Status SqrtEliminator<Scalar>::eliminate_next(const std::string& name) {
  const int v = next_;
  if (v >= static_cast<int>(dims_.size())) {
    return invalid_argument("square-root elimination: no variable is left to eliminate");
  }
  const int dv = dims_[static_cast<std::size_t>(v)];
  std::vector<int> touching, vars;
  Eigen::Index m = 0;
  for (int bi : blocks_of_[static_cast<std::size_t>(v)]) {
    const Block& b = blocks_[static_cast<std::size_t>(bi)];
    if (b.rows.rows() == 0) continue;
    COBSP_CHECK(b.vars.front() == v, "a block's first variable is the next one eliminated");
    touching.push_back(bi);
    std::vector<int> merged;
    std::set_union(vars.begin(), vars.end(), b.vars.begin(), b.vars.end(),
                   std::back_inserter(merged));
    vars.swap(merged);
    m += taken(b, dv);
  }
  if (touching.empty()) {
    return invalid_argument("square-root elimination: " + name + " is in no factor");
  }
  // The top rows of each block (the only ones touching v) over the union.
  const std::vector<int> at = offsets(vars);
  const int cols = at.back();
  Matrix M = Matrix::Zero(m, cols);
  Eigen::Index r = 0;
  for (int bi : touching) {
    const Block& b = blocks_[static_cast<std::size_t>(bi)];
    const Eigen::Index t = taken(b, dv);
    int c = 0;
    for (int u : b.vars) {
      const int d = dims_[static_cast<std::size_t>(u)];
      const auto pos = std::lower_bound(vars.begin(), vars.end(), u) - vars.begin();
      M.block(r, at[static_cast<std::size_t>(pos)], t, d) = b.rows.block(0, c, t, d);
      c += d;
    }
    r += t;
  }
  const Eigen::Matrix<Scalar, 1, Eigen::Dynamic> norms = M.leftCols(dv).colwise().norm();
  // Only v's columns are reduced: the rows left below them are left as they
  // come out (reduced further only where they are more than their columns,
  // or by the eliminations that take them), since triangularising them here
  // is the same work again on rows that, for the boundary, nothing reduces.
  const bool whole = m > cols;
  triangularise(M, whole ? cols : dv);
  const Scalar tolerance = Scalar(100) * std::numeric_limits<Scalar>::epsilon();
  for (Eigen::Index i = 0; i < dv; ++i) {
    if (!(i < m && std::abs(M(i, i)) > tolerance * norms(i))) {
      return invalid_argument("square-root elimination: " + name +
                              " is not determined by its factors");
    }
  }
  // A trapezoidal block keeps its rows below the top ones, without v's
  // columns (still trapezoidal); a block whose rows all joined is used up.
  for (int bi : touching) {
    Block& b = blocks_[static_cast<std::size_t>(bi)];
    const Eigen::Index t = taken(b, dv);
    if (b.rows.rows() == t || b.vars.size() == 1) {
      b.rows.resize(0, 0);
      b.vars.clear();
      continue;
    }
    b.rows = Matrix(b.rows.bottomRightCorner(b.rows.rows() - t, b.rows.cols() - dv));
    b.vars.erase(b.vars.begin());
  }
  // The rows below v's own, on the other variables.
  const Eigen::Index left = std::min<Eigen::Index>(m, cols) - dv;
  if (left > 0 && vars.size() > 1) {
    Block rest;
    rest.vars.assign(vars.begin() + 1, vars.end());
    rest.rows = M.block(dv, dv, left, cols - dv);
    rest.trapezoidal = whole || left <= dims_[static_cast<std::size_t>(rest.vars.front())];
    for (int u : rest.vars) {
      blocks_of_[static_cast<std::size_t>(u)].push_back(static_cast<int>(blocks_.size()));
    }
    blocks_.push_back(std::move(rest));
  }
  blocks_of_[static_cast<std::size_t>(v)].clear();
  ++next_;
  return Status::ok();
}

template <typename Scalar>
Eigen::Index SqrtEliminator<Scalar>::taken(const Block& b, int dv) {
  return b.trapezoidal ? std::min<Eigen::Index>(b.rows.rows(), dv) : b.rows.rows();
}

template <typename Scalar>
std::vector<int> SqrtEliminator<Scalar>::offsets(const std::vector<int>& vars) const {
  std::vector<int> at(vars.size() + 1, 0);
  for (std::size_t i = 0; i < vars.size(); ++i) {
    at[i + 1] = at[i] + dims_[static_cast<std::size_t>(vars[i])];
  }
  return at;
}

template <typename Scalar>
Status SqrtEliminator<Scalar>::check_on(const std::vector<int>& vars) const {
  for (const Block& b : blocks_) {
    for (int u : b.vars) {
      if (std::find(vars.begin(), vars.end(), u) == vars.end()) {
        return invalid_argument("square-root elimination: variable " + std::to_string(u) +
                                " is left but not asked for");
      }
    }
  }
  return Status::ok();
}

template <typename Scalar>
typename SqrtEliminator<Scalar>::Matrix SqrtEliminator<Scalar>::stacked_on(
    const std::vector<int>& vars) const {
  std::vector<int> pos(dims_.size(), -1);
  const std::vector<int> at = offsets(vars);
  for (std::size_t i = 0; i < vars.size(); ++i) pos[static_cast<std::size_t>(vars[i])] = at[i];
  Eigen::Index rows = 0;
  for (const Block& b : blocks_) rows += b.rows.rows();
  Matrix M = Matrix::Zero(rows, at.back());
  Eigen::Index r = 0;
  for (const Block& b : blocks_) {
    int c = 0;
    for (int u : b.vars) {
      const int d = dims_[static_cast<std::size_t>(u)];
      M.block(r, pos[static_cast<std::size_t>(u)], b.rows.rows(), d) = b.rows.middleCols(c, d);
      c += d;
    }
    r += b.rows.rows();
  }
  return M;
}

template <typename Scalar>
Result<typename SqrtEliminator<Scalar>::Matrix> SqrtEliminator<Scalar>::information_on(
    const std::vector<int>& vars) const {
  if (Status s = check_on(vars); !s) return s;
  std::vector<int> pos(dims_.size(), -1);
  const std::vector<int> at = offsets(vars);
  for (std::size_t i = 0; i < vars.size(); ++i) pos[static_cast<std::size_t>(vars[i])] = at[i];
  Matrix H = Matrix::Zero(at.back(), at.back());
  for (const Block& b : blocks_) {
    if (b.rows.rows() == 0) continue;
    // Its lower triangle (block columns before rows: vars increase, and so
    // does their place in H only if `vars` does; both triangles are
    // written where it does not, the upper rebuilt below from the lower).
    const Matrix G = gram_lower(b.rows);
    int ca = 0;
    for (int u : b.vars) {
      const int du = dims_[static_cast<std::size_t>(u)];
      int cb = 0;
      for (int w : b.vars) {
        const int dw = dims_[static_cast<std::size_t>(w)];
        if (cb > ca) break;
        const int pu = pos[static_cast<std::size_t>(u)], pw = pos[static_cast<std::size_t>(w)];
        if (cb == ca) {
          H.block(pu, pw, du, dw).template triangularView<Eigen::Lower>() +=
              G.block(ca, cb, du, dw);
        } else if (pu > pw) {
          H.block(pu, pw, du, dw) += G.block(ca, cb, du, dw);
        } else {
          H.block(pw, pu, dw, du) += G.block(ca, cb, du, dw).transpose();
        }
        cb += dw;
      }
      ca += du;
    }
  }
  H.template triangularView<Eigen::StrictlyUpper>() = H.transpose();
  return H;
}

template <typename Scalar>
Result<typename SqrtEliminator<Scalar>::Matrix> SqrtEliminator<Scalar>::root_on(
    const std::vector<int>& vars) const {
  if (Status s = check_on(vars); !s) return s;
  return trapezoidal(stacked_on(vars));
}

template <typename Scalar>
Result<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>> covariance_from_root(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& R) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  if (R.rows() != R.cols() || !(R.diagonal().array().abs() > Scalar(0)).all()) {
    return invalid_argument("square-root elimination: the information left is singular");
  }
  const Matrix Ri =
      R.template triangularView<Eigen::Upper>().solve(Matrix::Identity(R.rows(), R.cols()));
  return Matrix(Ri * Ri.transpose());
}

template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> whitened_jacobian(const Factor& f,
                                                                        const Values& values) {
  std::vector<Eigen::MatrixXd> J;
  (void)f.evaluate_error(values, &J);
  Eigen::Index cols = 0;
  for (const Eigen::MatrixXd& Jk : J) cols += Jk.cols();
  Eigen::MatrixXd stacked(f.residual_dim(), cols);
  cols = 0;
  for (const Eigen::MatrixXd& Jk : J) {
    stacked.middleCols(cols, Jk.cols()) = Jk;
    cols += Jk.cols();
  }
  if constexpr (std::is_same_v<Scalar, double>) {
    f.noise().whiten(stacked);
    return stacked;
  } else {
    return f.noise().sqrt_information().cast<Scalar>() * stacked.cast<Scalar>();
  }
}

template Eigen::MatrixXd whitened_jacobian<double>(const Factor&, const Values&);
template Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic> whitened_jacobian<long double>(
    const Factor&, const Values&);
template class SqrtEliminator<double>;
template class SqrtEliminator<long double>;
template Result<Eigen::MatrixXd> covariance_from_root(const Eigen::MatrixXd&);
template Result<Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>> covariance_from_root(
    const Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>&);

}  // namespace cobsp::graph
