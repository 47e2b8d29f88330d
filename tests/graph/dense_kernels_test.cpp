// Every table of dense kernels (the baseline, on a CPU with AVX2 + FMA the
// dispatched module, and OpenBLAS) against the same algebra in long double, on
// matrices with column scales over six decades; not positive definite
// inputs are reported, not factored.
#include "graph/dense_kernels.hpp"

#include <dlfcn.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "graph/sparse_cholesky.hpp"
#include "imu/preintegrated_imu.hpp"

namespace cobsp::graph {
namespace {

using MatrixL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

// The library that defines a BLAS symbol for the process (what CHOLMOD was
// bound to), its real path.
std::string global_blas_of(const char* symbol) {
  void* fn = dlsym(RTLD_DEFAULT, symbol);
  Dl_info info{};
  if (fn == nullptr || dladdr(fn, &info) == 0 || info.dli_fname == nullptr) return "";
  std::error_code ec;
  const auto path = std::filesystem::canonical(info.dli_fname, ec);
  return ec ? std::string(info.dli_fname) : path.string();
}

// A symmetric positive definite matrix with scales over six decades.
Eigen::MatrixXd spd(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd J(n + 5, n);
  for (int i = 0; i < J.rows(); ++i) {
    for (int j = 0; j < n; ++j) J(i, j) = normal(rng);
  }
  Eigen::VectorXd scale(n);
  for (int j = 0; j < n; ++j) scale(j) = std::pow(10.0, 6.0 * j / n - 3.0);
  J = J * scale.asDiagonal();
  return J.transpose() * J;
}

MatrixL inverse_l(const MatrixL& A) { return A.llt().solve(MatrixL::Identity(A.rows(), A.cols())); }

double relative(const Eigen::MatrixXd& a, const MatrixL& b) {
  return static_cast<double>((a.cast<long double>() - b).norm() / b.norm());
}
// The same, Jacobi-scaled by b's diagonal (each entry against its own
// row's and column's scale: the scales span twelve decades here).
double scaled_relative(const Eigen::MatrixXd& a, const MatrixL& b) {
  const Eigen::Matrix<long double, Eigen::Dynamic, 1> s =
      b.diagonal().cwiseAbs().cwiseSqrt().cwiseInverse();
  return relative((s.asDiagonal() * a.cast<long double>() * s.asDiagonal()).cast<double>(),
                  s.asDiagonal() * b * s.asDiagonal());
}

// What the loader checks, asked here on its own.
bool cpu_has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
bool cpu_has_avx512() {
  return cpu_has_avx2() && __builtin_cpu_supports("avx512f") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
}

// Each module loads exactly where the CPU has its instructions; the widest
// that loads is the default (unless COBSP_DENSE_KERNELS says otherwise),
// and the planner says which it runs.
TEST(DenseKernels, EachModuleLoadsWhereTheCpuHasItsInstructions) {
  std::string why_avx2, why_avx512;
  const CobspDenseKernels* avx2 = avx2_dense_kernels(&why_avx2);
  const CobspDenseKernels* avx512 = avx512_dense_kernels(&why_avx512);
  if (cpu_has_avx2()) {
    ASSERT_NE(avx2, nullptr) << why_avx2;
    EXPECT_STREQ(avx2->name, "avx2-fma");
  } else {
    EXPECT_EQ(avx2, nullptr);
    EXPECT_FALSE(why_avx2.empty());
  }
  if (cpu_has_avx512()) {
    ASSERT_NE(avx512, nullptr) << why_avx512;
    EXPECT_STREQ(avx512->name, "avx512");
  } else {
    EXPECT_EQ(avx512, nullptr);
    EXPECT_NE(why_avx512.find("this CPU has no "), std::string::npos) << why_avx512;
  }
  const char* forced = std::getenv("COBSP_DENSE_KERNELS");
  const std::string force = forced != nullptr ? forced : "";
  const CobspDenseKernels* widest = avx512 != nullptr ? avx512 : avx2;
  const CobspDenseKernels* expected = force == "baseline"                  ? nullptr
                                      : force == "avx2" && avx2 != nullptr ? avx2
                                                                           : widest;
  if (force == "openblas") GTEST_SKIP() << "COBSP_DENSE_KERNELS=openblas";
  if (expected != nullptr) {
    EXPECT_EQ(&dense_kernels(), expected);
    EXPECT_EQ(dense_kernels_description(), expected->name);
  } else {
    EXPECT_EQ(&dense_kernels(), &baseline_dense_kernels());
    EXPECT_EQ(dense_kernels_description(), force == "baseline"
                                               ? "baseline: COBSP_DENSE_KERNELS=baseline"
                                               : "baseline: " + why_avx2);
  }
  // Chosen for the process: said so, then back to the default.
  const CobspDenseKernels& before = dense_kernels();
  set_dense_kernels(baseline_dense_kernels());
  if (widest != nullptr && force != "baseline") {
    EXPECT_EQ(dense_kernels_description(), "baseline: chosen by set_dense_kernels");
  }
  set_dense_kernels(before);
}

// A module built for another table layout is refused with the reason (an
// old module beside a newer program crashed it before the entry point was
// versioned), and one for another instruction set; a missing file too;
// the real ones load by path.
TEST(DenseKernels, AModuleOfAnotherTableIsNotLoaded) {
  for (const std::string isa : {"avx2", "avx512"}) {
    SCOPED_TRACE(isa);
    std::string why;
    EXPECT_EQ(load_kernel_module(COBSP_TEST_STALE_MODULE, isa, &why), nullptr);
    EXPECT_NE(why.find("has no cobsp_dense_kernels_" + isa + "_v5"), std::string::npos) << why;
    EXPECT_NE(why.find(COBSP_TEST_STALE_MODULE), std::string::npos) << why;
    why.clear();
    EXPECT_EQ(load_kernel_module("/nonexistent/libcobsp_dense_" + isa + ".so", isa, &why), nullptr);
    EXPECT_FALSE(why.empty());
  }
  std::string why;
  EXPECT_EQ(load_kernel_module(COBSP_TEST_AVX2_MODULE, "avx512", &why), nullptr)
      << "the AVX2 module is not taken for the AVX-512 one";
  EXPECT_NE(why.find("has no cobsp_dense_kernels_avx512_v5"), std::string::npos) << why;
  if (cpu_has_avx2()) {
    const CobspDenseKernels* real = load_kernel_module(COBSP_TEST_AVX2_MODULE, "avx2", &why);
    ASSERT_NE(real, nullptr) << why;
    EXPECT_STREQ(real->name, "avx2-fma");
  }
  if (cpu_has_avx512()) {
    const CobspDenseKernels* real = load_kernel_module(COBSP_TEST_AVX512_MODULE, "avx512", &why);
    ASSERT_NE(real, nullptr) << why;
    EXPECT_STREQ(real->name, "avx512");
  }
}

// A keyframe's IMU samples (a turning, accelerating flight; a calibration
// far from zero) pre-integrated by each table against
// PreintegratedImu::integrate on each: the baseline's bit for bit (the same
// code), the others to rounding (FMA; the covariance by vectors down its
// columns): the delta, its bias Jacobian and the combined covariance within
// 1e-12 of their norms, the covariance symmetric to rounding (the gyro
// noise's (qg C) C^T is not exactly).
TEST(DenseKernels, EveryTablePreintegratesAsPreintegratedImu) {
  imu::ImuNoise noise;
  noise.accel_cov = 4e-4;
  noise.gyro_cov = 3e-6;
  noise.integration_cov = 1e-8;
  noise.accel_bias_rw_cov = 1e-7;
  noise.gyro_drift_rw_cov = 1e-9;
  const geometry::ImuCalibration bias_hat{Eigen::Vector3d(1e-3, -2e-3, 5e-4),
                                          Eigen::Vector3d(0.02, -0.01, 0.03)};
  std::vector<Eigen::Matrix<double, 7, 1>> samples(40);
  imu::PreintegratedImu reference(noise, bias_hat, imu::PreintegratedImu::Covariance::kCombined);
  for (int k = 0; k < 40; ++k) {
    auto& s = samples[static_cast<std::size_t>(k)];
    s << 0.8 * std::sin(0.3 * k), 0.5 * std::cos(0.2 * k), 9.81 + 0.3 * std::sin(0.5 * k),
        0.4 * std::sin(0.1 * k), -0.3, 0.6 * std::cos(0.15 * k), 0.005 + 1e-4 * (k % 3);
    ASSERT_TRUE(reference.integrate(s.head<3>(), s.segment<3>(3), s(6)));
  }
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    SCOPED_TRACE(k->name);
    const imu::PreintegratedImu made = preintegrated(*k, noise, bias_hat, samples);
    ASSERT_TRUE(made.has_combined_covariance());
    const imu::Vector9& delta = made.delta();
    const imu::Matrix9x6& H = made.bias_jacobian();
    const imu::Matrix15& P = made.combined_covariance();
    EXPECT_EQ(made.delta_t(), reference.delta_t());
    EXPECT_LT((P - P.transpose()).norm(), 1e-15 * P.norm());
    if (k == &baseline_dense_kernels()) {
      EXPECT_TRUE(delta == reference.delta());
      EXPECT_TRUE(H == reference.bias_jacobian());
      EXPECT_TRUE(P == reference.combined_covariance());
      continue;
    }
    EXPECT_LT((delta - reference.delta()).norm(), 1e-12 * reference.delta().norm());
    EXPECT_LT((H - reference.bias_jacobian()).norm(), 1e-12 * reference.bias_jacobian().norm());
    EXPECT_LT((P - reference.combined_covariance()).norm(),
              1e-12 * reference.combined_covariance().norm());
  }
}

// A solve by CHOLMOD (graph::SparseCholesky) of a small SPD system.
Eigen::VectorXd cholmod_solve() {
  const Eigen::MatrixXd A = spd(12, 4);
  const Eigen::MatrixXd upper_dense = A.triangularView<Eigen::Upper>();
  SparseMatrix upper = upper_dense.sparseView();
  upper.makeCompressed();
  SparseCholesky chol;
  EXPECT_TRUE(chol.factorize(upper).is_ok());
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(12, -1.0, 1.0);
  return chol.solve(b);
}

// deploy/install-deps.sh installs OpenBLAS and keeps the system's BLAS the
// reference one; loading the table changes neither, nor what CHOLMOD
// computes (to the bit).
TEST(DenseKernels, OpenBlasLoadsWithoutChangingCholmodsBlas) {
  const Eigen::VectorXd solved_before = cholmod_solve();
  const std::string before = global_blas_of("dgemm_");
  ASSERT_FALSE(before.empty()) << "no BLAS in the process (CHOLMOD links one)";
  std::string why;
  const CobspDenseKernels* openblas = openblas_dense_kernels(&why);
  ASSERT_NE(openblas, nullptr) << why;
  EXPECT_EQ(std::string(openblas->name).rfind("openblas", 0), 0u) << openblas->name;
  EXPECT_EQ(global_blas_of("dgemm_"), before);
  EXPECT_EQ(cholmod_solve(), solved_before);
  EXPECT_EQ(global_blas_of("dpotrf_").find("openblas"), std::string::npos)
      << global_blas_of("dpotrf_");
  EXPECT_EQ(before.find("openblas"), std::string::npos)
      << "CHOLMOD runs on " << before << ": the libblas.so.3 alternative is not the reference";
  std::printf("CHOLMOD's BLAS: %s; the planner's third table: %s\n", before.c_str(),
              openblas->name);
}

TEST(DenseKernels, EveryTableEqualsTheExtendedPrecisionAlgebra) {
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    SCOPED_TRACE(k->name);
    const int n = 120, m = 30;
    const Eigen::MatrixXd H = spd(n, 1);
    const Eigen::MatrixXd Gt = Eigen::MatrixXd::Random(n, m);
    Eigen::MatrixXd cov(m, m);
    double condition = 0;
    // In place, in a block with ld > n and only its lower triangle set:
    // the strict upper triangle is neither read nor written.
    Eigen::MatrixXd in_place = Eigen::MatrixXd::Constant(n + 5, n, -7.0);
    in_place.topRows(n).triangularView<Eigen::Lower>() = H;
    const Eigen::MatrixXd untouched = in_place;
    ASSERT_EQ(k->projected_inverse(n, in_place.data(), n + 5, m, Gt.data(), cov.data(), &condition),
              1);
    EXPECT_TRUE(
        (in_place.topRows(n).triangularView<Eigen::StrictlyUpper>().toDenseMatrix().array() ==
         untouched.topRows(n).triangularView<Eigen::StrictlyUpper>().toDenseMatrix().array())
            .all());
    EXPECT_TRUE((in_place.bottomRows(5).array() == -7.0).all()) << "writes only its block";
    const MatrixL expected = Gt.cast<long double>().transpose() * inverse_l(H.cast<long double>()) *
                             Gt.cast<long double>();
    const double e_cov = scaled_relative(cov, expected);
    std::printf("%s: projected inverse within %.1e (Jacobi-scaled; condition %.1e)\n", k->name,
                e_cov, condition);
    EXPECT_LT(e_cov, 10 * condition * std::numeric_limits<double>::epsilon() / 2);
    EXPECT_GT(condition, 1.0);

    // The information on [A, B] from a covariance: its inverse.
    const int na = 70, nb = 50;
    // Inputs rounded from long double (their own error is then u).
    const Eigen::MatrixXd P = inverse_l(spd(na + nb, 2).cast<long double>()).cast<double>();
    const Eigen::MatrixXd info_a =
        inverse_l(P.topLeftCorner(na, na).cast<long double>()).cast<double>();
    const Eigen::MatrixXd cov_ab = P.topRightCorner(na, nb), cov_bb = P.bottomRightCorner(nb, nb);
    Eigen::MatrixXd X(na, nb);
    k->multiply(na, na, nb, info_a.data(), cov_ab.data(), X.data());
    EXPECT_LT(relative(X, info_a.cast<long double>() * cov_ab.cast<long double>()), 1e-12);
    Eigen::MatrixXd out = Eigen::MatrixXd::Constant(na + nb + 3, na + nb, -1.0);  // ld > rows
    ASSERT_EQ(k->prior_block_inverse(na, nb, info_a.data(), X.data(), cov_ab.data(), cov_bb.data(),
                                     out.data(), static_cast<int>(out.rows())),
              1);
    const double e = scaled_relative(out.topRows(na + nb), inverse_l(P.cast<long double>()));
    std::printf("%s: information from the covariance blocks within %.1e (Jacobi-scaled)\n", k->name,
                e);
    EXPECT_LT(e, 1e-10);
    EXPECT_TRUE((out.bottomRows(3).array() == -1.0).all()) << "writes only its block";
  }
}

