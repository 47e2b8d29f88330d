// Dense kernels of the planner's per-combination algebra (and its IMU
// pre-integration), compiled three
// times: for any x86-64 (in cobsp_graph), for AVX2 + FMA and for AVX-512
// (separate modules with hidden visibility, each loaded at run time when
// the CPU has its instructions; the default build still runs anywhere).
// The same Eigen code in three instruction sets: results agree to
// rounding, not bitwise (FMA contracts products; the vectors' widths
// order sums differently).
// A third table calls OpenBLAS, loaded at run time where it is installed
// (dense_kernels_openblas.cpp), to measure against.
//
// The table is plain C so that it crosses the module boundary; matrices are
// column-major doubles, `ld` a leading dimension.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "imu/preintegrated_imu.hpp"

extern "C" {
struct CobspDenseKernels {
  const char* name;
  // Jacobi-scaled Cholesky s H s = L L^T of the n x n symmetric H (leading
  // dimension ld), and with C = L^-1 s Gt (Gt n x m): cov = C^T C (m x m)
  // and the condition estimate 1 / rcond. 0 when H is not positive
  // definite, else 1. In place: only H's lower triangle is read, and it is
  // overwritten (by L); its strict upper triangle is neither read nor
  // written (a caller assembles only the lower one).
  int (*projected_inverse)(int n, double* H, int ld, int m, const double* Gt, double* cov,
                           double* condition);
  // The information on [A, B] from the covariance blocks cov_ab (na x nb),
  // cov_bb (nb x nb), A's information info_a (na x na) and X = info_a cov_ab
  // (na x nb), by block inversion (see CandidateEvaluator): written into
  // out ((na + nb) square, leading dimension ld). 0 when the Schur
  // complement is not positive definite, else 1.
  int (*prior_block_inverse)(int na, int nb, const double* info_a, const double* X,
                             const double* cov_ab, const double* cov_bb, double* out, int ld);
  // C = A B, A r x k, B k x c.
  void (*multiply)(int r, int k, int c, const double* A, const double* B, double* C);
  // M (rows x cols, leading dimension ld) <- Q^T M, Q the Householder
  // reflectors that zero its first `pivots` columns below the diagonal
  // (pivots >= cols: R of its QR, zeros below R; graph/householder.hpp).
  void (*triangularise)(int rows, int cols, int pivots, double* M, int ld);
  // G <- M^T M, its lower triangle (G cols x cols, leading dimension cols;
  // its strict upper triangle zero), M rows x cols (leading dimension ld).
  void (*gram)(int rows, int cols, const double* M, int ld, double* G);
  // Eliminates the first d of the n variables of the symmetric M (n x n,
  // leading dimension ld; its lower triangle read and written, its strict
  // upper triangle neither): with M = [[A, .], [B, C]] (A d x d),
  // A <- L, the lower Cholesky factor of s A s (s = diag(A)^-1/2 when
  // `scaled`, else 1); B <- B s L^-T; C <- C - B A^-1 B^T (the Schur
  // complement, = C - (B s L^-T)(B s L^-T)^T). With `condition`, 1 / rcond
  // of s A s. 0 when A is not positive definite, else 1.
  int (*schur_complement)(int n, int d, double* M, int ld, int scaled, double* condition);
  // The inverse of the symmetric positive definite A (n x n, leading
  // dimension ld, its lower triangle read), Jacobi-scaled: s A s = L L^T,
  // s = diag(A)^-1/2, A^-1 = s L^-T L^-1 s, written whole and symmetric
  // into inverse (n x n, leading dimension n). 0 when A is not positive
  // definite (or has a diagonal entry <= 0), else 1.
  int (*spd_inverse)(int n, const double* A, int ld, double* inverse);
  // The pre-integration of n IMU samples from the start of an interval
  // (imu::PreintegratedImu with Covariance::kCombined, integrate() on each;
  // the planner's future factors): samples 7 doubles each (specific force,
  // angular rate, dt; finite, dt > 0: the caller checks), imu = [bias_hat
  // as ImuCalibration::vector() (gyro drift, accel bias), accel_cov,
  // gyro_cov, integration_cov, accel_bias_rw_cov, gyro_drift_rw_cov]; out:
  // the delta (9), its bias Jacobian (9 x 6), the combined covariance
  // (15 x 15, symmetric), column-major, and delta_t. The baseline table's
  // is PreintegratedImu's code, bit for bit.
  void (*preintegrate)(int n, const double* samples, const double* imu, double* delta,
                       double* bias_jacobian, double* covariance, double* delta_t);
};
// The modules' entry points (dense_kernels_avx2.cpp,
// dense_kernels_avx512.cpp). Their names carry the
// table's layout version, raised with every change to the table: a module
// built for another layout (an older build or install beside a newer
// program) has no such symbol and is not loaded (the baseline runs, and
// dense_kernels_description() says why) instead of being called wrongly.
const CobspDenseKernels* cobsp_dense_kernels_avx2_v5();
const CobspDenseKernels* cobsp_dense_kernels_avx512_v5();
}

