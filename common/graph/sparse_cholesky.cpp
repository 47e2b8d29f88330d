#include "graph/sparse_cholesky.hpp"

#include <suitesparse/cholmod.h>

#include <algorithm>
#include <vector>

namespace cobsp::graph {

struct SparseCholesky::Impl {
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  // The analysed pattern, to know when it changes.
  std::vector<int> outer, inner;

  Impl() {
    cholmod_start(&common);
    common.supernodal = CHOLMOD_SIMPLICIAL;
    common.final_ll = 1;
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
    common.postorder = 1;
    common.print = 0;
    common.error_handler = nullptr;
    common.quick_return_if_not_posdef = 1;
  }
  ~Impl() {
    if (factor != nullptr) cholmod_free_factor(&factor, &common);
    cholmod_finish(&common);
  }

  // A cholmod_sparse view of Eigen's arrays (no copy).
  cholmod_sparse view(const SparseMatrix& A) {
    cholmod_sparse s{};
    s.nrow = static_cast<size_t>(A.rows());
    s.ncol = static_cast<size_t>(A.cols());
    s.nzmax = static_cast<size_t>(A.nonZeros());
    s.p = const_cast<int*>(A.outerIndexPtr());
    s.i = const_cast<int*>(A.innerIndexPtr());
    s.x = const_cast<double*>(A.valuePtr());
    s.stype = 1;  // upper triangle stored
    s.itype = CHOLMOD_INT;
    s.xtype = CHOLMOD_REAL;
    s.dtype = CHOLMOD_DOUBLE;
    s.sorted = 1;
    s.packed = 1;
    return s;
  }

  cholmod_dense view(const Eigen::MatrixXd& B) {
    cholmod_dense d{};
    d.nrow = static_cast<size_t>(B.rows());
    d.ncol = static_cast<size_t>(B.cols());
    d.nzmax = d.nrow * d.ncol;
    d.d = d.nrow;
    d.x = const_cast<double*>(B.data());
    d.xtype = CHOLMOD_REAL;
    d.dtype = CHOLMOD_DOUBLE;
    return d;
  }
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}
SparseCholesky::~SparseCholesky() = default;

Status SparseCholesky::factorize(const SparseMatrix& A) {
  COBSP_CHECK(A.isCompressed() && A.rows() == A.cols(), "square, compressed matrix");
  failed_column_ = -1;
  cholmod_sparse s = impl_->view(A);
  const bool same_pattern =
      impl_->factor != nullptr && impl_->outer.size() == static_cast<std::size_t>(A.cols() + 1) &&
      std::equal(impl_->outer.begin(), impl_->outer.end(), A.outerIndexPtr()) &&
      impl_->inner.size() == static_cast<std::size_t>(A.nonZeros()) &&
      std::equal(impl_->inner.begin(), impl_->inner.end(), A.innerIndexPtr());
  if (!same_pattern) {
    if (impl_->factor != nullptr) cholmod_free_factor(&impl_->factor, &impl_->common);
    impl_->factor = cholmod_analyze(&s, &impl_->common);
    if (impl_->factor == nullptr) {
      return {StatusCode::kUnavailable, "CHOLMOD symbolic analysis failed (status " +
                                            std::to_string(impl_->common.status) + ")"};
    }
    impl_->outer.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.cols() + 1);
    impl_->inner.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
    ++analyses_;
  }
  cholmod_factorize(&s, impl_->factor, &impl_->common);
  if (impl_->common.status == CHOLMOD_NOT_POSDEF || impl_->factor->minor < impl_->factor->n) {
    const auto k = impl_->factor->minor;
    const int* perm = static_cast<const int*>(impl_->factor->Perm);
    failed_column_ = perm != nullptr && k < impl_->factor->n ? perm[k] : static_cast<int>(k);
    return invalid_argument("matrix is not positive definite (pivot " + std::to_string(k) + " of " +
                            std::to_string(impl_->factor->n) + ")");
  }
  if (impl_->common.status < CHOLMOD_OK) {
    return {StatusCode::kUnavailable,
            "CHOLMOD factorisation failed (status " + std::to_string(impl_->common.status) + ")"};
  }
  return Status::ok();
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B) const {
  COBSP_CHECK(impl_->factor != nullptr, "solve before factorize");
  cholmod_dense b = impl_->view(B);
  cholmod_dense* x = cholmod_solve(CHOLMOD_A, impl_->factor, &b, &impl_->common);
  COBSP_CHECK(x != nullptr, "CHOLMOD solve failed");
  Eigen::MatrixXd out = Eigen::Map<Eigen::MatrixXd>(static_cast<double*>(x->x), B.rows(), B.cols());
  cholmod_free_dense(&x, &impl_->common);
  return out;
}

