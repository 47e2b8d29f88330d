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

Key Ordering::key_at(int i) const {
  const auto it = std::upper_bound(offsets_.begin(), offsets_.end(), i);
  COBSP_CHECK(it != offsets_.begin(), "index in range");
  return keys_[static_cast<std::size_t>(it - offsets_.begin() - 1)];
}

LinearSystem linearize(const FactorGraph& graph, const Values& values,
                       const Ordering& ordering) {
  LinearSystem sys;
  sys.g = Eigen::VectorXd::Zero(ordering.dim());
  std::vector<Eigen::Triplet<double, int>> triplets;
  std::vector<Eigen::MatrixXd> J;
  std::vector<int> offsets;
  for (const FactorPtr& f : graph.factors()) {
    Eigen::VectorXd r = f->evaluate_error(values, &J);
    const Eigen::MatrixXd& R = f->noise().sqrt_information();
    r = R * r;
    const double w = f->noise().robust_sqrt_weight(r.norm());
    sys.cost += f->noise().loss_value(r.norm());
    r *= w;
    offsets.clear();
    for (std::size_t k = 0; k < J.size(); ++k) {
      J[k] = w * (R * J[k]);
      offsets.push_back(ordering.offset(f->keys()[k]));
    }
    for (std::size_t a = 0; a < J.size(); ++a) {
      sys.g.segment(offsets[a], J[a].cols()) += J[a].transpose() * r;
      for (std::size_t b = 0; b < J.size(); ++b) {
        // Upper triangle of H: block (a, b) with offset_a <= offset_b.
        if (offsets[a] > offsets[b]) continue;
        const Eigen::MatrixXd Hab = J[a].transpose() * J[b];
        for (Eigen::Index c = 0; c < Hab.cols(); ++c) {
          for (Eigen::Index rr = 0; rr < Hab.rows(); ++rr) {
            const int row = offsets[a] + static_cast<int>(rr);
            const int col = offsets[b] + static_cast<int>(c);
            if (row <= col) triplets.emplace_back(row, col, Hab(rr, c));
          }
        }
      }
    }
  }
  // The diagonal is always in the pattern (damping is added there).
  for (int i = 0; i < ordering.dim(); ++i) triplets.emplace_back(i, i, 0.0);
  sys.H.resize(ordering.dim(), ordering.dim());
  sys.H.setFromTriplets(triplets.begin(), triplets.end());
  sys.H.makeCompressed();
  return sys;
}

}  // namespace cobsp::graph
