#include "graph/sparse_cholesky.hpp"

#include <suitesparse/cholmod.h>
#include <suitesparse/cholmod_camd.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <vector>

#include "core/parallel.hpp"

namespace cobsp::graph {

struct SparseCholesky::Impl {
  cholmod_common common;
  cholmod_factor* factor = nullptr;
  // The analysed pattern, to know when it changes.
  std::vector<int> outer, inner;
  // Bumped whenever the factor changes; a two-half solve belongs to one.
  long version = 0;
  // The two-half solve (begin_solve): w and the solution x in the factor's
  // (permuted) order, which entries of x are known (always closed under
  // going to the parent), and the factor version it belongs to.
  std::vector<double> w, x;
  std::vector<char> known;
  long solve_version = -1;
  std::mutex mutex;

  // Parent of column j in the elimination tree: its smallest off-diagonal
  // row (-1 at a root).
  int parent(int j) const {
    const int* Lp = static_cast<const int*>(factor->p);
    const int* Li = static_cast<const int*>(factor->i);
    const int* Lnz = static_cast<const int*>(factor->nz);
    int parent = -1;
    for (int p = Lp[j] + 1; p < Lp[j] + Lnz[j]; ++p) {
      if (parent < 0 || Li[p] < parent) parent = Li[p];
    }
    return parent;
  }
  // x_j from w_j and the (known) entries of x at column j's rows.
  void back_substitute(int j) {
    const int* Lp = static_cast<const int*>(factor->p);
    const int* Li = static_cast<const int*>(factor->i);
    const int* Lnz = static_cast<const int*>(factor->nz);
    const double* Lx = static_cast<const double*>(factor->x);
    const auto sj = static_cast<std::size_t>(j);
    double v = w[sj];
    for (int p = Lp[j] + 1; p < Lp[j] + Lnz[j]; ++p)
      v -= Lx[p] * x[static_cast<std::size_t>(Li[p])];
    x[sj] = factor->is_ll ? v / Lx[Lp[j]] : v;
    known[sj] = 1;
  }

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
  cholmod_sparse view(const SparseMatrix& A, int stype = 1) {
    cholmod_sparse s{};
    s.nrow = static_cast<size_t>(A.rows());
    s.ncol = static_cast<size_t>(A.cols());
    s.nzmax = static_cast<size_t>(A.nonZeros());
    s.p = const_cast<int*>(A.outerIndexPtr());
    s.i = const_cast<int*>(A.innerIndexPtr());
    s.x = const_cast<double*>(A.valuePtr());
    s.stype = stype;  // 1: upper triangle of a symmetric matrix; 0: unsymmetric
    s.itype = CHOLMOD_INT;
    s.xtype = CHOLMOD_REAL;
    s.dtype = CHOLMOD_DOUBLE;
    s.sorted = 1;
    s.packed = 1;
    return s;
  }

