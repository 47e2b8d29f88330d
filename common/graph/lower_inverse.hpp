// The inverse of a Cholesky factor and the Gram matrix of a triangular one
// by recursive halving (as LAPACK's trtri and lauum do), shared by
// graph/dense_inverse.cpp and the dense kernel tables, and a small
// fixed-size factor's inverse by substitution (graph/factor.cpp's noise
// models): internal linkage, so each module keeps its own copy.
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

// X <- L^-1 for L lower triangular (its lower triangle read, X's strict
// upper triangle zero), by forward substitution column by column, each
// step an axpy down a column. Eigen's triangular solve with a matrix right
// side takes its blocked GEMM path even at 15 x 15: most of a combined IMU
// factor's construction, which the planner does ~6000 times a decision.
template <int N>
void invert_lower_small(const Eigen::Matrix<double, N, N>& L, Eigen::Matrix<double, N, N>& X) {
  const Eigen::Index n = L.rows();
  const Eigen::Matrix<double, N, 1> reciprocal = L.diagonal().cwiseInverse();
  X.setZero(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    X(j, j) = 1.0;
    for (Eigen::Index k = j; k < n; ++k) {
      const double x = X(k, j) * reciprocal(k);
      X(k, j) = x;
      for (Eigen::Index i = k + 1; i < n; ++i) X(i, j) -= L(i, k) * x;
    }
  }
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
