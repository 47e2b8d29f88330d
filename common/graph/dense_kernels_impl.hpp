// The kernels of dense_kernels.hpp, included once per instruction set
// (dense_kernels.cpp, dense_kernels_avx2.cpp): internal linkage, so each
// translation unit keeps its own code.
#pragma once

#include <Eigen/Cholesky>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "graph/dense_kernels.hpp"
#include "graph/householder.hpp"
#include "graph/jacobi_scaling.hpp"
#include "graph/lower_inverse.hpp"
#include "imu/preintegration_step.hpp"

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

int schur_complement_impl(int n, int d, double* M_data, int ld, int scaled, double* condition) {
  Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> M(M_data, n, n, Eigen::OuterStride<>(ld));
  const int k = n - d;
  if (d == 0) {  // nothing to eliminate (Eigen's rcond of nothing is infinite)
    if (condition != nullptr) *condition = 1.0;
    return 1;
  }
  auto A = M.topLeftCorner(d, d);
  auto B = M.bottomLeftCorner(k, d);
  if (scaled != 0) jacobi_scale_leading(M, d);
  Eigen::Ref<Eigen::MatrixXd> factor(A);
  const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(factor);  // in place: reads the lower triangle
  if (llt.info() != Eigen::Success) return 0;
  llt.matrixU().solveInPlace<Eigen::OnTheRight>(B);
  M.bottomRightCorner(k, k).selfadjointView<Eigen::Lower>().rankUpdate(B, -1.0);
  if (condition != nullptr) *condition = 1.0 / llt.rcond();
  return 1;
}

int spd_inverse_impl(int n, const double* A_data, int ld, double* inverse_data) {
  Map inverse(inverse_data, n, n);
  const Eigen::VectorXd s = jacobi_scaled_copy(n, A_data, ld, inverse_data);
  if (s.size() != n) return 0;
  Eigen::Ref<Eigen::MatrixXd> factor(inverse);
  const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(factor);  // in place: reads the lower triangle
  if (llt.info() != Eigen::Success) return 0;
  Eigen::MatrixXd X = inverse.triangularView<Eigen::Lower>();
  invert_lower(X);
  lower_gram(X, inverse);
  scale_lower(inverse, s, inverse);
  inverse.triangularView<Eigen::StrictlyUpper>() = inverse.transpose();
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

// W doubles: four are one AVX register (two SSE2 ones in the baseline),
// eight one AVX-512 register.
template <int W>
struct Lanes;
template <>
struct Lanes<4> {
  using Vec = double __attribute__((vector_size(32)));
};
template <>
struct Lanes<8> {
  using Vec = double __attribute__((vector_size(64)));
};
template <int W>
using VecOf = typename Lanes<W>::Vec;

// A vector of doubles from or to memory (a plain vector load or store, no
// alignment assumed; by reference: a vector return would change the ABI
// where the baseline table instantiates it).
template <typename Vec>
void load(Vec& v, const double* p) {
  std::memcpy(&v, p, sizeof(Vec));
}
template <typename Vec>
void store(double* p, const Vec& v) {
  std::memcpy(p, &v, sizeof(Vec));
}

// A vector's entries' sum, in one fixed order (a tree over its halves).
inline double sum_of(const VecOf<4>& a) { return (a[0] + a[2]) + (a[1] + a[3]); }
inline double sum_of(const VecOf<8>& a) {
  return ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]));
}