// The Schur complement in place, scaled and not, against long double: the
// eliminated block's factor, the solved rows and the complement; nothing
// outside the lower triangle of its block written.
TEST(DenseKernels, EveryTableEliminatesLeadingVariablesByTheSchurComplement) {
  const int n = 90, d = 35, k = n - d, ld = n + 4;
  const Eigen::MatrixXd M = spd(n, 6);
  const MatrixL Ml = M.cast<long double>();
  const MatrixL A = Ml.topLeftCorner(d, d), B = Ml.bottomLeftCorner(k, d);
  const MatrixL complement = Ml.bottomRightCorner(k, k) - B * inverse_l(A) * B.transpose();
  for (const CobspDenseKernels* kt : available_dense_kernels()) {
    for (int scaled : {0, 1}) {
      SCOPED_TRACE(std::string(kt->name) + (scaled ? ", scaled" : ", unscaled"));
      Eigen::MatrixXd in_place = Eigen::MatrixXd::Constant(ld, n, -7.0);
      in_place.topRows(n).triangularView<Eigen::Lower>() = M;
      const Eigen::MatrixXd untouched = in_place;
      double condition = 0;
      ASSERT_EQ(kt->schur_complement(n, d, in_place.data(), ld, scaled, &condition), 1);
      EXPECT_TRUE(
          (in_place.topRows(n).triangularView<Eigen::StrictlyUpper>().toDenseMatrix().array() ==
           untouched.topRows(n).triangularView<Eigen::StrictlyUpper>().toDenseMatrix().array())
              .all());
      EXPECT_TRUE((in_place.bottomRows(4).array() == -7.0).all()) << "writes only its block";
      Eigen::MatrixXd C = in_place.block(d, d, k, k);
      C.triangularView<Eigen::StrictlyUpper>() = C.transpose();
      const double e = scaled_relative(C, complement);
      Eigen::VectorXd s = Eigen::VectorXd::Ones(d);
      if (scaled) s = M.diagonal().head(d).cwiseSqrt().cwiseInverse();
      const MatrixL sl = s.cast<long double>();
      const MatrixL L = in_place.topLeftCorner(d, d)
                            .triangularView<Eigen::Lower>()
                            .toDenseMatrix()
                            .cast<long double>();
      const MatrixL sAs = sl.asDiagonal() * A * sl.asDiagonal();
      const MatrixL W = in_place.block(d, 0, k, d).cast<long double>();
      const double e_factor = static_cast<double>((L * L.transpose() - sAs).norm() / sAs.norm());
      const double e_rows = static_cast<double>((W * L.transpose() - B * sl.asDiagonal()).norm() /
                                                (B * sl.asDiagonal()).norm());
      std::printf(
          "%s%s: Schur complement within %.1e (Jacobi-scaled), factor %.1e, rows %.1e, "
          "condition %.1e\n",
          kt->name, scaled ? " scaled" : "", e, e_factor, e_rows, condition);
      EXPECT_LT(e, 10 * condition * std::numeric_limits<double>::epsilon() / 2);
      EXPECT_LT(e_factor, 1e-14);
      EXPECT_LT(e_rows, 1e-14);
      EXPECT_GE(condition, 1.0);
    }
    SCOPED_TRACE(kt->name);
    Eigen::MatrixXd nothing = M;  // d = 0: nothing eliminated, nothing changed
    double condition = 0;
    ASSERT_EQ(kt->schur_complement(n, 0, nothing.data(), n, 1, &condition), 1);
    EXPECT_EQ(nothing, M);
    EXPECT_EQ(condition, 1.0);
    Eigen::MatrixXd all = M;  // d = n: the factor alone, without a condition asked
    ASSERT_EQ(kt->schur_complement(n, n, all.data(), n, 0, nullptr), 1);
    const Eigen::MatrixXd L = all.triangularView<Eigen::Lower>();
    EXPECT_LT((L * L.transpose() - M).norm() / M.norm(), 1e-14);
  }
}

