// Square-root elimination by variables equals a dense QR of the whole
// stacked Jacobian (long double), on a chain with shared variables and
// unequal column scales; its errors name what and where and change nothing.
#include "graph/sqrt_elimination.hpp"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <random>

namespace cobsp::graph {
namespace {

using MatrixL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

struct Rows {
  std::vector<int> vars;
  Eigen::MatrixXd rows;
};

// A chain of `chain` (>= 4) variables (dimensions 2, 4, 3, ...) with a
// prior on the first and random rows between neighbours, plus three
// "landmarks" (the last variables) each seen from several chain variables. Columns are
// scaled over six decades, as positions beside biases are.
struct Problem {
  std::vector<int> dims;
  std::vector<Rows> factors;
  int chain = 0;
};
Problem make_problem(int chain, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Problem p;
  p.chain = chain;
  for (int i = 0; i < chain; ++i) p.dims.push_back(2 + (i * 5) % 3);
  for (int l = 0; l < 3; ++l) p.dims.push_back(3);
  std::vector<double> scale;
  for (std::size_t v = 0; v < p.dims.size(); ++v) {
    for (int c = 0; c < p.dims[v]; ++c) scale.push_back(std::pow(10.0, (scale.size() % 7) - 3.0));
  }
  std::vector<int> offset(p.dims.size() + 1, 0);
  for (std::size_t v = 0; v < p.dims.size(); ++v) offset[v + 1] = offset[v] + p.dims[v];
  const auto random_rows = [&](const std::vector<int>& vars, int rows) {
    int cols = 0;
    for (int v : vars) cols += p.dims[static_cast<std::size_t>(v)];
    Eigen::MatrixXd R(rows, cols);
    int c = 0;
    for (int v : vars) {
      for (int k = 0; k < p.dims[static_cast<std::size_t>(v)]; ++k, ++c) {
        for (int r = 0; r < rows; ++r) {
          R(r, c) = normal(rng) /
                    scale[static_cast<std::size_t>(offset[static_cast<std::size_t>(v)] + k)];
        }
      }
    }
    return R;
  };
  p.factors.push_back({{0}, random_rows({0}, p.dims[0])});
  for (int i = 0; i + 1 < chain; ++i) {
    // Rows listed with the later variable first: add() must sort them.
    p.factors.push_back(
        {{i + 1, i}, random_rows({i + 1, i}, p.dims[static_cast<std::size_t>(i)] + 1)});
  }
  for (int l = 0; l < 3; ++l) {  // each seen from every third variable and the last
    for (int i = l; i < chain; i += 3) {
      if (i != chain - 1) p.factors.push_back({{i, chain + l}, random_rows({i, chain + l}, 2)});
    }
    p.factors.push_back({{chain - 1, chain + l}, random_rows({chain - 1, chain + l}, 2)});
  }
  return p;
}

// The whole stacked Jacobian, variables in order.
MatrixL whole_jacobian(const Problem& p) {
  std::vector<int> offset(p.dims.size() + 1, 0);
  for (std::size_t v = 0; v < p.dims.size(); ++v) offset[v + 1] = offset[v] + p.dims[v];
  Eigen::Index rows = 0;
  for (const Rows& f : p.factors) rows += f.rows.rows();
  MatrixL J = MatrixL::Zero(rows, offset.back());
  Eigen::Index r = 0;
  for (const Rows& f : p.factors) {
    int c = 0;
    for (int v : f.vars) {
      const int d = p.dims[static_cast<std::size_t>(v)];
      J.block(r, offset[static_cast<std::size_t>(v)], f.rows.rows(), d) =
          f.rows.middleCols(c, d).cast<long double>();
      c += d;
    }
    r += f.rows.rows();
  }
  return J;
}

// The reference: the covariance of the last `tail` columns from a dense
// Householder QR of the whole Jacobian (long double; those columns last).
MatrixL reference_covariance(const MatrixL& J, Eigen::Index tail) {
  const Eigen::HouseholderQR<MatrixL> qr(J);
  const MatrixL R = qr.matrixQR().topRows(J.cols()).triangularView<Eigen::Upper>();
  const MatrixL Rt = R.bottomRightCorner(tail, tail);
  const MatrixL Ri = Rt.triangularView<Eigen::Upper>().solve(MatrixL::Identity(tail, tail));
  return Ri * Ri.transpose();
}

template <typename Scalar>
Result<MatrixL> eliminated_covariance(const Problem& p, int keep_from) {
  SqrtEliminator<Scalar> e(p.dims);
  for (const Rows& f : p.factors) {
    const Status s = e.add(f.vars, f.rows.cast<Scalar>());
    if (!s) return s;
  }
  for (int v = 0; v < keep_from; ++v) {
    const Status s = e.eliminate_next("variable " + std::to_string(v));
    if (!s) return s;
  }
  std::vector<int> left;
  for (int v = keep_from; v < static_cast<int>(p.dims.size()); ++v) left.push_back(v);
  auto R = e.root_on(left);
  if (!R) return R.status();
  auto cov = covariance_from_root<Scalar>(*R);
  if (!cov) return cov.status();
  return MatrixL(cov->template cast<long double>());
}

TEST(SqrtEliminator, EqualsADenseQrOfTheWholeJacobian) {
  for (int chain : {4, 7, 12, 30}) {
    const Problem p = make_problem(chain, static_cast<unsigned>(chain));
    const MatrixL J = whole_jacobian(p);
    // Keep the last chain variable and the landmarks.
    const int keep_from = chain - 1;
    Eigen::Index tail = 0;
    for (std::size_t v = static_cast<std::size_t>(keep_from); v < p.dims.size(); ++v)
      tail += p.dims[v];
    const MatrixL reference = reference_covariance(J, tail);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J.cast<double>());
    const double kappa = svd.singularValues()(0) / svd.singularValues().tail(1)(0);
    auto ld = eliminated_covariance<long double>(p, keep_from);
    auto d = eliminated_covariance<double>(p, keep_from);
    ASSERT_TRUE(ld) << ld.status().to_string();
    ASSERT_TRUE(d) << d.status().to_string();
    const double e_ld = static_cast<double>((*ld - reference).norm() / reference.norm());
    const double e_d = static_cast<double>((*d - reference).norm() / reference.norm());
    const double u = std::numeric_limits<double>::epsilon() / 2;
    std::printf("chain %d: condition of J %.1e; long double %.1e, double %.1e (kappa u %.1e)\n",
                chain, kappa, e_ld, e_d, kappa * u);
    // The column scales put kappa(J) at ~1e6..1e7; the kept variables'
    // covariance is well determined, so both are at their roundoff
    // (measured: long double 2e-19 ... 1.1e-18, double 1.1e-16 ... 7e-16).
    EXPECT_LT(e_ld, 1e-17) << "chain " << chain;
    EXPECT_LT(e_d, 1e-14) << "chain " << chain;
    EXPECT_LT(e_d, kappa * u) << "chain " << chain;
  }
}

TEST(SqrtEliminator, InformationLeftIsTheSchurComplement) {
  const Problem p = make_problem(9, 3);
  const MatrixL J = whole_jacobian(p);
  const MatrixL H = J.transpose() * J;
  int interior = 0;
  for (int v = 0; v < 8; ++v) interior += p.dims[static_cast<std::size_t>(v)];
  const Eigen::Index rest = H.rows() - interior;
  const MatrixL schur =
      H.bottomRightCorner(rest, rest) -
      H.bottomLeftCorner(rest, interior) *
          H.topLeftCorner(interior, interior).ldlt().solve(H.topRightCorner(interior, rest));
  SqrtEliminator<double> e(p.dims);
  for (const Rows& f : p.factors) ASSERT_TRUE(e.add(f.vars, f.rows));
  for (int v = 0; v < 8; ++v) ASSERT_TRUE(e.eliminate_next("v"));
  EXPECT_EQ(e.eliminated(), 8);
  // The remaining variables asked in another order than they were numbered.
  const std::vector<int> order = {11, 8, 10, 9};
  auto info = e.information_on(order);
  ASSERT_TRUE(info) << info.status().to_string();
  std::vector<int> cols;
  std::vector<int> offset(p.dims.size() + 1, 0);
  for (std::size_t v = 0; v < p.dims.size(); ++v) offset[v + 1] = offset[v] + p.dims[v];
  for (int v : order) {
    for (int c = 0; c < p.dims[static_cast<std::size_t>(v)]; ++c)
      cols.push_back(offset[static_cast<std::size_t>(v)] - interior + c);
  }
  const Eigen::MatrixXd expected = schur(cols, cols).cast<double>();
  EXPECT_TRUE(info->isApprox(info->transpose(), 0.0));
  EXPECT_LT((*info - expected).norm() / expected.norm(), 1e-9);
}

TEST(SqrtEliminator, BadBlocksAndUndeterminedVariablesAreErrorsThatChangeNothing) {
  SqrtEliminator<double> e({3, 2, 3});
  EXPECT_FALSE(e.add({0, 0}, Eigen::MatrixXd::Ones(3, 6)));  // repeated
  EXPECT_FALSE(e.add({0, 7}, Eigen::MatrixXd::Ones(3, 6)));  // unknown
  EXPECT_FALSE(e.add({0, 1}, Eigen::MatrixXd::Ones(3, 4)));  // wrong width
  Eigen::MatrixXd nan = Eigen::MatrixXd::Ones(3, 5);
  nan(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(e.add({0, 1}, nan));
  // Variable 0 seen by two rows only: undetermined (3 columns).
  Eigen::MatrixXd rows = Eigen::MatrixXd::Random(2, 5);
  ASSERT_TRUE(e.add({0, 1}, rows));
  ASSERT_TRUE(e.add({1, 2}, Eigen::MatrixXd::Random(5, 5)));
  const Status s = e.eliminate_next("x1:7");
  ASSERT_FALSE(s);
  EXPECT_NE(s.message().find("x1:7"), std::string::npos) << s.message();
  EXPECT_EQ(e.eliminated(), 0);
  // Nothing was lost: with a third row it is determined.
  ASSERT_TRUE(e.add({0}, Eigen::MatrixXd::Random(3, 3)));
  ASSERT_TRUE(e.eliminate_next("x1:7"));
  EXPECT_FALSE(e.add({0}, Eigen::MatrixXd::Ones(3, 3)));  // already eliminated
  EXPECT_FALSE(e.information_on({2}));                    // variable 1 is left too
  auto info = e.information_on({1, 2});
  ASSERT_TRUE(info);
  EXPECT_EQ(info->rows(), 5);
}

}  // namespace
}  // namespace cobsp::graph
