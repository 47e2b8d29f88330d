// Exact marginalisation: after removing the first ten keyframes of the
// small_case graph (at its MAP), the remaining variables' marginals equal
// the full graph's, and the MAP is still a minimum.
#include "graph/marginalization.hpp"

#include <gtest/gtest.h>

#include "factor_testing.hpp"
#include "graph/batch_solver.hpp"
#include "graph/factors.hpp"
#include "io/reference_case.hpp"
#include "reference_data.hpp"

namespace cobsp::graph {
namespace {

struct Fixture {
  io::ReferenceCase rc;
  Values map;
};

const Fixture& small_case_at_map() {
  static Fixture f = [] {
    auto rc = io::load_reference_case(testing::reference_dir() + "/small_case");
    if (!rc) std::abort();
    Fixture x{std::move(rc).value(), {}};
    x.map = x.rc.initial;
    SolverOptions o;
    o.relative_tolerance = o.absolute_tolerance = 1e-16;
    (void)solve(x.rc.graph, x.map, o);
    return x;
  }();
  return f;
}

std::set<Key> first_keyframes(int n) {
  std::set<Key> keys;
  for (int k = 0; k < n; ++k) {
    keys.insert(Key::nav_state(1, k));
    keys.insert(Key::calibration(1, k));
  }
  return keys;
}

TEST(Marginalization, RemainingMarginalsAreExact) {
  const Fixture& f = small_case_at_map();
  auto m = marginalize(f.rc.graph, f.map, first_keyframes(10));
  ASSERT_TRUE(m) << m.status().to_string();
  EXPECT_GT(m->removed_factors, 0u);
  EXPECT_FALSE(m->values.contains(Key::nav_state(1, 3)));
  const std::vector<Key> keys = {Key::nav_state(1, 29), Key::calibration(1, 29),
                                 Key::nav_state(1, 10)};
  const Eigen::MatrixXd full = Marginals::compute(f.rc.graph, f.map)->joint(keys);
  auto reduced = Marginals::compute(m->graph, m->values);
  ASSERT_TRUE(reduced) << reduced.status().to_string();
  EXPECT_LT(testing::relative_error(reduced->joint(keys), full), 1e-8);
  // The MAP of the full graph is still the reduced graph's minimum.
  const LinearSystem sys = linearize(m->graph, m->values, Ordering::of(m->values));
  SparseCholesky c;
  ASSERT_TRUE(c.factorize(sys.H));
  EXPECT_LT(0.5 * sys.g.dot(c.solve(sys.g)), 1e-12);
  // Re-solving from the MAP leaves it where it is.
  Values again = m->values;
  SolverOptions o;
  o.relative_tolerance = o.absolute_tolerance = 1e-16;
  (void)solve(m->graph, again, o);
  EXPECT_LT((again.get<NavState>(Key::nav_state(1, 29)).p_WB -
             f.map.get<NavState>(Key::nav_state(1, 29)).p_WB)
                .norm(),
            1e-8);
}

TEST(Marginalization, PriorFactorJacobians) {
  const Fixture& f = small_case_at_map();
  auto m = marginalize(f.rc.graph, f.map, first_keyframes(5));
  ASSERT_TRUE(m);
  const Factor& prior = *m->graph.factors().back();
  ASSERT_NE(dynamic_cast<const LinearizedPriorFactor*>(&prior), nullptr);
  // Away from the linearisation point, so the rotation terms matter.
  Values moved = m->values;
  for (Key k : prior.keys()) {
    std::visit(
        [&](const auto& x) {
          using T = std::decay_t<decltype(x)>;
          typename T::Tangent d;
          for (int i = 0; i < T::kDim; ++i) d(i) = 0.01 * (i + 1);
          moved.insert_or_assign(k, x.retract(d));
        },
        m->values.at(k));
  }
  EXPECT_TRUE(testing::factor_jacobians_match(prior, moved, 1e-7, 1e-6));
}

TEST(Marginalization, UnconstrainedBlockIsRefused) {
  FactorGraph g;
  g.emplace<VelocityPriorFactor>(Key::nav_state(1, 0), geometry::Vector3(1, 0, 0),
                                 NoiseModel::isotropic(3, 0.1));
  Values v;
  v.insert_or_assign(Key::nav_state(1, 0), NavState{});
  auto m = marginalize(g, v, {Key::nav_state(1, 0)});
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().message().find("not constrained"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::graph