// The inverse of a covariance (scales over six decades; an information
// matrix of a condensed belief), against long double, from a block with
// ld > n whose strict upper triangle is garbage.
TEST(DenseKernels, EveryTableInvertsAPositiveDefiniteMatrixJacobiScaled) {
  for (const int n : {1, 47, 130}) {
    const Eigen::MatrixXd P = inverse_l(spd(n, 7).cast<long double>()).cast<double>();
    const MatrixL expected = inverse_l(P.cast<long double>());
    // The bound: 10 kappa u, kappa the condition of the correlation matrix
    // (what the kernel factors).
    const Eigen::VectorXd s = P.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::VectorXd eig =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(s.asDiagonal() * P * s.asDiagonal())
            .eigenvalues();
    const double bound =
        10 * eig.maxCoeff() / eig.minCoeff() * std::numeric_limits<double>::epsilon() / 2;
    Eigen::MatrixXd lower = Eigen::MatrixXd::Constant(n + 3, n, std::nan(""));
    lower.topRows(n).triangularView<Eigen::Lower>() = P;
    for (const CobspDenseKernels* k : available_dense_kernels()) {
      SCOPED_TRACE(std::string(k->name) + ", n " + std::to_string(n));
      Eigen::MatrixXd inverse(n, n);
      ASSERT_EQ(k->spd_inverse(n, lower.data(), n + 3, inverse.data()), 1);
      const double e = scaled_relative(inverse, expected);
      std::printf("%s: inverse of %d x %d within %.1e (Jacobi-scaled; bound %.1e)\n", k->name, n, n,
                  e, bound);
      EXPECT_LT(e, bound);
      EXPECT_EQ(inverse, inverse.transpose());
    }
  }
}

