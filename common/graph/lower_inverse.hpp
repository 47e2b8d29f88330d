// The inverse of a Cholesky factor and the Gram matrix of a triangular one
// by recursive halving (as LAPACK's trtri and lauum do), shared by
// graph/dense_inverse.cpp and the dense kernel tables: internal linkage,
// so the AVX2 module keeps its own copy.
#pragma once

#include <Eigen/Dense>

namespace cobsp::graph {
namespace {

// Below this size a block is done by Eigen's own triangular kernels.
constexpr Eigen::Index kLeaf = 48;

// The lower triangle of X <- its inverse. With X = [[L11, 0], [L21, L22]]:
// X^-1 = [[L11^-1, 0], [-L22^-1 L21 L11^-1, L22^-1]].
inline void invert_lower(Eigen::Ref<Eigen::MatrixXd> X) {
  const Eigen::Index n = X.rows();
  if (n <= kLeaf) {
    Eigen::MatrixXd inverse = Eigen::MatrixXd::Identity(n, n);
    X.triangularView<Eigen::Lower>().solveInPlace(inverse);
    X.triangularView<Eigen::Lower>() = inverse;
    return;
  }
  const Eigen::Index n1 = n / 2, n2 = n - n1;
  invert_lower(X.topLeftCorner(n1, n1));
  invert_lower(X.bottomRightCorner(n2, n2));
  const Eigen::MatrixXd T =
      X.bottomLeftCorner(n2, n1) * X.topLeftCorner(n1, n1).triangularView<Eigen::Lower>();
  X.bottomLeftCorner(n2, n1).noalias() =
      -(X.bottomRightCorner(n2, n2).triangularView<Eigen::Lower>() * T);
}

// The lower triangle of A <- X^T X, X lower triangular (its lower triangle
// read). With X as above: A11 = X11^T X11 + X21^T X21, A21 = X22^T X21,
// A22 = X22^T X22.
inline void lower_gram(const Eigen::Ref<const Eigen::MatrixXd>& X, Eigen::Ref<Eigen::MatrixXd> A) {
  const Eigen::Index n = X.rows();
  if (n <= kLeaf) {
    const Eigen::MatrixXd lower = X.triangularView<Eigen::Lower>();
    A.triangularView<Eigen::Lower>() = lower.transpose() * lower;
    return;
  }
  const Eigen::Index n1 = n / 2, n2 = n - n1;
  const auto X21 = X.bottomLeftCorner(n2, n1);
  lower_gram(X.bottomRightCorner(n2, n2), A.bottomRightCorner(n2, n2));
  A.bottomLeftCorner(n2, n1).noalias() =
      X.bottomRightCorner(n2, n2).triangularView<Eigen::Lower>().transpose() * X21;
  lower_gram(X.topLeftCorner(n1, n1), A.topLeftCorner(n1, n1));
  A.topLeftCorner(n1, n1).selfadjointView<Eigen::Lower>().rankUpdate(X21.transpose());
}

}  // namespace
}  // namespace cobsp::graph
