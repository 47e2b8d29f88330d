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
  int dim() const { return dim_; }
  const std::vector<Key>& keys() const { return keys_; }
  // The key whose block holds scalar index i.
  Key key_at(int i) const;

 private:
  std::vector<Key> keys_;
  std::vector<int> offsets_;
  std::unordered_map<Key, int, KeyHash> index_;
  int dim_ = 0;
};

struct LinearSystem {
  SparseMatrix H;       // upper triangle, compressed
  Eigen::VectorXd g;    // J^T r
  double cost = 0.0;    // at the linearisation point
};

LinearSystem linearize(const FactorGraph& graph, const Values& values,
                       const Ordering& ordering);

}  // namespace cobsp::graph
