// Square-root elimination of a linear least-squares problem held as dense
// row blocks (whitened Jacobians, or square roots of information) over
// variables, as a multifrontal QR: a variable is eliminated by a Householder
// QR of the rows that touch it, its columns first; the rows below its own
// are left on the other variables. The normal equations are never formed, so
// the error follows the Jacobian's condition number, not its square, and
// what is left is a sum of B^T B (positive semidefinite by construction).
//
// Variables are numbered by the caller in elimination order (0, 1, ...,
// those never eliminated last) and eliminated in that order, each by
// reducing its own columns only. A block is upper trapezoidal with its
// variables in that order (then only its top rows touch its first
// variable), or any rows no more than its columns (all of them join its
// first variable's elimination): rows are reduced when they come to be
// eliminated, never beforehand, and never more than their columns are kept.
//
// Templated on the scalar: long double gives the planning evaluators'
// extended-precision reference; double the same algebra at speed.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/status.hpp"
#include "graph/factor.hpp"

namespace cobsp::graph {

template <typename Scalar>
class SqrtEliminator {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  // dims[v]: variable v's dimension.
  explicit SqrtEliminator(std::vector<int> dims);

  // Rows over `vars` (distinct, any order; dims[v] columns each, in that
  // order). Non-finite rows are an error. Taken by value: rows moved in
  // over increasing vars are kept as they are (no copy).
  Status add(const std::vector<int>& vars, Matrix rows);
  // Eliminates the next variable (0, then 1, ...): `name` says which one in
  // errors. An error when it is in no block or not determined by its rows.
  Status eliminate_next(const std::string& name);
  int eliminated() const { return next_; }
  // The information left on `vars` (every block must lie on them), as the
  // sum of B^T B over the blocks: vars' dimensions in that order.
  Result<Matrix> information_on(const std::vector<int>& vars) const;
  // Its square root: upper-trapezoidal R with R^T R the information left
  // (fewer rows than columns when the rows are fewer).
  Result<Matrix> root_on(const std::vector<int>& vars) const;

 private:
  struct Block {
    std::vector<int> vars;     // increasing
    Matrix rows;               // no more rows than columns
    bool trapezoidal = false;  // rows upper trapezoidal in that column order
  };
  // Its rows that touch its first variable (of dimension dv).
  static Eigen::Index taken(const Block& b, int dv);
  // Columns of `vars` (increasing) in a stack over `vars`; offsets of each.
  std::vector<int> offsets(const std::vector<int>& vars) const;
  Status check_on(const std::vector<int>& vars) const;
  Matrix stacked_on(const std::vector<int>& vars) const;
  std::vector<int> dims_;
  std::vector<Block> blocks_;                // empty rows: a block used up
  std::vector<std::vector<int>> blocks_of_;  // per variable, its blocks
  int next_ = 0;
};

// The covariance (R^T R)^-1 = R^-1 R^-T from an upper-triangular R (an
// error when R is not square or is singular).
template <typename Scalar>
Result<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>> covariance_from_root(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& R);

// A factor's Jacobian at `values`, its blocks side by side in key order,
// whitened in Scalar (the noise's square root applied in that precision).
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> whitened_jacobian(const Factor& f,
                                                                        const Values& values);

extern template class SqrtEliminator<double>;
extern template class SqrtEliminator<long double>;

}  // namespace cobsp::graph
