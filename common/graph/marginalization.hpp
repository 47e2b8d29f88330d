// Exact marginalisation (Schur complement) of variables out of a factor
// graph, for fixed-lag smoothing: the factors touching the removed
// variables are linearised at the current values and replaced by one dense
// Gaussian factor on their other variables (the separator). At that
// linearisation point the remaining variables' marginals, gradient and
// Hessian are exactly those of the full graph.
#pragma once

#include <set>

#include "graph/factor_graph.hpp"

namespace cobsp::graph {

// 0.5 |R local(x0, x) + r|^2 over the separator keys, linearised at x0.
class LinearizedPriorFactor final : public Factor {
 public:
  LinearizedPriorFactor(std::vector<Key> keys, Values x0, Eigen::MatrixXd R, Eigen::VectorXd r);
  Eigen::VectorXd evaluate_error(const Values& v, std::vector<Eigen::MatrixXd>* J) const override;

 private:
  Values x0_;
  Eigen::MatrixXd R_;
  Eigen::VectorXd r_;
  std::vector<int> offsets_;
};

struct MarginalizationResult {
  FactorGraph graph;  // the kept factors and the new prior
  Values values;      // without the removed variables
  std::size_t removed_factors = 0;
  std::vector<Key> separator;
};

// Removes `keys` (and every factor touching them) from graph and values,
// adding the equivalent linearised prior on the separator. Fails with a
// message if the removed block is singular.
Result<MarginalizationResult> marginalize(const FactorGraph& graph, const Values& values,
                                          const std::set<Key>& keys);

}  // namespace cobsp::graph