  // The factor's inverse permutation: position in L of each row of A.
  std::vector<int> iperm;
  void set_iperm() {
    const int n = static_cast<int>(factor->n);
    const int* perm = static_cast<const int*>(factor->Perm);
    iperm.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) iperm[perm != nullptr ? perm[i] : i] = i;
  }
  // Rows of C moved to the factor's (permuted) ordering (each column's
  // rows sorted, as CHOLMOD is told).
  SparseMatrix permute_rows(const SparseMatrix& C) const {
    const int cols = static_cast<int>(C.cols());
    SparseMatrix P(C.rows(), C.cols());
    P.resizeNonZeros(C.nonZeros());
    int at = 0;
    std::vector<std::pair<int, double>> column;
    for (int j = 0; j < cols; ++j) {
      P.outerIndexPtr()[j] = at;
      column.clear();
      for (SparseMatrix::InnerIterator it(C, j); it; ++it) {
        column.emplace_back(iperm[static_cast<std::size_t>(it.row())], it.value());
      }
      std::sort(column.begin(), column.end());
      for (const auto& [row, value] : column) {
        P.innerIndexPtr()[at] = row;
        P.valuePtr()[at++] = value;
      }
    }
    P.outerIndexPtr()[cols] = at;
    return P;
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
  ++impl_->version;
  impl_->set_iperm();
  return check_factor("factorisation");
}

Status SparseCholesky::check_factor(const char* what) {
  cholmod_factor* L = impl_->factor;
  if (!L->is_super && !L->is_ll && L->minor == L->n) {
    // CHOLMOD's modifications do not report a downdate that loses
    // definiteness: D must stay positive (a scan of n values).
    const int* Lp = static_cast<const int*>(L->p);
    const double* Lx = static_cast<const double*>(L->x);
    for (size_t j = 0; j < L->n; ++j) {
      if (!(Lx[Lp[j]] > 0.0)) {
        L->minor = j;
        break;
      }
    }
  }
  if (impl_->common.status == CHOLMOD_NOT_POSDEF || impl_->factor->minor < impl_->factor->n) {
    const auto k = impl_->factor->minor;
    const int* perm = static_cast<const int*>(impl_->factor->Perm);
    failed_column_ = perm != nullptr && k < impl_->factor->n ? perm[k] : static_cast<int>(k);
    return invalid_argument(std::string(what) + ": matrix is not positive definite (pivot " +
                            std::to_string(k) + " of " + std::to_string(impl_->factor->n) + ")");
  }
  if (impl_->common.status < CHOLMOD_OK) {
    return {StatusCode::kUnavailable, std::string("CHOLMOD ") + what + " failed (status " +
                                          std::to_string(impl_->common.status) + ")"};
  }
  return Status::ok();
}

std::vector<int> SparseCholesky::amd_ordering_of_product(const SparseMatrix& C, int rows,
                                                         std::vector<int> constraints) {
  COBSP_CHECK(C.isCompressed() && rows >= 0 && rows <= C.rows(), "compressed C, rows in range");
  COBSP_CHECK(constraints.empty() || constraints.size() == static_cast<std::size_t>(rows),
              "one constraint per ordered row");
  std::vector<int> perm(static_cast<std::size_t>(C.rows()));
  for (int i = rows; i < C.rows(); ++i) perm[static_cast<std::size_t>(i)] = i;
  if (rows == 0) return perm;
  // Only the ordered rows' entries (a copy only when there are others).
  SparseMatrix top;
  if (rows < C.rows()) {
    top = C;
    top.prune([rows](int r, int, double) { return r < rows; });
    top.conservativeResize(rows, top.cols());
    top.makeCompressed();
  }
  Impl impl;
  cholmod_sparse s = impl.view(rows < C.rows() ? top : C, 0);
  if (!constraints.empty()) {
    // cholmod_camd (CHOLMOD 3.0.14) takes pointers into its integer
    // workspace (4 n) before forming C C', which may grow that workspace to
    // C's column count and leave the pointers dangling (a heap corruption
    // valgrind showed when C has more than 4 n columns). Allocated large
    // enough first, the workspace is not moved.
    cholmod_allocate_work(s.nrow, std::max(4 * s.nrow, s.ncol), 0, &impl.common);
  }
  const int ok = constraints.empty()
                     ? cholmod_amd(&s, nullptr, 0, perm.data(), &impl.common)
                     : cholmod_camd(&s, nullptr, 0, constraints.data(), perm.data(), &impl.common);
  COBSP_CHECK(ok == 1,
              "CHOLMOD (C)AMD ordering (status " + std::to_string(impl.common.status) + ")");
  return perm;
}

Status SparseCholesky::factorize_product(const SparseMatrix& C,
                                         const std::vector<int>& permutation) {
  COBSP_CHECK(C.isCompressed() && permutation.size() == static_cast<std::size_t>(C.rows()),
              "compressed C and a permutation of its rows");
  failed_column_ = -1;
  if (impl_->factor != nullptr) cholmod_free_factor(&impl_->factor, &impl_->common);
  impl_->outer.clear();  // factorize() must analyse again
  impl_->inner.clear();
  cholmod_sparse s = impl_->view(C, 0);
  cholmod_common& c = impl_->common;
  c.method[0].ordering = CHOLMOD_GIVEN;
  c.postorder = 0;
  c.final_ll = 0;
  c.final_pack = 0;  // room to grow columns in place when modified
  impl_->factor = cholmod_analyze_p(&s, const_cast<int*>(permutation.data()), nullptr, 0, &c);
  if (impl_->factor != nullptr) cholmod_factorize(&s, impl_->factor, &c);
  ++impl_->version;
  c.method[0].ordering = CHOLMOD_AMD;
  c.postorder = 1;
  c.final_ll = 1;
  c.final_pack = 1;
  if (impl_->factor == nullptr) {
    return {StatusCode::kUnavailable,
            "CHOLMOD symbolic analysis failed (status " + std::to_string(c.status) + ")"};
  }
  ++analyses_;
  impl_->set_iperm();
  return check_factor("factorisation of C C'");
}

Status SparseCholesky::update(const SparseMatrix& C, bool downdate) {
  COBSP_CHECK(impl_->factor != nullptr && C.rows() == rows(), "update of an existing factor");
  if (C.nonZeros() == 0) return Status::ok();
  SparseMatrix P = impl_->permute_rows(C);
  cholmod_sparse s = impl_->view(P, 0);
  cholmod_updown(downdate ? 0 : 1, &s, impl_->factor, &impl_->common);
  ++impl_->version;
  return check_factor(downdate ? "downdate" : "update");
}

double SparseCholesky::pivot(int k) const {
  const cholmod_factor* L = impl_->factor;
  COBSP_CHECK(L != nullptr && !L->is_super && k >= 0 && k < rows(), "pivot of a simplicial factor");
  const int kp = impl_->iperm[static_cast<std::size_t>(k)];
  const double d = static_cast<const double*>(L->x)[static_cast<const int*>(L->p)[kp]];
  return L->is_ll ? d * d : d;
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

bool SparseCholesky::begin_solve(const Eigen::VectorXd& b) {
  const cholmod_factor* L = impl_->factor;
  COBSP_CHECK(L != nullptr && !L->is_super, "a simplicial factor to solve with");
  COBSP_CHECK(b.size() == rows(), "a right-hand side of the factor's size");
  const std::lock_guard<std::mutex> lock(impl_->mutex);
  const int n = rows();
  const int* Lp = static_cast<const int*>(L->p);
  const int* Li = static_cast<const int*>(L->i);
  const int* Lnz = static_cast<const int*>(L->nz);
  const double* Lx = static_cast<const double*>(L->x);
  std::vector<double>& w = impl_->w;
  w.resize(static_cast<std::size_t>(n));
  for (int r = 0; r < n; ++r) w[static_cast<std::size_t>(impl_->iperm[r])] = b(r);  // P b
  for (int j = 0; j < n; ++j) {  // L z = P b, column by column
    double& wj = w[static_cast<std::size_t>(j)];
    if (L->is_ll) wj /= Lx[Lp[j]];
    for (int p = Lp[j] + 1; p < Lp[j] + Lnz[j]; ++p)
      w[static_cast<std::size_t>(Li[p])] -= Lx[p] * wj;
  }
  if (!L->is_ll) {
    for (int j = 0; j < n; ++j) w[static_cast<std::size_t>(j)] /= Lx[Lp[j]];  // D^-1
  }
  impl_->x.assign(static_cast<std::size_t>(n), 0.0);
  impl_->known.assign(static_cast<std::size_t>(n), 0);
  impl_->solve_version = impl_->version;
  return std::all_of(w.begin(), w.end(), [](double v) { return std::isfinite(v); });
}

Eigen::VectorXd SparseCholesky::solution_at(const std::vector<int>& rows) const {
  const std::lock_guard<std::mutex> lock(impl_->mutex);
  COBSP_CHECK(impl_->solve_version == impl_->version,
              "solution_at after begin_solve, with the factor unchanged since");
  Eigen::VectorXd out(static_cast<Eigen::Index>(rows.size()));
  std::vector<int> path;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    path.clear();
    for (int j = impl_->iperm[static_cast<std::size_t>(rows[k])];
         j >= 0 && !impl_->known[static_cast<std::size_t>(j)]; j = impl_->parent(j)) {
      path.push_back(j);
    }
    // From the top: each entry needs only its ancestors.
    for (auto it = path.rbegin(); it != path.rend(); ++it) impl_->back_substitute(*it);
    out(static_cast<Eigen::Index>(k)) =
        impl_->x[static_cast<std::size_t>(impl_->iperm[static_cast<std::size_t>(rows[k])])];
  }
  return out;
}

bool SparseCholesky::solution_valid() const {
  const std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->solve_version == impl_->version;
}

Eigen::VectorXd SparseCholesky::solution() const {
  const std::lock_guard<std::mutex> lock(impl_->mutex);
  COBSP_CHECK(impl_->solve_version == impl_->version,
              "solution after begin_solve, with the factor unchanged since");
  const int n = rows();
  for (int j = n - 1; j >= 0; --j) {
    if (!impl_->known[static_cast<std::size_t>(j)]) impl_->back_substitute(j);
  }
  Eigen::VectorXd out(n);
  for (int r = 0; r < n; ++r) out(r) = impl_->x[static_cast<std::size_t>(impl_->iperm[r])];
  return out;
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

Eigen::MatrixXd SparseCholesky::inverse_block(const std::vector<int>& indices, int threads) const {
  const cholmod_factor* L = impl_->factor;
  COBSP_CHECK(L != nullptr, "inverse_block before factorize");
  COBSP_CHECK(!L->is_super, "a simplicial factor");
  const bool ldl = L->is_ll == 0;  // unit diagonal, D where L's diagonal is stored
  const int n = static_cast<int>(L->n), k = static_cast<int>(indices.size());
  const int* Lp = static_cast<const int*>(L->p);
  const int* Li = static_cast<const int*>(L->i);
  const int* Lnz = static_cast<const int*>(L->nz);
  const double* Lx = static_cast<const double*>(L->x);
  const std::vector<int>& iperm = impl_->iperm;
  // Union of the elimination-tree paths from the permuted indices to the
  // root: the only rows of y = L^-1 P e that can be non-zero.
  std::vector<char> on_path(n, 0);
  std::vector<int> path;
  for (int idx : indices) {
    for (int j = iperm[idx]; j >= 0 && !on_path[j]; j = impl_->parent(j)) {
      on_path[j] = 1;
      path.push_back(j);
    }
  }
  std::sort(path.begin(), path.end());
  // Forward solve on the path only; Y is |path| x k, dense per column of
  // the union (rows addressed through `row`).
  std::vector<int> row(n, -1);
  for (std::size_t r = 0; r < path.size(); ++r) row[path[r]] = static_cast<int>(r);
  // Column m of Y is zero above its own index's row (a path runs from there
  // to the root). Y's columns are ordered by that row (order[c]: the index
  // in column c), so that the product below can skip those zeros.
  std::vector<int> order(static_cast<std::size_t>(k));
  std::vector<int> first(static_cast<std::size_t>(k));
  for (int m = 0; m < k; ++m) {
    order[m] = m;
    first[m] = row[iperm[indices[m]]];
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return first[a] < first[b]; });
  // Row-major: the solve works on whole rows.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Y =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>::Zero(
          static_cast<Eigen::Index>(path.size()), k);
  for (int c = 0; c < k; ++c) Y(first[order[c]], c) = 1.0;
  Eigen::VectorXd inv_d = Eigen::VectorXd::Ones(Y.rows());
  for (int j : path) {
    if (ldl) inv_d(row[j]) = 1.0 / Lx[Lp[j]];  // the diagonal comes first in a column
  }
  // The columns are independent: one range of them per thread (each range
  // walks the whole path, so no more ranges than threads).
  const int ranges = std::max(1, std::min(threads, k));
  const int kColumns = (k + ranges - 1) / ranges;
  // (Plain loops over a row's range: Eigen's dynamic blocks cost ~25% here.)
  parallel_for(static_cast<std::size_t>(ranges), threads, [&](std::size_t r) {
    const int c0 = static_cast<int>(r) * kColumns, nc = std::min(kColumns, k - c0);
    double* const y = Y.data() + c0;
    for (int j : path) {
      double* const yj = y + static_cast<std::ptrdiff_t>(row[j]) * k;
      if (!ldl) {
        const double diag = Lx[Lp[j]];
        for (int c = 0; c < nc; ++c) yj[c] /= diag;
      }
      for (int p = Lp[j] + 1; p < Lp[j] + Lnz[j]; ++p) {
        const int ri = row[Li[p]];
        if (ri < 0) continue;
        double* const yi = y + static_cast<std::ptrdiff_t>(ri) * k;
        const double l = Lx[p];
        for (int c = 0; c < nc; ++c) yi[c] -= l * yj[c];
      }
    }
  });
  // (A^-1)(s, t) = (L^-1 P e_s)' D^-1 (L^-1 P e_t), D = I for LL'. A block
  // of Y's columns starting at row r0 meets every earlier-starting column
  // only below r0.
  const Eigen::Index np = Y.rows();
  Eigen::MatrixXd DY;  // D^-1 Y, for LDL' only
  if (ldl) DY = inv_d.asDiagonal() * Y;
  Eigen::MatrixXd sorted_out(k, k);
  constexpr int kBlock = 64;
  const int blocks = (k + kBlock - 1) / kBlock;
  // Each block writes its own rows; the later (longer) ones first.
  parallel_for(static_cast<std::size_t>(blocks), threads, [&](std::size_t i) {
    const int b0 = (blocks - 1 - static_cast<int>(i)) * kBlock;
    const int nb = std::min(kBlock, k - b0);
    const Eigen::Index r0 = first[order[static_cast<std::size_t>(b0)]];
    const Eigen::Index nr = np - r0;
    // Rows of block b against every column up to its end (lower part).
    if (ldl) {
      sorted_out.block(b0, 0, nb, b0 + nb).noalias() =
          Y.block(r0, b0, nr, nb).transpose() * DY.block(r0, 0, nr, b0 + nb);
    } else {
      sorted_out.block(b0, 0, nb, b0 + nb).noalias() =
          Y.block(r0, b0, nr, nb).transpose() * Y.block(r0, 0, nr, b0 + nb);
    }
  });
  Eigen::MatrixXd out(k, k);
  for (int i = 0; i < k; ++i) {
    for (int j = 0; j <= i; ++j) {
      out(order[i], order[j]) = sorted_out(i, j);
      out(order[j], order[i]) = sorted_out(i, j);
    }
  }
  return out;
}

int SparseCholesky::rows() const {
  return impl_->factor != nullptr ? static_cast<int>(impl_->factor->n) : 0;
}

long SparseCholesky::factor_nonzeros() const {
  if (impl_->factor == nullptr) return 0;
  const cholmod_factor* L = impl_->factor;
  // Modified simplicial factors keep their column counts in nz.
  const int* count = static_cast<const int*>(L->is_super ? L->ColCount : L->nz);
  long nnz = 0;
  for (size_t j = 0; j < L->n; ++j) nnz += count[j];
  return nnz;
}

}  // namespace cobsp::graph