// Q^T y = y - U (T^T (U^T y)) for columns [from, to) of four reflectors
// U (zero ones where a group has fewer: they add exact zeros), T upper
// triangular: the four dot products in one pass, the update in another, two
// columns at a time (each reflector block loaded once for both), the
// accumulators in registers.
template <typename Vec4, typename Column>
void reflect_group(Vec4* const* u, const double (*T)[4], const Column& column, int b0, int blocks,
                   int from, int to) {
  const auto coefficients = [&](const Vec4& a0, const Vec4& a1, const Vec4& a2, const Vec4& a3,
                                double* e) {
    const double d[4] = {sum_of(a0), sum_of(a1), sum_of(a2), sum_of(a3)};
    for (int i = 0; i < 4; ++i) {
      e[i] = 0;
      for (int a = 0; a <= i; ++a) e[i] += T[a][i] * d[a];
    }
  };
  const Vec4 *u0 = u[0], *u1 = u[1], *u2 = u[2], *u3 = u[3];
  int c = from;
  for (; c + 1 < to; c += 2) {
    Vec4* y = column(c);
    Vec4* z = column(c + 1);
    Vec4 a0{}, a1{}, a2{}, a3{}, b0v{}, b1{}, b2{}, b3{};
    for (int b = b0; b < blocks; ++b) {
      const Vec4 yb = y[b], zb = z[b];
      a0 += u0[b] * yb;
      a1 += u1[b] * yb;
      a2 += u2[b] * yb;
      a3 += u3[b] * yb;
      b0v += u0[b] * zb;
      b1 += u1[b] * zb;
      b2 += u2[b] * zb;
      b3 += u3[b] * zb;
    }
    double e[4], f[4];
    coefficients(a0, a1, a2, a3, e);
    coefficients(b0v, b1, b2, b3, f);
    for (int b = b0; b < blocks; ++b) {
      y[b] -= ((e[0] * u0[b] + e[1] * u1[b]) + (e[2] * u2[b] + e[3] * u3[b]));
      z[b] -= ((f[0] * u0[b] + f[1] * u1[b]) + (f[2] * u2[b] + f[3] * u3[b]));
    }
  }
  for (; c < to; ++c) {
    Vec4* y = column(c);
    Vec4 a0{}, a1{}, a2{}, a3{};
    for (int b = b0; b < blocks; ++b) {
      const Vec4 yb = y[b];
      a0 += u0[b] * yb;
      a1 += u1[b] * yb;
      a2 += u2[b] * yb;
      a3 += u3[b] * yb;
    }
    double e[4];
    coefficients(a0, a1, a2, a3, e);
    for (int b = b0; b < blocks; ++b) {
      y[b] -= ((e[0] * u0[b] + e[1] * u1[b]) + (e[2] * u2[b] + e[3] * u3[b]));
    }
  }
}

// householder_triangularise for a front of few rows (the square-root
// elimination's are mostly ~30 x 45), on a copy padded with zero rows to
// whole vectors of W doubles, so that every loop runs over aligned whole
// vectors. The same
// reflectors (Eigen's makeHouseholder convention), formed four at a time
// on their own columns and applied to the columns right of them together
// (Q^T y = y - U T^T U^T y, LAPACK's dlarft / dlarfb with four): a column
// is read twice and written once per four reflectors instead of per one.
template <int W>
void padded_triangularise(int rows, int cols, int pivots, double* M, int ld) {
  using Vec4 = VecOf<W>;  // (named for the four-double case it began as)
  constexpr int kGroup = 4;
  const int blocks = (rows + W - 1) / W;
  const int steps = std::min(rows - 1, std::min(pivots, cols));
  if (steps <= 0) return;  // one row, no rows or no pivots: nothing to reduce
  thread_local std::vector<Vec4> work, reflectors;
  // Grown only (each entry used is written first: below, or per group).
  if (work.size() < static_cast<std::size_t>(cols) * blocks) {
    work.resize(static_cast<std::size_t>(cols) * blocks);
  }
  if (reflectors.size() < static_cast<std::size_t>(kGroup) * blocks) {
    reflectors.resize(static_cast<std::size_t>(kGroup) * blocks);
  }
  const auto column = [&](int c) { return &work[static_cast<std::size_t>(c) * blocks]; };
  for (int c = 0; c < cols; ++c) {
    column(c)[blocks - 1] = Vec4{};  // the padding rows
    std::memcpy(column(c), M + static_cast<std::ptrdiff_t>(c) * ld,
                sizeof(double) * static_cast<std::size_t>(rows));
  }
  const auto dot = [](const Vec4* u, const Vec4* y, int from, int to) {
    Vec4 acc{};
    for (int b = from; b < to; ++b) acc += u[b] * y[b];
    return sum_of(acc);
  };
  for (int k0 = 0; k0 < steps; k0 += kGroup) {
    const int g = std::min(kGroup, steps - k0), b0 = k0 / W;
    double tau[kGroup] = {0, 0, 0, 0};
    Vec4* u[kGroup];
    for (int j = 0; j < kGroup; ++j) {
      u[j] = &reflectors[static_cast<std::size_t>(j) * blocks];
      for (int b = b0; b < blocks; ++b) u[j][b] = Vec4{};
    }
    for (int j = 0; j < g; ++j) {
      const int k = k0 + j, bk = k / W, lane = k % W;
      Vec4* x = column(k);
      // Rows below k (`below`: ones past row k in block bk, zero else).
      Vec4 below{};
      for (int t = lane + 1; t < W; ++t) below[t] = 1.0;
      const double c0 = x[bk][lane];
      Vec4 squares = (below * x[bk]) * (below * x[bk]);
      for (int b = bk + 1; b < blocks; ++b) squares += x[b] * x[b];
      const double tail = sum_of(squares);
      Vec4 at_k{};
      at_k[lane] = 1.0;
      const Vec4 above = 1.0 - below - at_k;             // rows before k in block bk
      if (tail <= std::numeric_limits<double>::min()) {  // tau 0: the identity
        x[bk] *= above + at_k;
        for (int b = bk + 1; b < blocks; ++b) x[b] = Vec4{};
        continue;
      }
      double beta = std::sqrt(c0 * c0 + tail);
      if (c0 >= 0) beta = -beta;
      tau[j] = (beta - c0) / beta;
      const double scale = 1.0 / (c0 - beta);
      u[j][bk] = at_k + below * x[bk] * scale;
      for (int b = bk + 1; b < blocks; ++b) u[j][b] = x[b] * scale;
      x[bk] = above * x[bk] + at_k * beta;
      for (int b = bk + 1; b < blocks; ++b) x[b] = Vec4{};
      // The rest of the group's columns, one reflector at a time.
      for (int c = k + 1; c < k0 + g; ++c) {
        Vec4* y = column(c);
        const double s = tau[j] * dot(u[j], y, bk, blocks);
        for (int b = bk; b < blocks; ++b) y[b] -= s * u[j][b];
      }
    }
    // T upper triangular with H_0 ... H_g-1 = I - U T U^T.
    double T[kGroup][kGroup] = {};
    for (int i = 0; i < g; ++i) {
      T[i][i] = tau[i];
      double w[kGroup];
      for (int a = 0; a < i; ++a) w[a] = dot(u[a], u[i], b0, blocks);
      for (int a = 0; a < i; ++a) {
        double t = 0;
        for (int b = a; b < i; ++b) t += T[a][b] * w[b];
        T[a][i] = -tau[i] * t;
      }
    }
    reflect_group<Vec4>(u, T, column, b0, blocks, k0 + g, cols);
  }
  for (int c = 0; c < cols; ++c) {
    std::memcpy(M + static_cast<std::ptrdiff_t>(c) * ld, column(c),
                sizeof(double) * static_cast<std::size_t>(rows));
  }
}

