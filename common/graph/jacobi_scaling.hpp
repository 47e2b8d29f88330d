// Jacobi scaling of a symmetric matrix's leading block, shared by the
// dense kernel tables (dense_kernels_impl.hpp, dense_kernels_openblas.cpp):
// internal linkage, so the AVX2 module keeps its own copy.
#pragma once

#include <Eigen/Core>

namespace cobsp::graph {
namespace {

// out's lower triangle <- s_i in_ij s_j (each entry as (s_i in_ij) s_j)
// from in's lower triangle (both n x n; in may be out).
inline void scale_lower(const Eigen::Ref<const Eigen::MatrixXd>& in, const Eigen::VectorXd& s,
                        Eigen::Ref<Eigen::MatrixXd> out) {
  const Eigen::Index n = in.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    out.col(j).tail(n - j) = (s.tail(n - j).array() * in.col(j).tail(n - j).array()) * s(j);
  }
}

// out (n x n, leading dimension n) <- s A s, its lower triangle, from A's
// (n x n, leading dimension ld), s = diag(A)^-1/2 (returned); empty when a
// diagonal entry is not positive.
inline Eigen::VectorXd jacobi_scaled_copy(int n, const double* A_data, int ld, double* out_data) {
  const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> A(A_data, n, n,
                                                                     Eigen::OuterStride<>(ld));
  if (!(A.diagonal().array() > 0).all()) return {};
  Eigen::VectorXd s = A.diagonal().cwiseSqrt().cwiseInverse();
  Eigen::Map<Eigen::MatrixXd> out(out_data, n, n);
  scale_lower(A, s, out);
  return s;
}

// With M = [[A, .], [B, C]] (A d x d, only M's lower triangle read):
// A <- s A s (its lower triangle, each entry as (s_i A_ij) s_j), B <- B s,
// s = diag(A)^-1/2 (a diagonal under 1e-300 taken as 1e-300).
inline void jacobi_scale_leading(Eigen::Ref<Eigen::MatrixXd> M, int d) {
  auto A = M.topLeftCorner(d, d);
  auto B = M.bottomLeftCorner(M.rows() - d, d);
  const Eigen::VectorXd s = A.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  scale_lower(A, s, A);
  B = B * s.asDiagonal();
}

}  // namespace
}  // namespace cobsp::graph
