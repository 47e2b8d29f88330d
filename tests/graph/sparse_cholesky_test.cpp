#include "graph/sparse_cholesky.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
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
    // The two-half solve of an LL' factor: entries asked one path at a
    // time, then the rest, equal the whole solve.
    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(60, -1.0, 2.0);
    const Eigen::VectorXd x = c.solve(b);
    ASSERT_TRUE(c.begin_solve(b));
    const Eigen::VectorXd some = c.solution_at(idx);
    for (std::size_t i = 0; i < idx.size(); ++i) {
      EXPECT_NEAR(some(static_cast<Eigen::Index>(i)), x(idx[i]), 1e-12 * x.norm());
    }
    EXPECT_LT((c.solution() - x).norm(), 1e-12 * x.norm());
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

// A random sparse "Jacobian transpose" C (n x m): each column a residual
// row touching a few neighbouring variables among the first `active` rows.
SparseMatrix random_jacobian_t(int n, int active, int m, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, active - 1);
  std::vector<Eigen::Triplet<double, int>> t;
  for (int j = 0; j < m; ++j) {
    const int r = pick(g);
    t.emplace_back(r, j, 2.0 + u(g));
    t.emplace_back((r + 1) % active, j, u(g));
    t.emplace_back((r * 7 + 3) % active, j, 0.5 * u(g));
  }
  SparseMatrix C(n, m);
  C.setFromTriplets(t.begin(), t.end());
  C.makeCompressed();
  return C;
}

Eigen::MatrixXd dense_inverse_block(const Eigen::MatrixXd& A, const std::vector<int>& idx) {
  const Eigen::MatrixXd inv = A.inverse();
  Eigen::MatrixXd out(idx.size(), idx.size());
  for (std::size_t i = 0; i < idx.size(); ++i)
    for (std::size_t j = 0; j < idx.size(); ++j) out(i, j) = inv(idx[i], idx[j]);
  return out;
}

// The modifiable LDL' factor follows its matrix exactly through a product
// factorisation with reserved identity rows last, a rank-k update, new
// variables taking reserved rows (update, then downdate of the identity) and
// a downdate: solves and inverse
// blocks equal those of the dense matrix at every step.
// Many indices, unsorted (several 64-column blocks of the solve and of the
// product, whose columns are ordered by where their paths start), from an
// factor and an updated (modified LDL') one: the dense inverse's block, and the
// same bits on 1, 2 and 3 threads.
TEST(SparseCholesky, LargeInverseBlockOnAnyNumberOfThreads) {
  std::mt19937 g(4);
  const int n = 400;
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = i;
  std::shuffle(idx.begin(), idx.end(), g);
  idx.resize(170);
  auto expect_block = [&](const SparseCholesky& c, const Eigen::MatrixXd& A, const char* what) {
    const Eigen::MatrixXd reference = dense_inverse_block(A, idx);
    const Eigen::MatrixXd one = c.inverse_block(idx, 1);
    EXPECT_LT((one - reference).cwiseAbs().maxCoeff(), 1e-11 * reference.cwiseAbs().maxCoeff())
        << what;
    EXPECT_EQ(one, one.transpose()) << what;
    for (int threads : {2, 3}) EXPECT_EQ(c.inverse_block(idx, threads), one) << what;
  };
  {
    const SparseMatrix U = random_spd(n, 5);
    SparseCholesky c;
    ASSERT_TRUE(c.factorize(U));
    const Eigen::MatrixXd A = Eigen::MatrixXd(U).selfadjointView<Eigen::Upper>();
    expect_block(c, A, "factorised");
  }
  {
    const SparseMatrix C = random_jacobian_t(n, n, 3 * n, 6);
    SparseCholesky c;
    ASSERT_TRUE(c.factorize_product(C, SparseCholesky::amd_ordering_of_product(C, n)));
    const SparseMatrix U = random_jacobian_t(n, n, 20, 7);
    ASSERT_TRUE(c.update(U));  // a modified (LDL') factor
    const Eigen::MatrixXd A = Eigen::MatrixXd(C) * Eigen::MatrixXd(C).transpose() +
                              Eigen::MatrixXd(U) * Eigen::MatrixXd(U).transpose();
    expect_block(c, A, "updated");
  }
}