// Shapes below and above the size where a panel of reflectors is applied
// at once (graph/householder.hpp), and where the AVX2 table pads its
// fronts (rows not a multiple of four; a group of four reflectors cut
// short; a front of more rows than it pads), each with a partial reduction.
TEST(DenseKernels, EveryTableTriangularisesToTheSameInformation) {
  struct Shape {
    int rows, cols, pivots;
  };
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    for (const Shape shape : {Shape{40, 25, 7}, Shape{130, 100, 37}, Shape{70, 60, 60},
                              Shape{30, 45, 15}, Shape{13, 9, 9}, Shape{300, 40, 22}}) {
      SCOPED_TRACE(std::string(k->name) + ", " + std::to_string(shape.rows) + " x " +
                   std::to_string(shape.cols));
      const int rows = shape.rows, cols = shape.cols;
      Eigen::MatrixXd M = Eigen::MatrixXd::Random(rows + 2, cols);  // ld = rows + 2
      for (int j = 0; j < cols; ++j) M.col(j) *= std::pow(10.0, 6.0 * j / cols - 3.0);
      const MatrixL information =
          M.topRows(rows).cast<long double>().transpose() * M.topRows(rows).cast<long double>();
      const Eigen::MatrixXd below = M.bottomRows(2);
      Eigen::MatrixXd partial = M;
      k->triangularise(rows, cols, cols, M.data(), static_cast<int>(M.rows()));
      const Eigen::MatrixXd R = M.topRows(rows);
      const int n = std::min(rows, cols);  // wide fronts too (30 x 45)
      EXPECT_TRUE(R.bottomRows(rows - n).isZero(0.0));
      EXPECT_TRUE(
          R.topLeftCorner(n, n).triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0));
      EXPECT_LT(scaled_relative(R.transpose() * R, information), 1e-13);
      EXPECT_EQ(M.bottomRows(2), below) << "writes only its block";
      // The first columns only: zeros below their diagonal, the rest of the
      // rows left dense, the same information; R's first rows the same.
      const int pivots = std::min(shape.pivots, cols - 5);
      k->triangularise(rows, cols, pivots, partial.data(), static_cast<int>(partial.rows()));
      const Eigen::MatrixXd P = partial.topRows(rows);
      EXPECT_TRUE(
          P.leftCols(pivots).triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0));
      EXPECT_FALSE(P.bottomRightCorner(rows - pivots, cols - pivots).isZero(1e-3));
      EXPECT_LT(scaled_relative(P.transpose() * P, information), 1e-13);
      EXPECT_LT((P.topRows(pivots) - R.topRows(pivots)).norm() / R.topRows(pivots).norm(), 1e-13);
      EXPECT_EQ(partial.bottomRows(2), below) << "writes only its block";
    }
  }
}

