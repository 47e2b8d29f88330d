#include "graph/dense_inverse.hpp"

#include <Eigen/Dense>

#include "core/status.hpp"
#include "graph/lower_inverse.hpp"

namespace cobsp::graph {

Eigen::MatrixXd inverse_from_cholesky(const Eigen::Ref<const Eigen::MatrixXd>& L) {
  COBSP_CHECK(L.rows() == L.cols(), "inverse_from_cholesky: the factor is square");
  Eigen::MatrixXd X = L;
  invert_lower(X);
  Eigen::MatrixXd A(L.rows(), L.cols());
  lower_gram(X, A);
  copy_lower_to_upper(A);
  return A;
}

void copy_lower_to_upper(Eigen::Ref<Eigen::MatrixXd> A) {
  COBSP_CHECK(A.rows() == A.cols(), "copy_lower_to_upper: the matrix is square");
  for (Eigen::Index j = 0; j + 1 < A.rows(); ++j) {
    A.block(j, j + 1, 1, A.rows() - j - 1) = A.block(j + 1, j, A.rows() - j - 1, 1).transpose();
  }
}

}  // namespace cobsp::graph
