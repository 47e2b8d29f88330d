// Sparse Cholesky factorisation of a symmetric positive definite matrix,
// behind a small interface (as Ceres keeps its sparse backends): CHOLMOD,
// simplicial LL^T with AMD ordering (measured ~3x faster than supernodal for
// these graphs). The symbolic analysis is kept while the pattern is unchanged.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>

#include "core/status.hpp"

namespace cobsp::graph {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  // Factors A (only its upper triangle is read; compressed). A failure
  // because A is not positive definite reports the column (in A's own
  // ordering) where it broke down, through failed_column().
  Status factorize(const SparseMatrix& A_upper);
  int failed_column() const { return failed_column_; }

  // LDL' of C C' (C: n x m, unsymmetric; every column a residual row of
  // whitened Jacobians, or a unit vector) with the given fill-reducing
  // permutation kept exactly (no postordering), so that indices placed last
  // stay last. The factor can then be modified in place by update()
  // (CHOLMOD's Modify module, Davis & Hager).
  Status factorize_product(const SparseMatrix& C, const std::vector<int>& permutation);
  // An approximate minimum degree ordering of the rows of C for C C' (its
  // first `rows` rows; the others keep their places after them). With
  // `constraints` (one per ordered row), constrained AMD (CAMD): rows of a
  // smaller constraint come first.
  static std::vector<int> amd_ordering_of_product(const SparseMatrix& C, int rows,
                                                  std::vector<int> constraints = {});
  // A + C C' (or A - C C' when downdate); C has n rows in A's ordering.
  Status update(const SparseMatrix& C, bool downdate = false);

  // The pivot of row k of A (unpermuted index): D's entry in LDL', the
  // squared diagonal of L in LL'.
  double pivot(int k) const;

  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;
  // A^-1 b in two halves, for callers that need only some of its entries:
  // begin_solve does the forward half (w = D^-1 L^-1 P b; LL': L^-1 P b);
  // solution_at back-substitutes only the elimination-tree paths from the
  // asked (unpermuted) rows to the root — the solution on a path depends
  // only on w there — and remembers what it computed; solution() completes
  // it. Valid until the factor changes (checked) or the next begin_solve.
  // The lazy half is guarded by a mutex: const callers may share it.
  // begin_solve returns whether w is finite.
  bool begin_solve(const Eigen::VectorXd& b);
  Eigen::VectorXd solution_at(const std::vector<int>& rows) const;
  Eigen::VectorXd solution() const;
  // Whether the last begin_solve still belongs to the factor as it is.
  bool solution_valid() const;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;

  // Block (A^-1)(idx, idx) for the given (unpermuted) indices, from sparse
  // forward solves L y = P e_i that visit only the elimination-tree paths
  // from those indices to the root: never the whole inverse. On `threads`
  // threads (the same result for any count).
  Eigen::MatrixXd inverse_block(const std::vector<int>& indices, int threads = 1) const;
  // The same block by dense solves A X = E (reference for tests, benchmarks).
  Eigen::MatrixXd inverse_block_dense(const std::vector<int>& indices) const;

  int rows() const;
  // Non-zeros of the factor L, and how many times the pattern was analysed.
  long factor_nonzeros() const;
  int analyses() const { return analyses_; }

 private:
  Status check_factor(const char* what);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int failed_column_ = -1;
  int analyses_ = 0;
};

}  // namespace cobsp::graph