// A column with next to nothing below its diagonal (its squares' sum
// below the smallest normal double): Eigen's makeHouseholder gives it no
// reflector (tau 0) and the rows below are set to zero. Every table's R is
// the baseline's up to its rows' signs (LAPACK reflects such a column).
TEST(DenseKernels, EveryTableLeavesAColumnWithNothingBelowItsDiagonal) {
  const int rows = 30, cols = 20;
  Eigen::MatrixXd M = Eigen::MatrixXd::Random(rows, cols);
  M.col(0).tail(rows - 1).setConstant(1e-170);
  const auto signed_rows = [](Eigen::MatrixXd R) {
    for (Eigen::Index i = 0; i < R.cols(); ++i) R.row(i) *= R(i, i) < 0 ? -1.0 : 1.0;
    return R;
  };
  Eigen::MatrixXd expected = M;
  baseline_dense_kernels().triangularise(rows, cols, cols, expected.data(), rows);
  EXPECT_EQ(expected(0, 0), M(0, 0)) << "no reflector";
  expected = signed_rows(expected);
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    SCOPED_TRACE(k->name);
    Eigen::MatrixXd R = M;
    k->triangularise(rows, cols, cols, R.data(), rows);
    EXPECT_TRUE(R.triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0));
    EXPECT_LT((signed_rows(R) - expected).norm() / expected.norm(), 1e-14);
  }
}

