// The inverse of an SPD matrix from its Cholesky factor equals the one
// from two triangular solves, at every size around the recursion's leaf.
#include "graph/dense_inverse.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <random>

namespace cobsp::graph {
namespace {

// A random SPD matrix with condition ~1e6 and entries of unequal scale.
Eigen::MatrixXd random_spd(Eigen::Index n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd Q = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
  Q = Eigen::HouseholderQR<Eigen::MatrixXd>(Q).householderQ();
  Eigen::VectorXd eigen(n);
  for (Eigen::Index i = 0; i < n; ++i) eigen(i) = std::pow(1e6, double(i) / double(n));
  Eigen::VectorXd scale(n);
  for (Eigen::Index i = 0; i < n; ++i) scale(i) = std::pow(10.0, (i % 7) - 3.0);
  return scale.asDiagonal() * Q * eigen.asDiagonal() * Q.transpose() * scale.asDiagonal();
}

TEST(DenseInverse, EqualsTheSolveWithTheIdentityAtEverySize) {
  for (Eigen::Index n : {1, 2, 3, 47, 48, 49, 96, 97, 130, 301}) {
    const Eigen::MatrixXd A = random_spd(n, static_cast<unsigned>(n));
    const Eigen::LLT<Eigen::MatrixXd> llt(A);
    ASSERT_EQ(llt.info(), Eigen::Success);
    const Eigen::MatrixXd fast = inverse_from_cholesky(llt.matrixLLT());
    const Eigen::MatrixXd reference = llt.solve(Eigen::MatrixXd::Identity(n, n));
    EXPECT_TRUE(fast.isApprox(fast.transpose(), 0.0)) << "symmetric, n = " << n;
    // Both are within cond * eps of the inverse (the scaled matrix's
    // condition is ~1e6); and the residual is no worse than the solve's.
    EXPECT_LT((fast - reference).norm() / reference.norm(), 1e-9) << "n = " << n;
    const auto residual = [&](const Eigen::MatrixXd& inverse) {
      return (A * inverse - Eigen::MatrixXd::Identity(n, n)).norm();
    };
    EXPECT_LT(residual(fast), 4 * residual(reference) + 1e-12) << "n = " << n;
  }
}

TEST(DenseInverse, ReadsOnlyTheLowerTriangle) {
  const Eigen::MatrixXd A = random_spd(100, 7);
  Eigen::MatrixXd L = Eigen::LLT<Eigen::MatrixXd>(A).matrixL();
  const Eigen::MatrixXd clean = inverse_from_cholesky(L);
  L.triangularView<Eigen::StrictlyUpper>().setConstant(std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(inverse_from_cholesky(L), clean);
}

}  // namespace
}  // namespace cobsp::graph
