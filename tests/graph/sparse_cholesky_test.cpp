#include "graph/sparse_cholesky.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

namespace cobsp::graph {
namespace {

// A random sparse SPD matrix: banded couplings plus a few long-range ones.
SparseMatrix random_spd(int n, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2 * n, n);
  for (int r = 0; r < 2 * n; ++r) {
    const int c = r % n;
    J(r, c) = 2.0 + u(g);
    if (c + 1 < n) J(r, c + 1) = u(g);
    if (r % 7 == 0) J(r, (c * 13 + 5) % n) += u(g);
  }
  const Eigen::MatrixXd A = J.transpose() * J;
  const Eigen::MatrixXd U = A.triangularView<Eigen::Upper>();
  SparseMatrix S = U.sparseView();
  S.makeCompressed();
  return S;
}

TEST(SparseCholesky, InverseBlockEqualsDenseInverse) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const SparseMatrix A = random_spd(60, seed);
    SparseCholesky c;
    ASSERT_TRUE(c.factorize(A));
    const Eigen::MatrixXd U(A);
    const Eigen::MatrixXd sym = U.selfadjointView<Eigen::Upper>();
    const Eigen::MatrixXd full = sym.inverse();
    const std::vector<int> idx = {3, 17, 18, 59, 40};
    const Eigen::MatrixXd block = c.inverse_block(idx);
    for (std::size_t i = 0; i < idx.size(); ++i)
      for (std::size_t j = 0; j < idx.size(); ++j)
        EXPECT_NEAR(block(i, j), full(idx[i], idx[j]), 1e-12 * full.cwiseAbs().maxCoeff());
    EXPECT_LT((block - c.inverse_block_dense(idx)).norm(), 1e-12 * block.norm());
  }
}

TEST(SparseCholesky, NotPositiveDefiniteNamesTheColumn) {
  SparseMatrix A(3, 3);
  A.insert(0, 0) = 1.0;
  A.insert(1, 1) = -1.0;
  A.insert(2, 2) = 1.0;
  A.makeCompressed();
  SparseCholesky c;
  EXPECT_FALSE(c.factorize(A));
  EXPECT_EQ(c.failed_column(), 1);
}

}  // namespace
}  // namespace cobsp::graph