// Fronts with nothing to reduce (one row, no rows, no pivots) are left as
// they are, and nothing around them is written.
TEST(DenseKernels, EveryTableLeavesFrontsWithNothingToReduce) {
  struct Shape {
    int rows, cols, pivots;
  };
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    for (const Shape shape : {Shape{1, 7, 7}, Shape{0, 5, 5}, Shape{12, 9, 0}}) {
      SCOPED_TRACE(std::string(k->name) + ", " + std::to_string(shape.rows) + " x " +
                   std::to_string(shape.cols) + ", " + std::to_string(shape.pivots) + " pivots");
      // The front inside a larger buffer: a row above and below, by ld.
      const int ld = shape.rows + 2;
      const Eigen::MatrixXd before = Eigen::MatrixXd::Random(ld, shape.cols + 1);
      Eigen::MatrixXd M = before;
      k->triangularise(shape.rows, shape.cols, shape.pivots, M.data() + 1, ld);
      EXPECT_EQ(M, before);
    }
  }
}

// The Gram matrix a square-root summary's information comes from: its
// lower triangle, the strict upper left zero, M read through its leading
// dimension only.
TEST(DenseKernels, EveryTableFormsTheGramMatrix) {
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    SCOPED_TRACE(k->name);
    const int rows = 90, cols = 70;
    Eigen::MatrixXd M = Eigen::MatrixXd::Random(rows + 3, cols);  // ld = rows + 3
    for (int j = 0; j < cols; ++j) M.col(j) *= std::pow(10.0, 6.0 * j / cols - 3.0);
    M.bottomRows(3).setConstant(std::numeric_limits<double>::quiet_NaN());  // never read
    Eigen::MatrixXd G = Eigen::MatrixXd::Constant(cols, cols, -1.0);
    k->gram(rows, cols, M.data(), static_cast<int>(M.rows()), G.data());
    const MatrixL expected =
        M.topRows(rows).cast<long double>().transpose() * M.topRows(rows).cast<long double>();
    EXPECT_TRUE(G.triangularView<Eigen::StrictlyUpper>().toDenseMatrix().isZero(0.0));
    const Eigen::MatrixXd full = G.selfadjointView<Eigen::Lower>();
    EXPECT_LT(scaled_relative(full, expected), 1e-14);
  }
}