Eigen::VectorXd SparseCholesky::solve(const Eigen::VectorXd& b) const {
  return solve(Eigen::MatrixXd(b));
}

Eigen::MatrixXd SparseCholesky::inverse_block_dense(const std::vector<int>& indices) const {
  const int n = rows(), k = static_cast<int>(indices.size());
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, k);
  for (int j = 0; j < k; ++j) E(indices[j], j) = 1.0;
  const Eigen::MatrixXd X = solve(E);
  Eigen::MatrixXd out(k, k);
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) out(i, j) = X(indices[i], j);
  return out;
}

Eigen::MatrixXd SparseCholesky::inverse_block(const std::vector<int>& indices) const {
  const cholmod_factor* L = impl_->factor;
  COBSP_CHECK(L != nullptr, "inverse_block before factorize");
  COBSP_CHECK(!L->is_super && L->is_ll, "a simplicial LL' factor");
  const int n = static_cast<int>(L->n), k = static_cast<int>(indices.size());
  const int* perm = static_cast<const int*>(L->Perm);
  const int* Lp = static_cast<const int*>(L->p);
  const int* Li = static_cast<const int*>(L->i);
  const int* Lnz = static_cast<const int*>(L->nz);
  const double* Lx = static_cast<const double*>(L->x);
  std::vector<int> iperm(n);
  for (int i = 0; i < n; ++i) iperm[perm != nullptr ? perm[i] : i] = i;
  // Union of the elimination-tree paths from the permuted indices to the
  // root: the only rows of y = L^-1 P e that can be non-zero.
  std::vector<char> on_path(n, 0);
  std::vector<int> path;
  for (int idx : indices) {
    for (int j = iperm[idx]; j >= 0 && !on_path[j];) {
      on_path[j] = 1;
      path.push_back(j);
      int parent = -1;  // the smallest off-diagonal row of column j
      for (int p = Lp[j] + 1; p < Lp[j] + Lnz[j]; ++p) {
        if (parent < 0 || Li[p] < parent) parent = Li[p];
      }
      j = parent;
    }
  }
  std::sort(path.begin(), path.end());
  // Forward solve on the path only; Y is |path| x k, dense per column of
  // the union (rows addressed through `row`).
  std::vector<int> row(n, -1);
  for (std::size_t r = 0; r < path.size(); ++r) row[path[r]] = static_cast<int>(r);
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(path.size()), k);
  for (int m = 0; m < k; ++m) Y(row[iperm[indices[m]]], m) = 1.0;
  for (int j : path) {
    const int rj = row[j];
    const double diag = Lx[Lp[j]];  // the diagonal comes first in a column
    Y.row(rj) /= diag;
    for (int p = Lp[j] + 1; p < Lp[j] + Lnz[j]; ++p) {
      const int ri = row[Li[p]];
      if (ri >= 0) Y.row(ri) -= Lx[p] * Y.row(rj);
    }
  }
  // (A^-1)(s, t) = (L^-1 P e_s) . (L^-1 P e_t)
  return Y.transpose() * Y;
}

int SparseCholesky::rows() const {
  return impl_->factor != nullptr ? static_cast<int>(impl_->factor->n) : 0;
}

long SparseCholesky::factor_nonzeros() const {
  if (impl_->factor == nullptr) return 0;
  const int* colcount = static_cast<const int*>(impl_->factor->ColCount);
  long nnz = 0;
  for (size_t j = 0; j < impl_->factor->n; ++j) nnz += colcount[j];
  return nnz;
}

}  // namespace cobsp::graph
