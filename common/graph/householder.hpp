// Householder triangularisation of a dense block, for any scalar: the
// square-root elimination's kernel (graph/sqrt_elimination.cpp; for double
// through the dispatched dense kernels, graph/dense_kernels.hpp).
#pragma once

#include <Eigen/Core>
#include <Eigen/Householder>
#include <algorithm>

namespace cobsp::graph {

namespace householder_detail {
// Reflectors per panel, and the smallest trailing block (rows, columns) a
// panel's reflectors are applied to at once (compact WY, LAPACK's dlarft /
// dlarfb) rather than one by one: below it the block products cost more
// than they save (measured on the elimination's shapes: a 30 x 45 front 10%
// slower blocked, 77 x 141 1.6x and 215 x 312 1.9x faster).
constexpr Eigen::Index kPanel = 16;
constexpr Eigen::Index kBlockedRows = 48, kBlockedColumns = 32;
}  // namespace householder_detail

// M <- Q^T M for the Householder reflectors Q that zero its first
// `pivots` columns below the diagonal (all columns when pivots < 0: M <- R
// of its QR, zeros below R), in place. Panels of reflectors are formed one
// by one; on a large enough trailing block a panel is applied at once as
// I - V T^T V^T (the same reflectors, the same result up to rounding).
template <typename Derived>
inline void householder_triangularise(Eigen::MatrixBase<Derived>& M, Eigen::Index pivots = -1) {
  using Scalar = typename Derived::Scalar;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using householder_detail::kBlockedColumns;
  using householder_detail::kBlockedRows;
  using householder_detail::kPanel;
  const Eigen::Index rows = M.rows(), cols = M.cols();
  const Eigen::Index reduced = pivots < 0 ? cols : std::min(pivots, cols);
  const Eigen::Index steps = std::min(rows - 1, reduced);
  Eigen::Matrix<Scalar, 1, Eigen::Dynamic> work(cols);
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> tau(kPanel), beta(kPanel), column;
  Matrix V, T(kPanel, kPanel), W;
  for (Eigen::Index k0 = 0; k0 < steps; k0 += kPanel) {
    const Eigen::Index kb = std::min(kPanel, steps - k0), height = rows - k0;
    const Eigen::Index trailing = cols - k0 - kb;
    const bool blocked = height >= kBlockedRows && trailing >= kBlockedColumns;
    // The panel's reflectors, each applied to the rest of the panel (and,
    // unblocked, to every column right of it).
    const Eigen::Index right = blocked ? kb : cols - k0;
    for (Eigen::Index j = 0; j < kb; ++j) {
      const Eigen::Index k = k0 + j, below = rows - k;
      M.col(k).tail(below).makeHouseholderInPlace(tau(j), beta(j));
      M.block(k, k + 1, below, right - j - 1)
          .applyHouseholderOnTheLeft(M.col(k).tail(below - 1), tau(j), work.data());
    }
    if (blocked) {
      // H_0 ... H_kb-1 = I - V T V^T (T upper triangular); applied
      // transposed, H_kb-1 ... H_0 A = A - V T^T (V^T A).
      V = M.block(k0, k0, height, kb).template triangularView<Eigen::UnitLower>();
      for (Eigen::Index i = 0; i < kb; ++i) {
        T(i, i) = tau(i);
        if (i == 0) continue;
        column.noalias() = V.leftCols(i).transpose() * V.col(i);
        // (Column i is outside the corner it is computed from.)
        T.col(i).head(i).noalias() =
            T.topLeftCorner(i, i).template triangularView<Eigen::Upper>() * column;
        T.col(i).head(i) *= -tau(i);
      }
      auto A = M.block(k0, k0 + kb, height, trailing);
      W.noalias() = V.transpose() * A;
      W = T.topLeftCorner(kb, kb).transpose().template triangularView<Eigen::Lower>() * W;
      A.noalias() -= V * W;
    }
    for (Eigen::Index j = 0; j < kb; ++j) {
      const Eigen::Index k = k0 + j;
      M(k, k) = beta(j);
      M.col(k).tail(rows - k - 1).setZero();
    }
  }
}

}  // namespace cobsp::graph