// The same inputs at other addresses (8-byte steps: every offset modulo a
// 32- or 64-byte vector) give the same bits, in every kernel: a vectorised sum peeled to an
// aligned start would add in another order where the data lie otherwise,
// and the planner's buffers lie where each thread's heap puts them.
TEST(DenseKernels, EveryTablesResultsDoNotDependOnWhereTheDataLie) {
  // A copy of `m` (rows x cols, leading dimension ld) `shift` doubles into a
  // buffer, and the pointer to it.
  struct Placed {
    std::vector<double> buffer;
    double* data;
  };
  const auto place = [](const Eigen::MatrixXd& m, int shift) {
    Placed p{std::vector<double>(static_cast<std::size_t>(m.size() + 16), 0.0), nullptr};
    p.data = p.buffer.data() + shift;
    std::copy(m.data(), m.data() + m.size(), p.data);
    return p;
  };
  const auto bits = [](const double* data, Eigen::Index size) {
    return std::vector<double>(data, data + size);
  };
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    SCOPED_TRACE(k->name);
    const int n = 77, m = 15, rows = 39, cols = 30;
    const Eigen::MatrixXd H = spd(n, 4), Gt = Eigen::MatrixXd::Random(n, m);
    Eigen::MatrixXd M = Eigen::MatrixXd::Random(rows, cols);
    for (int j = 0; j < cols; ++j) M.col(j) *= std::pow(10.0, 6.0 * j / cols - 3.0);
    const int na = 40, nb = 30;
    const Eigen::MatrixXd P = inverse_l(spd(na + nb, 5).cast<long double>()).cast<double>();
    const Eigen::MatrixXd info_a =
        inverse_l(P.topLeftCorner(na, na).cast<long double>()).cast<double>();
    const Eigen::MatrixXd cov_ab = P.topRightCorner(na, nb), cov_bb = P.bottomRightCorner(nb, nb);
    const Eigen::MatrixXd X = info_a * cov_ab;
    std::vector<double> first_cov, first_R, first_partial, first_gram, first_product, first_info,
        first_schur, first_inverse;
    for (int shift = 0; shift < 8; ++shift) {
      SCOPED_TRACE("shifted by " + std::to_string(shift) + " doubles");
      Placed h_copy = place(H, shift);  // h is factored in place below
      Placed h = place(H, shift), g = place(Gt, shift),
             c = place(Eigen::MatrixXd::Zero(m, m), shift);
      double condition = 0;
      ASSERT_EQ(k->projected_inverse(n, h.data, n, m, g.data, c.data, &condition), 1);
      Placed r = place(M, shift), partial = place(M, shift);
      k->triangularise(rows, cols, cols, r.data, rows);
      k->triangularise(rows, cols, 15, partial.data, rows);
      Placed gram = place(Eigen::MatrixXd::Zero(cols, cols), shift), in = place(M, shift);
      k->gram(rows, cols, in.data, rows, gram.data);
      Placed product = place(Eigen::MatrixXd::Zero(n, m), shift), a = place(H, shift);
      k->multiply(n, n, m, a.data, g.data, product.data);
      Placed ia = place(info_a, shift), x = place(X, shift), ab = place(cov_ab, shift),
             bb = place(cov_bb, shift),
             info = place(Eigen::MatrixXd::Zero(na + nb, na + nb), shift);
      ASSERT_EQ(
          k->prior_block_inverse(na, nb, ia.data, x.data, ab.data, bb.data, info.data, na + nb), 1);
      Placed schur = place(H, shift);
      ASSERT_EQ(k->schur_complement(n, 30, schur.data, n, 1, &condition), 1);
      Placed inv = place(Eigen::MatrixXd::Zero(n, n), shift);
      ASSERT_EQ(k->spd_inverse(n, h_copy.data, n, inv.data), 1);
      const auto same = [&](std::vector<double>& first, const std::vector<double>& now,
                            const char* what) {
        if (shift == 0) {
          first = now;
        } else {
          EXPECT_EQ(now, first) << what;
        }
      };
      same(first_cov, bits(c.data, m * m), "projected inverse");
      same(first_R, bits(r.data, rows * cols), "triangularised");
      same(first_partial, bits(partial.data, rows * cols), "partly triangularised");
      same(first_gram, bits(gram.data, cols * cols), "Gram matrix");
      same(first_product, bits(product.data, n * m), "product");
      same(first_info, bits(info.data, (na + nb) * (na + nb)),
           "information from covariance blocks");
      same(first_schur, bits(schur.data, n * n), "Schur complement");
      same(first_inverse, bits(inv.data, n * n), "inverse");
    }
  }
}

