// The dense kernels on OpenBLAS, loaded at run time (dlopen, RTLD_LOCAL):
// the same algebra as dense_kernels_impl.hpp, the heavy steps as BLAS /
// LAPACK calls (dpotrf, dpotri, dtrsm, dsyrk, dgemm, dgeqrf, dormqr; dpocon for the
// condition estimate). CHOLMOD keeps the BLAS it was linked with: a library
// loaded locally never rebinds the symbols already resolved in the global
// scope, and with RTLD_DEEPBIND OpenBLAS's own LAPACK calls its own BLAS
// rather than the reference one already loaded. No OpenBLAS header is
// needed: the Fortran interface is declared here (32-bit integers, Debian's
// libopenblas0; the hidden string lengths gfortran's routines take are
// passed).
#include <dlfcn.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "graph/dense_kernels.hpp"
#include "graph/jacobi_scaling.hpp"

namespace cobsp::graph {
namespace {

using Len = std::size_t;  // a Fortran string argument's hidden length

struct OpenBlas {
  void (*dpotrf)(const char*, const int*, double*, const int*, int*, Len) = nullptr;
  void (*dpotri)(const char*, const int*, double*, const int*, int*, Len) = nullptr;
  void (*dpocon)(const char*, const int*, const double*, const int*, const double*, double*,
                 double*, int*, int*, Len) = nullptr;
  void (*dtrsm)(const char*, const char*, const char*, const char*, const int*, const int*,
                const double*, const double*, const int*, double*, const int*, Len, Len, Len,
                Len) = nullptr;
  void (*dsyrk)(const char*, const char*, const int*, const int*, const double*, const double*,
                const int*, const double*, double*, const int*, Len, Len) = nullptr;
  void (*dgemm)(const char*, const char*, const int*, const int*, const int*, const double*,
                const double*, const int*, const double*, const int*, const double*, double*,
                const int*, Len, Len) = nullptr;
  void (*dgeqrf)(const int*, const int*, double*, const int*, double*, double*, const int*,
                 int*) = nullptr;
  void (*dormqr)(const char*, const char*, const int*, const int*, const int*, const double*,
                 const int*, const double*, double*, const int*, double*, const int*, int*, Len,
                 Len) = nullptr;
  const char* (*corename)() = nullptr;
  std::string why;    // empty when loaded
  std::string label;  // "openblas <core>"
};

// Where OpenBLAS may be: the alternatives link Debian keeps, else the
// serial and the pthread builds' own directories.
constexpr const char* kLibraries[] = {
    "libopenblas.so.0", "/usr/lib/x86_64-linux-gnu/openblas-serial/libopenblas.so.0",
    "/usr/lib/x86_64-linux-gnu/openblas-pthread/libopenblas.so.0"};

template <typename F>
bool resolve(void* handle, const char* name, F& fn, std::string& why) {
  fn = reinterpret_cast<F>(dlsym(handle, name));
  if (fn == nullptr) why = std::string("OpenBLAS has no ") + name;
  return fn != nullptr;
}

OpenBlas load_openblas() {
  OpenBlas b;
  // The sanitizers' runtimes refuse RTLD_DEEPBIND: under them OpenBLAS's
  // LAPACK may call the global BLAS (the same results to rounding).
  const bool sanitized = dlsym(RTLD_DEFAULT, "__sanitizer_set_report_path") != nullptr;
  const int flags = RTLD_NOW | RTLD_LOCAL | (sanitized ? 0 : RTLD_DEEPBIND);
  void* handle = nullptr;
  for (const char* path : kLibraries) {
    // Kept loaded for the process (never closed).
    handle = dlopen(path, flags);
    if (handle != nullptr) break;
    b.why += std::string(b.why.empty() ? "" : "; ") + dlerror();
  }
  if (handle == nullptr) return b;
  b.why.clear();
  if (!resolve(handle, "dpotrf_", b.dpotrf, b.why) ||
      !resolve(handle, "dpotri_", b.dpotri, b.why) ||
      !resolve(handle, "dpocon_", b.dpocon, b.why) || !resolve(handle, "dtrsm_", b.dtrsm, b.why) ||
      !resolve(handle, "dsyrk_", b.dsyrk, b.why) || !resolve(handle, "dgemm_", b.dgemm, b.why) ||
      !resolve(handle, "dgeqrf_", b.dgeqrf, b.why) ||
      !resolve(handle, "dormqr_", b.dormqr, b.why)) {
    return b;
  }
  // One thread per call: the planner runs its own threads (a pthread build
  // would otherwise start its pool inside each of them).
  void (*set_threads)(int) = nullptr;
  std::string ignored;
  if (resolve(handle, "openblas_set_num_threads", set_threads, ignored)) set_threads(1);
  resolve(handle, "openblas_get_corename", b.corename, ignored);
  b.label =
      std::string("openblas") + (b.corename != nullptr ? std::string(" ") + b.corename() : "");
  return b;
}

const OpenBlas& blas() {
  static const OpenBlas loaded = load_openblas();
  return loaded;
}

using ConstMap = Eigen::Map<const Eigen::MatrixXd>;
using Map = Eigen::Map<Eigen::MatrixXd>;
using StridedMap = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;

constexpr double kOne = 1.0, kZero = 0.0, kMinusOne = -1.0;

int ld_of(int rows) { return std::max(1, rows); }

void mirror_lower(double* data, int n, int ld) {
  StridedMap A(data, n, n, Eigen::OuterStride<>(ld));
  A.triangularView<Eigen::StrictlyUpper>() = A.transpose();
}

// LAPACK's info, the one place it is read: < 0 names an argument passed
// wrong (a bug here: fails loudly), > 0 is the routine's own outcome
// (dpotrf: a leading minor not positive definite), 0 success.
bool lapack_succeeded(const char* routine, int info) {
  COBSP_CHECK(info >= 0, std::string(routine) + ": argument " + std::to_string(-info) +
                             " is invalid (OpenBLAS kernels)");
  return info == 0;
}

// In place: the lower Cholesky factor of A (n x n, leading dimension ld);
// false when A is not positive definite.
bool cholesky_lower(double* A, int n, int ld) {
  int info = 0;
  blas().dpotrf("L", &n, A, &ld, &info, 1);
  return lapack_succeeded("dpotrf", info);
}
bool cholesky_lower(double* A, int n) { return cholesky_lower(A, n, ld_of(n)); }

int projected_inverse(int n, double* H_data, int ld, int m, const double* Gt_data, double* cov_data,
                      double* condition) {
  const OpenBlas& b = blas();
  StridedMap A(H_data, n, n, Eigen::OuterStride<>(ld));
  const Eigen::VectorXd s = A.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  // s H s in place, its lower triangle; the 1-norm of the symmetric whole
  // from it (column j: its lower part and row j left of the diagonal).
  for (int j = 0; j < n; ++j) {
    A.col(j).tail(n - j) = (s.tail(n - j).array() * A.col(j).tail(n - j).array()) * s(j);
  }
  double norm1 = 0.0;
  for (int j = 0; j < n; ++j) {
    norm1 =
        std::max(norm1, A.col(j).tail(n - j).cwiseAbs().sum() + A.row(j).head(j).cwiseAbs().sum());
  }
  if (!cholesky_lower(A.data(), n, ld_of(ld))) return 0;
  Eigen::MatrixXd C = s.asDiagonal() * ConstMap(Gt_data, n, m);
  const int lda = ld_of(ld), ldn = ld_of(n), ldm = ld_of(m);
  b.dtrsm("L", "L", "N", "N", &n, &m, &kOne, A.data(), &lda, C.data(), &ldn, 1, 1, 1, 1);
  Map(cov_data, m, m).setZero();
  b.dsyrk("L", "T", &m, &n, &kOne, C.data(), &ldn, &kZero, cov_data, &ldm, 1, 1);
  mirror_lower(cov_data, m, m);
  double rcond = 1.0;
  if (n > 0) {
    std::vector<double> work(3 * static_cast<std::size_t>(n));
    std::vector<int> iwork(static_cast<std::size_t>(n));
    int info = 0;
    b.dpocon("L", &n, A.data(), &lda, &norm1, &rcond, work.data(), iwork.data(), &info, 1);
    lapack_succeeded("dpocon", info);
  }
  *condition = 1.0 / rcond;
  return 1;
}

int prior_block_inverse(int na, int nb, const double* info_a_data, const double* X_data,
                        const double* cov_ab_data, const double* cov_bb_data, double* out_data,
                        int ld) {
  const OpenBlas& b = blas();
  const ConstMap info_a(info_a_data, na, na), cov_ab(cov_ab_data, na, nb);
  StridedMap out(out_data, na + nb, na + nb, Eigen::OuterStride<>(ld));
  const int lda = ld_of(na), ldb = ld_of(nb);
  // As the baseline (dense_kernels_impl.hpp): S = Cov_BB - Cov_BA X,
  // Jacobi-scaled s S s = L L^T, V = L^-1 s, W = X s L^-T; then
  // [info_a + W W^T, -W V; ., V^T V].
  Eigen::MatrixXd S = ConstMap(cov_bb_data, nb, nb);
  b.dgemm("T", "N", &nb, &nb, &na, &kMinusOne, cov_ab_data, &lda, X_data, &lda, &kOne, S.data(),
          &ldb, 1, 1);
  if (!(S.diagonal().array() > 0).all()) return 0;
  const Eigen::VectorXd scale = S.diagonal().cwiseSqrt().cwiseInverse();
  Eigen::MatrixXd L = scale.asDiagonal() * S * scale.asDiagonal();
  if (!cholesky_lower(L.data(), nb)) return 0;
  Eigen::MatrixXd W = ConstMap(X_data, na, nb) * scale.asDiagonal();
  b.dtrsm("R", "L", "T", "N", &na, &nb, &kOne, L.data(), &ldb, W.data(), &lda, 1, 1, 1, 1);
  Eigen::MatrixXd V = scale.asDiagonal();
  b.dtrsm("L", "L", "N", "N", &nb, &nb, &kOne, L.data(), &ldb, V.data(), &ldb, 1, 1, 1, 1);
  out.topLeftCorner(na, na) = info_a;
  b.dsyrk("L", "N", &na, &nb, &kOne, W.data(), &lda, &kOne, out_data, &ld, 1, 1);
  mirror_lower(out_data, na, ld);
  double* top_right = out_data + static_cast<std::ptrdiff_t>(na) * ld;
  b.dgemm("N", "N", &na, &nb, &nb, &kMinusOne, W.data(), &lda, V.data(), &ldb, &kZero, top_right,
          &ld, 1, 1);
  out.bottomLeftCorner(nb, na) = out.topRightCorner(na, nb).transpose();
  double* bottom_right = top_right + na;
  b.dsyrk("L", "T", &nb, &nb, &kOne, V.data(), &ldb, &kZero, bottom_right, &ld, 1, 1);
  mirror_lower(bottom_right, nb, ld);
  return 1;
}

void multiply(int r, int k, int c, const double* A, const double* B, double* C) {
  if (k == 0) {
    Map(C, r, c).setZero();
    return;
  }
  const int ldr = ld_of(r), ldk = ld_of(k);
  blas().dgemm("N", "N", &r, &c, &k, &kOne, A, &ldr, B, &ldk, &kZero, C, &ldr, 1, 1);
}

void gram(int rows, int cols, const double* M, int ld, double* G) {
  Map(G, cols, cols).setZero();
  const int ldc = ld_of(cols);
  blas().dsyrk("L", "T", &cols, &rows, &kOne, M, &ld, &kZero, G, &ldc, 1, 1);
}

int schur_complement(int n, int d, double* M_data, int ld, int scaled, double* condition) {
  const OpenBlas& b = blas();
  StridedMap M(M_data, n, n, Eigen::OuterStride<>(ld));
  const int k = n - d;
  auto A = M.topLeftCorner(d, d);
  if (scaled != 0) jacobi_scale_leading(M, d);
  double norm1 = 0.0;  // of the symmetric s A s, from its lower triangle
  for (int j = 0; condition != nullptr && j < d; ++j) {
    norm1 =
        std::max(norm1, A.col(j).tail(d - j).cwiseAbs().sum() + A.row(j).head(j).cwiseAbs().sum());
  }
  const int lda = ld_of(ld);
  if (d > 0 && !cholesky_lower(M_data, d, lda)) return 0;
  if (d > 0 && k > 0) {
    double* B_data = M_data + d;
    double* C_data = M_data + d + static_cast<std::ptrdiff_t>(d) * ld;
    b.dtrsm("R", "L", "T", "N", &k, &d, &kOne, M_data, &lda, B_data, &lda, 1, 1, 1, 1);
    b.dsyrk("L", "N", &k, &d, &kMinusOne, B_data, &lda, &kOne, C_data, &lda, 1, 1);
  }
  if (condition != nullptr) {
    double rcond = 1.0;
    if (d > 0) {
      std::vector<double> work(3 * static_cast<std::size_t>(d));
      std::vector<int> iwork(static_cast<std::size_t>(d));
      int info = 0;
      b.dpocon("L", &d, M_data, &lda, &norm1, &rcond, work.data(), iwork.data(), &info, 1);
      lapack_succeeded("dpocon", info);
    }
    *condition = 1.0 / rcond;
  }
  return 1;
}

int spd_inverse(int n, const double* A_data, int ld, double* inverse_data) {
  Map inverse(inverse_data, n, n);
  const Eigen::VectorXd s = jacobi_scaled_copy(n, A_data, ld, inverse_data);
  if (s.size() != n) return 0;
  if (n == 0) return 1;
  if (!cholesky_lower(inverse_data, n)) return 0;
  int info = 0;
  const int ldn = ld_of(n);
  blas().dpotri("L", &n, inverse_data, &ldn, &info, 1);
  if (!lapack_succeeded("dpotri", info)) return 0;
  scale_lower(inverse, s, inverse);
  mirror_lower(inverse_data, n, n);
  return 1;
}

// Q^T M by LAPACK's Householder QR of the first p columns (the same
// reflectors as graph/householder.hpp: beta = -sign(alpha) |x|), applied
// to the columns right of them.
void triangularise(int rows, int cols, int pivots, double* M, int ld) {
  const OpenBlas& b = blas();
  const int p = std::min({pivots < 0 ? cols : pivots, cols, rows});
  if (p <= 0) return;
  const int rest = cols - p;
  // Room for the blocked algorithms (block size 64 and dormqr's 65 x 64 T).
  const int lwork = (std::max(rows, cols) + 65) * 64;
  thread_local std::vector<double> work, tau;
  work.resize(static_cast<std::size_t>(lwork));
  tau.resize(static_cast<std::size_t>(p));
  int info = 0;
  b.dgeqrf(&rows, &p, M, &ld, tau.data(), work.data(), &lwork, &info);
  lapack_succeeded("dgeqrf", info);
  if (rest > 0) {
    b.dormqr("L", "T", &rows, &rest, &p, M, &ld, tau.data(),
             M + static_cast<std::ptrdiff_t>(p) * ld, &ld, work.data(), &lwork, &info, 1, 1);
    lapack_succeeded("dormqr", info);
  }
  StridedMap block(M, rows, p, Eigen::OuterStride<>(ld));
  block.triangularView<Eigen::StrictlyLower>().setZero();
}

}  // namespace

const CobspDenseKernels* openblas_dense_kernels(std::string* why) {
  const OpenBlas& b = blas();
  if (why != nullptr) *why = b.why;
  if (!b.why.empty()) return nullptr;
  // No BLAS routine pre-integrates: the baseline's.
  static const CobspDenseKernels table{
      b.label.c_str(),   &projected_inverse, &prior_block_inverse,
      &multiply,         &triangularise,     &gram,
      &schur_complement, &spd_inverse,       baseline_dense_kernels().preintegrate};
  return &table;
}

}  // namespace cobsp::graph