namespace cobsp::graph {

// For any x86-64.
const CobspDenseKernels& baseline_dense_kernels();
// The AVX2 + FMA kernels, or nullptr when this CPU lacks either or the
// module does not load (`why` then says which, when given).
const CobspDenseKernels* avx2_dense_kernels(std::string* why = nullptr);
// The same code for AVX-512 (F, DQ and VL, with AVX2 + FMA: Eigen's
// eight-double vectors), or nullptr when this CPU lacks them or the module
// does not load (`why` then says which, when given).
const CobspDenseKernels* avx512_dense_kernels(std::string* why = nullptr);
// The kernels on OpenBLAS (libopenblas.so.0, loaded locally: CHOLMOD keeps
// its BLAS), or nullptr when it does not load (`why` then says why).
const CobspDenseKernels* openblas_dense_kernels(std::string* why = nullptr);
// The table of the module at `path` built for `isa` ("avx2" or "avx512":
// its entry point cobsp_dense_kernels_<isa>_v5, what avx2_dense_kernels and
// avx512_dense_kernels load from their usual places; the CPU is not
// checked here), or nullptr with `why` (when given): the file does not
// load, or it has no entry point of this table's layout (a module built
// for another).
const CobspDenseKernels* load_kernel_module(const std::string& path, const std::string& isa,
                                            std::string* why = nullptr);
// Every table that runs here: the baseline, then AVX2 + FMA, AVX-512 and
// OpenBLAS where they load (what tests and benchmarks compare).
std::vector<const CobspDenseKernels*> available_dense_kernels();
// AVX-512 where available, else AVX2 + FMA, else the baseline; what the
// environment says instead when COBSP_DENSE_KERNELS is baseline, avx2 or
// openblas (and that table loads).
const CobspDenseKernels& default_dense_kernels();
// What the planner uses: the default, unless set_dense_kernels chose others
// for this process (benchmarks measure both).
const CobspDenseKernels& dense_kernels();
void set_dense_kernels(const CobspDenseKernels& kernels);
// Which table dense_kernels() runs and, for the baseline, why ("avx512";
// "avx2-fma"; "avx2-fma (avx512: <dlopen's error>)" where the CPU has
// AVX-512 but its module did not load; "openblas Haswell";
// "baseline: this CPU has no AVX2 + FMA", "baseline: <dlopen's error>",
// "baseline: COBSP_DENSE_KERNELS=baseline"): what a program reports once,
// since a module that fails to load costs speed, not results.
std::string dense_kernels_description();

// A keyframe's IMU samples (specific force, angular rate, dt; finite, dt >
// 0: CandidatePath::validate's) pre-integrated with the combined
// covariance by `kernels` (their preintegrate), as
// imu::PreintegratedImu::integrate on each would.
imu::PreintegratedImu preintegrated(const CobspDenseKernels& kernels, const imu::ImuNoise& noise,
                                    const geometry::ImuCalibration& bias_hat,
                                    const std::vector<Eigen::Matrix<double, 7, 1>>& samples);

}  // namespace cobsp::graph