TEST(DenseKernels, NotPositiveDefiniteIsReported) {
  for (const CobspDenseKernels* k : available_dense_kernels()) {
    SCOPED_TRACE(k->name);
    Eigen::MatrixXd H = spd(10, 3);
    H(4, 4) = -1.0;
    const Eigen::MatrixXd Gt = Eigen::MatrixXd::Random(10, 2);
    Eigen::MatrixXd cov(2, 2);
    double condition = 0;
    EXPECT_EQ(k->projected_inverse(10, H.data(), 10, 2, Gt.data(), cov.data(), &condition), 0);
    const Eigen::MatrixXd info_a = Eigen::MatrixXd::Identity(3, 3);
    const Eigen::MatrixXd cov_ab = Eigen::MatrixXd::Constant(3, 2, 1.0);
    const Eigen::MatrixXd cov_bb = Eigen::MatrixXd::Identity(2, 2);  // S = I - 3 J: indefinite
    Eigen::MatrixXd out(5, 5);
    EXPECT_EQ(k->prior_block_inverse(3, 2, info_a.data(), cov_ab.data(), cov_ab.data(),
                                     cov_bb.data(), out.data(), 5),
              0);
    Eigen::MatrixXd M = spd(10, 3);
    M(2, 2) = -1.0;
    EXPECT_EQ(k->schur_complement(10, 4, M.data(), 10, 1, &condition), 0);
    M(2, 2) = 0.0;  // singular, unscaled
    EXPECT_EQ(k->schur_complement(10, 4, M.data(), 10, 0, nullptr), 0);
    Eigen::MatrixXd inverse(10, 10);
    EXPECT_EQ(k->spd_inverse(10, M.data(), 10, inverse.data()), 0) << "a zero variance";
    Eigen::MatrixXd indefinite = spd(10, 3);
    indefinite(0, 9) = indefinite(9, 0) = 2 * std::sqrt(indefinite(0, 0) * indefinite(9, 9));
    EXPECT_EQ(k->spd_inverse(10, indefinite.data(), 10, inverse.data()), 0);
  }
}

}  // namespace
}  // namespace cobsp::graph
