#include "graph/factor_graph.hpp"

#include <algorithm>

namespace cobsp::graph {

double FactorGraph::cost(const Values& values) const {
  double total = 0.0;
  for (const FactorPtr& f : factors_) total += f->cost(values);
  return total;
}

Status FactorGraph::check_keys(const Values& values) const {
  for (std::size_t i = 0; i < factors_.size(); ++i) {
    for (Key k : factors_[i]->keys()) {
      if (!values.contains(k)) {
        return invalid_argument("factor " + std::to_string(i) + " uses " + k.str() +
                                ", which has no value");
      }
    }
  }
  return Status::ok();
}

Ordering Ordering::of(const Values& values) {
  Ordering o;
  for (const auto& [key, value] : values) o.keys_.push_back(key);
  std::sort(o.keys_.begin(), o.keys_.end(), [](Key a, Key b) {
    if (a.robot() != b.robot()) return a.robot() < b.robot();
    if (a.index() != b.index()) return a.index() < b.index();
    return a.kind() < b.kind();
  });
  int offset = 0;
  for (std::size_t i = 0; i < o.keys_.size(); ++i) {
    o.offsets_.push_back(offset);
    o.index_.emplace(o.keys_[i], static_cast<int>(i));
    offset += dim_of(o.keys_[i].kind());
  }
  o.dim_ = offset;
  return o;
}

int Ordering::offset(Key key) const {
  auto it = index_.find(key);
  COBSP_CHECK(it != index_.end(), key.str() + " is not in the ordering");
  return offsets_[it->second];
}

int Ordering::index(Key key) const {
  auto it = index_.find(key);
  COBSP_CHECK(it != index_.end(), key.str() + " is not in the ordering");
  return it->second;
}

Key Ordering::key_at(int i) const {
  const auto it = std::upper_bound(offsets_.begin(), offsets_.end(), i);
  COBSP_CHECK(it != offsets_.begin(), "index in range");
  return keys_[static_cast<std::size_t>(it - offsets_.begin() - 1)];
}

Linearizer::Linearizer(const FactorGraph& graph, const Ordering& ordering)
    : graph_(graph), ordering_(ordering) {
  // Works on variable blocks: which row blocks each column block holds.
  const int nvars = static_cast<int>(ordering.keys().size());
  std::vector<int> dims(nvars);
  for (int v = 0; v < nvars; ++v) dims[v] = dim_of(ordering.keys()[v].kind());
  std::vector<std::vector<int>> block_rows(nvars);
  for (int v = 0; v < nvars; ++v) block_rows[v].push_back(v);
  std::vector<std::vector<int>> factor_vars;
  factor_vars.reserve(graph.size());
  offsets_.reserve(graph.size());
  for (const FactorPtr& f : graph.factors()) {
    std::vector<int> vars, off;
    for (Key k : f->keys()) {
      vars.push_back(ordering.index(k));
      off.push_back(ordering.offset(k));
    }
    for (int a : vars)
      for (int b : vars)
        if (a <= b) block_rows[b].push_back(a);
    factor_vars.push_back(std::move(vars));
    offsets_.push_back(std::move(off));
  }
  // Per column block: sorted row blocks and where each starts in a column.
  std::vector<std::vector<int>> block_start(nvars);
  std::vector<int> outer(ordering.dim() + 1, 0);
  for (int b = 0; b < nvars; ++b) {
    auto& rb = block_rows[b];
    std::sort(rb.begin(), rb.end());
    rb.erase(std::unique(rb.begin(), rb.end()), rb.end());
    int start = 0;
    for (int a : rb) {
      block_start[b].push_back(start);
      start += dims[a];
    }
    const int ob = ordering.offset_at(b);
    for (int c = 0; c < dims[b]; ++c) {
      // The diagonal block is last and holds rows 0..c of column c.
      outer[ob + c + 1] = start - dims[b] + c + 1;
    }
  }
  for (int c = 0; c < ordering.dim(); ++c) outer[c + 1] += outer[c];
  std::vector<int> inner(outer.back());
  for (int b = 0; b < nvars; ++b) {
    const int ob = ordering.offset_at(b);
    for (int c = 0; c < dims[b]; ++c) {
      int* out = inner.data() + outer[ob + c];
      for (int a : block_rows[b]) {
        const int oa = ordering.offset_at(a);
        const int rows = a == b ? c + 1 : dims[a];
        for (int r = 0; r < rows; ++r) *out++ = oa + r;
      }
    }
  }
  const std::vector<double> zeros(inner.size(), 0.0);
  pattern_ =
      Eigen::Map<const SparseMatrix>(ordering.dim(), ordering.dim(), static_cast<int>(inner.size()),
                                     outer.data(), inner.data(), zeros.data());
  pattern_.makeCompressed();
  diagonal_.resize(ordering.dim());
  for (int b = 0; b < nvars; ++b) {
    const int ob = ordering.offset_at(b);
    for (int c = 0; c < dims[b]; ++c) diagonal_[ob + c] = outer[ob + c + 1] - 1;
  }
  // Value positions of every upper-block entry of every factor, in the order
  // linearize() visits them.
  std::size_t total = 0;
  for (const auto& vars : factor_vars) {
    int d = 0;
    for (int v : vars) d += dims[v];
    total += static_cast<std::size_t>(d * (d + 1) / 2);
  }
  positions_.reserve(total);
  factor_begin_.reserve(graph.size() + 1);
  for (std::size_t fi = 0; fi < graph.size(); ++fi) {
    factor_begin_.push_back(positions_.size());
    const auto& vars = factor_vars[fi];
    for (std::size_t ka = 0; ka < vars.size(); ++ka) {
      for (std::size_t kb = 0; kb < vars.size(); ++kb) {
        const int a = vars[ka], b = vars[kb];
        if (a > b) continue;
        const auto& rb = block_rows[b];
        const int start = block_start[b][std::lower_bound(rb.begin(), rb.end(), a) - rb.begin()];
        const int ob = ordering.offset_at(b);
        for (int c = 0; c < dims[b]; ++c) {
          const int rows = a == b ? c + 1 : dims[a];
          for (int r = 0; r < rows; ++r) positions_.push_back(outer[ob + c] + start + r);
        }
      }
    }
  }
  factor_begin_.push_back(positions_.size());
}

LinearSystem Linearizer::linearize(const Values& values) const {
  LinearSystem sys;
  sys.H = pattern_;
  double* h = sys.H.valuePtr();
  std::fill(h, h + sys.H.nonZeros(), 0.0);
  sys.g = Eigen::VectorXd::Zero(ordering_.dim());
  std::vector<Eigen::MatrixXd> J;
  Eigen::MatrixXd Hab;
  for (std::size_t fi = 0; fi < graph_.size(); ++fi) {
    const Factor& f = *graph_.factors()[fi];
    Eigen::VectorXd r = f.evaluate_error(values, &J);
    f.noise().whiten(r);
    const double norm = r.norm();
    const double w = f.noise().robust_sqrt_weight(norm);
    sys.cost += f.noise().loss_value(norm);
    r *= w;
    for (Eigen::MatrixXd& Jk : J) {
      f.noise().whiten(Jk);
      if (w != 1.0) Jk *= w;
    }
    const auto& off = offsets_[fi];
    const int* pos = positions_.data() + factor_begin_[fi];
    for (std::size_t a = 0; a < J.size(); ++a) {
      sys.g.segment(off[a], J[a].cols()).noalias() += J[a].transpose() * r;
      for (std::size_t b = 0; b < J.size(); ++b) {
        if (off[a] > off[b]) continue;
        Hab.noalias() = J[a].transpose() * J[b];
        const bool diagonal = off[a] == off[b];
        for (Eigen::Index c = 0; c < Hab.cols(); ++c) {
          const Eigen::Index rows = diagonal ? c + 1 : Hab.rows();
          for (Eigen::Index rr = 0; rr < rows; ++rr) h[*pos++] += Hab(rr, c);
        }
      }
    }
  }
  return sys;
}

void Linearizer::add_to_diagonal(SparseMatrix& H, double lambda) const {
  double* h = H.valuePtr();
  for (int p : diagonal_) h[p] += lambda;
}

LinearSystem linearize(const FactorGraph& graph, const Values& values, const Ordering& ordering) {
  return Linearizer(graph, ordering).linearize(values);
}

}  // namespace cobsp::graph
