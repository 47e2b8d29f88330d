// Jacobi scaling of a symmetric matrix's leading block, shared by the
// dense kernel tables (dense_kernels_impl.hpp, dense_kernels_openblas.cpp):
// internal linkage, so the AVX2 module keeps its own copy.
#pragma once

#include <Eigen/Core>

namespace cobsp::graph {
namespace {

// With M = [[A, .], [B, C]] (A d x d, only M's lower triangle read):
// A <- s A s (its lower triangle, each entry as (s_i A_ij) s_j), B <- B s,
// s = diag(A)^-1/2 (a diagonal under 1e-300 taken as 1e-300).
inline void jacobi_scale_leading(Eigen::Ref<Eigen::MatrixXd> M, int d) {
  auto A = M.topLeftCorner(d, d);
  auto B = M.bottomLeftCorner(M.rows() - d, d);
  const Eigen::VectorXd s = A.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  for (int j = 0; j < d; ++j) {
    A.col(j).tail(d - j) = (s.tail(d - j).array() * A.col(j).tail(d - j).array()) * s(j);
    B.col(j) *= s(j);
  }
}

}  // namespace
}  // namespace cobsp::graph
