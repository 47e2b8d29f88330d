// Householder triangularisation of a dense block, for any scalar: the
// square-root elimination's kernel (graph/sqrt_elimination.cpp; for double
// through the dispatched dense kernels, graph/dense_kernels.hpp).
#pragma once

#include <Eigen/Householder>
#include <algorithm>

namespace cobsp::graph {

// M <- Q^T M for the Householder reflectors Q that zero its first
// `pivots` columns below the diagonal (all columns when pivots < 0: M <- R
// of its QR, zeros below R), in place, unblocked: the blocks here are tens
// of rows, where Eigen's blocked HouseholderQR spent as long building its
// block reflectors as applying them.
template <typename Derived>
inline void householder_triangularise(Eigen::MatrixBase<Derived>& M, Eigen::Index pivots = -1) {
  using Scalar = typename Derived::Scalar;
  const Eigen::Index rows = M.rows(), cols = M.cols();
  const Eigen::Index reduced = pivots < 0 ? cols : std::min(pivots, cols);
  Eigen::Matrix<Scalar, 1, Eigen::Dynamic> work(cols);
  for (Eigen::Index k = 0; k < std::min(rows - 1, reduced); ++k) {
    const Eigen::Index below = rows - k;
    Scalar tau, beta;
    M.col(k).tail(below).makeHouseholderInPlace(tau, beta);
    M.block(k, k + 1, below, cols - k - 1)
        .applyHouseholderOnTheLeft(M.col(k).tail(below - 1), tau, work.data());
    M(k, k) = beta;
    M.col(k).tail(below - 1).setZero();
  }
}

}  // namespace cobsp::graph