void triangularise_impl(int rows, int cols, int pivots, double* M, int ld) {
  Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> block(M, rows, cols,
                                                             Eigen::OuterStride<>(ld));
  householder_triangularise(block, pivots);
}

// Fronts of up to kPaddedRows rows padded (the elimination's: ~3300 per
// E5 keyframe-0 decision, 30 x 45 the median, a few over 128), larger ones
// by Eigen's blocks: with four doubles, the padded loops 1.5x faster on the
// small ones, 1.35x on those of 48-128 rows, the same as the blocked form
// at 128-256.
template <int W>
void padded_triangularise_impl(int rows, int cols, int pivots, double* M, int ld) {
  constexpr int kPaddedRows = 256;
  if (rows <= kPaddedRows) {
    padded_triangularise<W>(rows, cols, pivots, M, ld);
  } else {
    triangularise_impl(rows, cols, pivots, M, ld);
  }
}

// The table's IMU parameters (dense_kernels.hpp: preintegrate).
struct PreintegrationInput {
  geometry::ImuCalibration bias_hat;
  imu::ImuNoise noise;
};
inline PreintegrationInput preintegration_input(const double* imu) {
  PreintegrationInput in;
  in.bias_hat =
      geometry::ImuCalibration::from_vector(Eigen::Map<const Eigen::Matrix<double, 6, 1>>(imu));
  in.noise.accel_cov = imu[6];
  in.noise.gyro_cov = imu[7];
  in.noise.integration_cov = imu[8];
  in.noise.accel_bias_rw_cov = imu[9];
  in.noise.gyro_drift_rw_cov = imu[10];
  return in;
}

// The baseline's: PreintegratedImu::integrate's steps, the covariance by
// Eigen's fixed-size blocks (imu/preintegration_step.hpp).
void preintegrate_impl(int n, const double* samples, const double* imu, double* delta_out,
                       double* bias_jacobian, double* covariance, double* delta_t) {
  const PreintegrationInput in = preintegration_input(imu);
  imu::Vector9 delta = imu::Vector9::Zero();
  imu::Matrix9x6 H = imu::Matrix9x6::Zero();
  imu::Matrix15 P = imu::Matrix15::Zero();
  double t = 0;
  for (int k = 0; k < n; ++k) {
    const double* s = samples + static_cast<std::ptrdiff_t>(7) * k;
    const imu::StepJacobians J = imu::advance(in.bias_hat, Eigen::Vector3d(s[0], s[1], s[2]),
                                              Eigen::Vector3d(s[3], s[4], s[5]), s[6], delta, H, t);
    imu::propagate(P, J);
    imu::add_sample_noise(P, in.noise, J, true);
  }
  Eigen::Map<imu::Vector9>{delta_out} = delta;
  Eigen::Map<imu::Matrix9x6>{bias_jacobian} = H;
  Eigen::Map<imu::Matrix15>{covariance} = P;
  *delta_t = t;
}

// The combined covariance held as 15 columns of 16 doubles (a zero row
// below), so that each column is whole vectors of W.
struct PaddedCovariance {
  alignas(64) double column[15][16];
  double& operator()(int i, int j) { return column[j][i]; }
};