TEST(SparseCholesky, ModifiedFactorFollowsItsMatrix) {
  const int n = 50, active = 40;  // rows 40..49 are reserved (identity)
  SparseMatrix C = random_jacobian_t(n, active, 3 * active, 7);
  SparseMatrix reserved(n, n - active);
  for (int i = active; i < n; ++i) reserved.insert(i, i - active) = 1.0;
  SparseMatrix C_full(n, C.cols() + reserved.cols());
  C_full.leftCols(C.cols()) = C;
  C_full.rightCols(reserved.cols()) = reserved;
  C_full.makeCompressed();
  const std::vector<int> perm = SparseCholesky::amd_ordering_of_product(C_full, active);
  for (int i = active; i < n; ++i) ASSERT_EQ(perm[i], i) << "reserved rows stay last";
  SparseCholesky chol;
  ASSERT_TRUE(chol.factorize_product(C_full, perm));
  Eigen::MatrixXd A = Eigen::MatrixXd(C_full) * Eigen::MatrixXd(C_full).transpose();
  const std::vector<int> idx = {0, 5, 39, 41, 49};
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
  const auto expect_matches = [&](const char* step) {
    const double scale = A.inverse().cwiseAbs().maxCoeff();
    EXPECT_LT((chol.solve(b) - A.ldlt().solve(b)).norm(), 1e-10 * scale * b.norm()) << step;
    // Two halves (LDL'): a few rows' paths first, then all of it.
    const Eigen::VectorXd x = A.ldlt().solve(b);
    ASSERT_TRUE(chol.begin_solve(b));
    const Eigen::VectorXd some = chol.solution_at({49, 5});
    EXPECT_NEAR(some(0), x(49), 1e-10 * scale * b.norm()) << step;
    EXPECT_NEAR(some(1), x(5), 1e-10 * scale * b.norm()) << step;
    EXPECT_LT((chol.solution() - x).norm(), 1e-10 * scale * b.norm()) << step;
    EXPECT_LT((chol.inverse_block(idx) - dense_inverse_block(A, idx)).cwiseAbs().maxCoeff(),
              1e-11 * scale)
        << step;
  };
  expect_matches("factorisation");

  const SparseMatrix U = random_jacobian_t(n, active, 6, 8);
  ASSERT_TRUE(chol.update(U));
  A += Eigen::MatrixXd(U) * Eigen::MatrixXd(U).transpose();
  expect_matches("update");

  // New variables 40 and 41 take reserved rows as the incremental smoother
  // does it: an update with their factors' Jacobians on all rows (coupling
  // them to old rows and each other), then a downdate of the reserved
  // identity they held.
  {
    SparseMatrix J(n, 3);
    J.insert(3, 0) = 0.3;
    J.insert(40, 0) = 1.7;
    J.insert(17, 1) = -0.2;
    J.insert(41, 1) = 1.4;
    J.insert(40, 2) = 0.5;
    J.insert(41, 2) = -0.9;
    J.makeCompressed();
    ASSERT_TRUE(chol.update(J));
    SparseMatrix E(n, 2);
    E.insert(40, 0) = 1.0;
    E.insert(41, 1) = 1.0;
    E.makeCompressed();
    ASSERT_TRUE(chol.update(E, /*downdate=*/true));
    A += Eigen::MatrixXd(J) * Eigen::MatrixXd(J).transpose();
    A -= Eigen::MatrixXd(E) * Eigen::MatrixXd(E).transpose();
  }
  // Reserved rows are ordered last: the pivot of the last one is its Schur
  // complement, 1 / (A^-1)(49, 49); of 41 after the others (42..49 are
  // still identity and uncoupled), 1 / (A^-1)(41, 41).
  EXPECT_NEAR(chol.pivot(41), 1.0 / A.inverse()(41, 41), 1e-12);
  EXPECT_NEAR(chol.pivot(49), 1.0, 1e-15);
  expect_matches("new variables");

  ASSERT_TRUE(chol.update(U, /*downdate=*/true));
  A -= Eigen::MatrixXd(U) * Eigen::MatrixXd(U).transpose();
  expect_matches("downdate");
}

TEST(SparseCholesky, ConstrainedOrderingPlacesLaterSetsLast) {
  const int n = 60, active = 50;
  // More columns than 4x the ordered rows: cholmod_camd's workspace case
  // (sparse_cholesky.cpp), which corrupted the heap before it was handled.
  SparseMatrix C = random_jacobian_t(n, active, 6 * active, 11);
  // The rows after `active` as unit columns appended after C's own columns
  // (as the incremental smoother lays out its reserve).
  SparseMatrix C_full(n, C.cols() + (n - active));
  {
    std::vector<Eigen::Triplet<double, int>> t;
    for (int j = 0; j < C.outerSize(); ++j) {
      for (SparseMatrix::InnerIterator it(C, j); it; ++it) t.emplace_back(it.row(), j, it.value());
    }
    for (int i = active; i < n; ++i)
      t.emplace_back(i, static_cast<int>(C.cols()) + i - active, 1.0);
    C_full.setFromTriplets(t.begin(), t.end());
    C_full.makeCompressed();
  }
  // Rows 10, 20, ..., 40 constrained last: they take the last places before
  // the reserve, and the result is a permutation.
  std::vector<int> constraints(active, 0);
  for (int r = 10; r < active; r += 10) constraints[r] = 1;
  const std::vector<int> perm =
      SparseCholesky::amd_ordering_of_product(C_full, active, constraints);
  ASSERT_EQ(perm.size(), static_cast<std::size_t>(n));
  std::vector<int> sorted = perm;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < n; ++i) ASSERT_EQ(sorted[i], i) << "a permutation";
  for (int k = 0; k < active; ++k) {
    EXPECT_EQ(constraints[perm[k]], k >= active - 4 ? 1 : 0) << "position " << k;
  }
  for (int i = active; i < n; ++i) EXPECT_EQ(perm[i], i) << "reserved rows stay last";
  SparseCholesky chol;
  ASSERT_TRUE(chol.factorize_product(C_full, perm));
  const Eigen::MatrixXd A = Eigen::MatrixXd(C_full) * Eigen::MatrixXd(C_full).transpose();
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
  EXPECT_LT((chol.solve(b) - A.ldlt().solve(b)).norm(),
            1e-10 * A.inverse().cwiseAbs().maxCoeff() * b.norm());
}

TEST(SparseCholesky, DowndateToIndefiniteIsAnError) {
  SparseMatrix C(2, 2);
  C.insert(0, 0) = 1.0;
  C.insert(1, 1) = 1.0;
  C.makeCompressed();
  SparseCholesky chol;
  ASSERT_TRUE(chol.factorize_product(C, {0, 1}));
  SparseMatrix D(2, 1);
  D.insert(1, 0) = 2.0;
  D.makeCompressed();
  const Status s = chol.update(D, /*downdate=*/true);
  EXPECT_FALSE(s);
  EXPECT_NE(s.message().find("not positive definite"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace cobsp::graph
