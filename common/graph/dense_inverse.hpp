// Dense inverses of symmetric positive definite matrices from their
// Cholesky factor (the condensed beliefs' information forms).
#pragma once

#include <Eigen/Core>

namespace cobsp::graph {

// A^-1 for A = L L^T, from L (its lower triangle is read; the rest of the
// matrix is ignored, so Eigen::LLT::matrixLLT() can be passed as it is):
// L^-1, then L^-T L^-1, each by recursive halving as LAPACK's potri does,
// n^3/6 multiply-adds apiece. (Eigen's llt.solve(Identity) costs n^3: two
// triangular solves with n right-hand sides.) The result is symmetric.
Eigen::MatrixXd inverse_from_cholesky(const Eigen::Ref<const Eigen::MatrixXd>& L);

// A square matrix's strictly upper triangle <- its strictly lower one
// transposed (after a lower-only update such as a rank update).
void copy_lower_to_upper(Eigen::Ref<Eigen::MatrixXd> A);

}  // namespace cobsp::graph
