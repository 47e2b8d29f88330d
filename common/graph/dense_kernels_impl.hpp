// The kernels of dense_kernels.hpp, included once per instruction set
// (dense_kernels.cpp, dense_kernels_avx2.cpp): internal linkage, so each
// translation unit keeps its own code.
#pragma once

#include <Eigen/Cholesky>

#include "graph/dense_kernels.hpp"
#include "graph/householder.hpp"

namespace cobsp::graph {
namespace {

using ConstMap = Eigen::Map<const Eigen::MatrixXd>;
using Map = Eigen::Map<Eigen::MatrixXd>;

int projected_inverse_impl(int n, double* H_data, int ld, int m, const double* Gt_data,
                           double* cov_data, double* condition) {
  Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> H(H_data, n, n, Eigen::OuterStride<>(ld));
  const Eigen::VectorXd s = H.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  // s H s, its lower triangle, in place (each entry as (s_i H_ij) s_j).
  for (int j = 0; j < n; ++j) {
    H.col(j).tail(n - j) = (s.tail(n - j).array() * H.col(j).tail(n - j).array()) * s(j);
  }
  Eigen::Ref<Eigen::MatrixXd> scaled(H);
  const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(scaled);  // in place: reads the lower triangle
  if (llt.info() != Eigen::Success) return 0;
  Eigen::MatrixXd C = s.asDiagonal() * ConstMap(Gt_data, n, m);
  llt.matrixL().solveInPlace(C);
  Map cov(cov_data, m, m);
  cov.setZero();
  cov.selfadjointView<Eigen::Lower>().rankUpdate(C.transpose());
  cov.triangularView<Eigen::StrictlyUpper>() = cov.transpose();
  *condition = 1.0 / llt.rcond();
  return 1;
}

int prior_block_inverse_impl(int na, int nb, const double* info_a_data, const double* X_data,
                             const double* cov_ab_data, const double* cov_bb_data, double* out_data,
                             int ld) {
  const ConstMap info_a(info_a_data, na, na), X(X_data, na, nb), cov_ab(cov_ab_data, na, nb);
  Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> out(out_data, na + nb, na + nb,
                                                           Eigen::OuterStride<>(ld));
  // S = Cov_BB - Cov_BA X is factored Jacobi-scaled: with its scale s and
  // s S s = L L^T, S^-1 = V^T V for V = L^-1 s, X S^-1 = W V and
  // X S^-1 X^T = W W^T for W = X s L^-T.
  out.topLeftCorner(na, na) = info_a;
  Eigen::MatrixXd S = ConstMap(cov_bb_data, nb, nb);
  S.noalias() -= cov_ab.transpose() * X;
  if (!(S.diagonal().array() > 0).all()) return 0;
  const Eigen::VectorXd scale = S.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::LLT<Eigen::MatrixXd> llt(scale.asDiagonal() * S * scale.asDiagonal());
  if (llt.info() != Eigen::Success) return 0;
  Eigen::MatrixXd W = X * scale.asDiagonal();
  llt.matrixU().solveInPlace<Eigen::OnTheRight>(W);
  Eigen::MatrixXd V = scale.asDiagonal();
  llt.matrixL().solveInPlace(V);
  auto AA = out.topLeftCorner(na, na);
  AA.selfadjointView<Eigen::Lower>().rankUpdate(W);
  AA.triangularView<Eigen::StrictlyUpper>() = AA.transpose();
  out.topRightCorner(na, nb).noalias() = -W * V;
  out.bottomLeftCorner(nb, na) = out.topRightCorner(na, nb).transpose();
  out.bottomRightCorner(nb, nb).noalias() = V.transpose() * V;
  return 1;
}

void multiply_impl(int r, int k, int c, const double* A, const double* B, double* C) {
  Map(C, r, c).noalias() = ConstMap(A, r, k) * ConstMap(B, k, c);
}

void gram_impl(int rows, int cols, const double* M_data, int ld, double* G_data) {
  const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> M(M_data, rows, cols,
                                                                     Eigen::OuterStride<>(ld));
  Map G(G_data, cols, cols);
  G.setZero();
  G.selfadjointView<Eigen::Lower>().rankUpdate(M.transpose());
}

void triangularise_impl(int rows, int cols, int pivots, double* M, int ld) {
  Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> block(M, rows, cols,
                                                             Eigen::OuterStride<>(ld));
  householder_triangularise(block, pivots);
}

CobspDenseKernels kernel_table(const char* name) {
  return CobspDenseKernels{name,           &projected_inverse_impl, &prior_block_inverse_impl,
                           &multiply_impl, &triangularise_impl,     &gram_impl};
}

}  // namespace
}  // namespace cobsp::graph
