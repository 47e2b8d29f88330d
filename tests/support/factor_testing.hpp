// Checks every Jacobian block of a factor against central differences in
// the tangent space of each of its keys (GTSAM's EXPECT_CORRECT_FACTOR_JACOBIANS).
#pragma once

#include "graph/factor.hpp"
#include "numerical_derivative.hpp"

namespace cobsp::testing {

inline ::testing::AssertionResult factor_jacobians_match(const graph::Factor& factor,
                                                         const graph::Values& values,
                                                         double tolerance = 1e-6,
                                                         double step = 1e-6) {
  std::vector<Eigen::MatrixXd> analytic;
  const Eigen::VectorXd e = factor.evaluate_error(values, &analytic);
  if (analytic.size() != factor.keys().size()) {
    return ::testing::AssertionFailure() << "expected one Jacobian per key";
  }
  for (std::size_t k = 0; k < factor.keys().size(); ++k) {
    const graph::Key key = factor.keys()[k];
    const Eigen::MatrixXd numerical = std::visit(
        [&](const auto& x) {
          using T = std::decay_t<decltype(x)>;
          const auto f = [&](const T& y) -> Eigen::VectorXd {
            graph::Values changed = values;
            changed.insert_or_assign(key, y);
            return factor.evaluate_error(changed, nullptr);
          };
          return numerical_jacobian(f, x, step);
        },
        values.at(key));
    if (auto r = jacobians_match(analytic[k], numerical, tolerance); !r) {
      return r << "\n(Jacobian w.r.t. " << key.str() << ", residual " << e.transpose() << ")";
    }
  }
  return ::testing::AssertionSuccess();
}

}  // namespace cobsp::testing