// out (9 columns of 16) = X F_delta^T for X (15 columns of 16, X(k) its
// column k): F's delta rows on X's columns (propagate's blocks, on columns
// instead of rows): [X_t T^T + X_d C^T, X_p + dt X_v + h E, X_v + E] with
// E = X_t D^T + X_b V^T, whole vectors down each column.
template <int W, typename Columns>
void times_delta_rows(const Columns& X, const imu::StepJacobians& J, double (*out)[16]) {
  using Vec = VecOf<W>;
  constexpr int B = 16 / W;  // vectors per column
  Vec x, o[B], e[B];
  for (int c = 0; c < 3; ++c) {
    for (int b = 0; b < B; ++b) o[b] = e[b] = Vec{};
    for (int k = 0; k < 3; ++k) {
      for (int b = 0; b < B; ++b) {
        load(x, X(k) + b * W);
        o[b] += J.T(c, k) * x;
        e[b] += J.D(c, k) * x;
        load(x, X(9 + k) + b * W);
        o[b] += J.C(c, k) * x;
        load(x, X(12 + k) + b * W);
        e[b] += J.V(c, k) * x;
      }
    }
    Vec p, v;
    for (int b = 0; b < B; ++b) {
      store(out[c] + b * W, o[b]);
      load(p, X(3 + c) + b * W);
      load(v, X(6 + c) + b * W);
      store(out[3 + c] + b * W, p + J.dt * v + J.h * e[b]);
      store(out[6 + c] + b * W, v + e[b]);
    }
  }
}

// preintegrate on W-double vectors: P <- F P F^T as M = P F^T (its delta
// columns; P symmetric, so column operations), then the delta block F M =
// (M^T F^T)^T from M's delta columns transposed, the calibration rows and
// columns M's (F's calibration rows are [0, I]).
template <int W>
void padded_preintegrate(int n, const double* samples, const double* imu, double* delta_out,
                         double* bias_jacobian, double* covariance, double* delta_t) {
  const PreintegrationInput in = preintegration_input(imu);
  imu::Vector9 delta = imu::Vector9::Zero();
  imu::Matrix9x6 H = imu::Matrix9x6::Zero();
  PaddedCovariance P{};
  alignas(64) double M[9][16];
  alignas(64) double Mt[15][16] = {};  // rows 9-15 stay zero
  alignas(64) double top[9][16];
  double t = 0;
  for (int k = 0; k < n; ++k) {
    const double* s = samples + static_cast<std::ptrdiff_t>(7) * k;
    const imu::StepJacobians J = imu::advance(in.bias_hat, Eigen::Vector3d(s[0], s[1], s[2]),
                                              Eigen::Vector3d(s[3], s[4], s[5]), s[6], delta, H, t);
    times_delta_rows<W>([&](int c) { return P.column[c]; }, J, M);
    for (int j = 0; j < 15; ++j) {
      for (int i = 0; i < 9; ++i) Mt[j][i] = M[i][j];
    }
    times_delta_rows<W>([&](int c) { return Mt[c]; }, J, top);
    for (int j = 0; j < 9; ++j) {
      for (int i = 0; i <= j; ++i) P.column[j][i] = P.column[i][j] = top[j][i];
      for (int i = 9; i < 15; ++i) P.column[j][i] = P.column[i][j] = M[j][i];
    }
    imu::add_sample_noise(P, in.noise, J, true);
  }
  Eigen::Map<imu::Vector9>{delta_out} = delta;
  Eigen::Map<imu::Matrix9x6>{bias_jacobian} = H;
  for (int j = 0; j < 15; ++j) {
    for (int i = 0; i < 15; ++i) covariance[15 * j + i] = P.column[j][i];
  }
  *delta_t = t;
}

// `lanes`: triangularise by padded_triangularise on vectors of that many
// doubles (4 where they are one AVX register, 8 one AVX-512 register), or
// 0 by Eigen's code: with SSE2 (two registers for four, emulated) the
// padded form measured 2.3x slower than Eigen's on the same fronts.
CobspDenseKernels kernel_table(const char* name, int lanes) {
  return CobspDenseKernels{name,
                           &projected_inverse_impl,
                           &prior_block_inverse_impl,
                           &multiply_impl,
                           lanes == 8   ? &padded_triangularise_impl<8>
                           : lanes == 4 ? &padded_triangularise_impl<4>
                                        : &triangularise_impl,
                           &gram_impl,
                           &schur_complement_impl,
                           &spd_inverse_impl,
                           lanes == 8   ? &padded_preintegrate<8>
                           : lanes == 4 ? &padded_preintegrate<4>
                                        : &preintegrate_impl};
}

}  // namespace
}  // namespace cobsp::graph
