// A factor graph, the ordering of its variables, and its linearisation into
// the normal equations H d = -g (H = J^T J, g = J^T r of the whitened
// residuals r and Jacobians J).
#pragma once

#include <map>
#include <vector>

#include "graph/factor.hpp"
#include "graph/sparse_cholesky.hpp"

namespace cobsp::graph {

class FactorGraph {
 public:
  void add(FactorPtr factor) { factors_.push_back(std::move(factor)); }
  template <class F, class... Args>
  void emplace(Args&&... args) {
    factors_.push_back(std::make_shared<const F>(std::forward<Args>(args)...));
  }
  // Replaces factor i (e.g. an IMU factor re-integrated with a new bias).
  void replace(std::size_t i, FactorPtr factor) {
    COBSP_CHECK(i < factors_.size(), "factor index in range");
    factors_[i] = std::move(factor);
  }
  // Replaces the factor `old` (by identity); false if it is not in the graph.
  bool replace(const FactorPtr& old, FactorPtr factor) {
    for (FactorPtr& f : factors_) {
      if (f == old) {
        f = std::move(factor);
        return true;
      }
    }
    return false;
  }
  const std::vector<FactorPtr>& factors() const { return factors_; }
  std::size_t size() const { return factors_.size(); }
  // 0.5 sum |R e|^2 (or the robust losses): GTSAM's graph error.
  double cost(const Values& values) const;
  // Every factor's keys exist in values, with the right type.
  Status check_keys(const Values& values) const;

 private:
  std::vector<FactorPtr> factors_;
};

// Variable order in the linear system: sorted keys (robot, kind, index).
class Ordering {
 public:
  static Ordering of(const Values& values);
  int offset(Key key) const;  // COBSP_CHECK: present
  int index(Key key) const;   // position of the key in keys()
  int offset_at(int index) const { return offsets_[index]; }
  int dim() const { return dim_; }
  const std::vector<Key>& keys() const& { return keys_; }
  // From a temporary (Ordering::of(v).keys()): a copy, not a dangling view.
  std::vector<Key> keys() && { return std::move(keys_); }
  // The key whose block holds scalar index i.
  Key key_at(int i) const;

 private:
  std::vector<Key> keys_;
  std::vector<int> offsets_;
  std::unordered_map<Key, int, KeyHash> index_;
  int dim_ = 0;
};

struct LinearSystem {
  SparseMatrix H;     // upper triangle, compressed
  Eigen::VectorXd g;  // J^T r
  double cost = 0.0;  // at the linearisation point
};

// Linearises one graph in one ordering repeatedly: the sparsity pattern of
// H, and where each factor's blocks land in it, are computed once.
class Linearizer {
 public:
  Linearizer(const FactorGraph& graph, const Ordering& ordering);
  LinearSystem linearize(const Values& values) const;
  // H + lambda I in place (the diagonal is always in the pattern).
  void add_to_diagonal(SparseMatrix& H, double lambda) const;

 private:
  const FactorGraph& graph_;
  const Ordering& ordering_;
  SparseMatrix pattern_;
  std::vector<int> diagonal_;              // value index of (i, i)
  std::vector<std::size_t> factor_begin_;  // into positions_, per factor
  std::vector<int> positions_;             // value index per upper-block entry
  std::vector<std::vector<int>> offsets_;  // per factor, per key
};

LinearSystem linearize(const FactorGraph& graph, const Values& values, const Ordering& ordering);

}  // namespace cobsp::graph
