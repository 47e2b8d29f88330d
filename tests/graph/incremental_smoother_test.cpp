// The incremental smoother against exact references: fed the reference
// graphs keyframe by keyframe, its factor is that of the system linearised
// at its own linearisation point (marginals and step equal dense algebra),
// and after convergence its estimate is the batch solution.
#include "graph/incremental_smoother.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdlib>
#include <limits>
#include <map>
#include <random>
#include <set>

#include "graph/batch_solver.hpp"
#include "graph/keyframe_updates.hpp"
#include "io/reference_case.hpp"
#include "reference_data.hpp"
#include "tight_solver.hpp"

namespace cobsp::graph {
namespace {

// Values start from `initial_source` (e.g. the batch solution) moved by a
// deterministic offset per key, as a good predictor would place them.
Variable perturbed(Key key, const Variable& value, double scale) {
  std::mt19937 g(static_cast<unsigned>(key.raw() ^ (key.raw() >> 32)));
  std::uniform_real_distribution<double> u(-scale, scale);
  return std::visit(
      [&](const auto& x) -> Variable {
        using T = std::decay_t<decltype(x)>;
        typename T::Tangent d = T::Tangent::NullaryExpr([&] { return u(g); });
        if constexpr (std::is_same_v<T, NavState>) d.template tail<3>() *= 0.05;  // rad
        if constexpr (std::is_same_v<T, ImuCalibration>) d *= 0.01;               // drift, bias
        return x.retract(d);
      },
      value);
}

// The reference graph per keyframe (graph/keyframe_updates.hpp), its new
// variables starting from `source` perturbed by up to `scale`.
std::vector<KeyframeUpdate> keyframe_updates(const io::ReferenceCase& rc, const Values& source,
                                             double scale) {
  std::vector<KeyframeUpdate> updates = graph::keyframe_updates(rc.graph, source);
  for (KeyframeUpdate& u : updates) {
    Values moved;
    for (const auto& [key, value] : u.values)
      moved.insert_or_assign(key, perturbed(key, value, scale));
    u.values = std::move(moved);
  }
  return updates;
}

// Largest difference of two estimates in tangent units (m, m/s, rad, ...).
double max_difference(const Values& a, const Values& b) {
  double worst = 0.0;
  for (const auto& [key, value] : a) {
    std::visit(
        [&](const auto& x) {
          using T = std::decay_t<decltype(x)>;
          worst = std::max(worst, x.local(b.get<T>(key)).cwiseAbs().maxCoeff());
        },
        value);
  }
  return worst;
}

io::ReferenceCase load(const std::string& name) {
  auto rc = io::load_reference_case(testing::reference_dir() + "/" + name);
  EXPECT_TRUE(rc) << rc.status().to_string();
  return std::move(rc).value();
}

struct Fed {
  int incremental_updates = 0;  // without a batch step
  int swaps = 0;
  int row_updates = 0;
};

Fed feed(IncrementalSmoother& smoother, const io::ReferenceCase& rc, const Values& source) {
  Fed fed;
  for (const KeyframeUpdate& u : keyframe_updates(rc, source, 0.05)) {
    auto s = smoother.update(u.factors, u.values);
    EXPECT_TRUE(s) << s.status().to_string();
    if (!s) break;
    if (!s->batch_step) ++fed.incremental_updates;
    if (std::getenv("COBSP_VERBOSE")) {
      std::printf("update: +%d factors +%d vars, relinearized %d, swapped %d, batch %d, %.3f ms\n",
                  s->new_factors, s->new_variables, s->relinearized_variables, s->swapped_factors,
                  s->batch_step, 1e3 * s->seconds);
    }
    fed.swaps += s->swapped_factors;
    fed.row_updates += s->new_variables;
  }
  EXPECT_EQ(smoother.graph().size(), rc.graph.size());
  return fed;
}

class IncrementalSmootherOnReference : public ::testing::TestWithParam<const char*> {};

TEST_P(IncrementalSmootherOnReference, ConvergesToTheBatchSolution) {
  const io::ReferenceCase rc = load(GetParam());
  Values batch = rc.initial;
  const SolveSummary summary = solve(rc.graph, batch, testing::tight_solver());
  ASSERT_TRUE(summary.ok()) << summary.message;
  // On these short cases every keyframe still moves the whole trajectory
  // beyond the thresholds, so most updates are batch steps; the incremental
  // paths are exercised below and on the long raw scenario.
  IncrementalSmoother smoother;
  const Fed fed = feed(smoother, rc, batch);
  const double before = max_difference(smoother.estimate(), batch);
  auto c = smoother.converge();
  ASSERT_TRUE(c) << c.status().to_string();
  const Values incremental = smoother.estimate();
  EXPECT_LT(max_difference(incremental, batch), 1e-6) << "before converge(): " << before;
  EXPECT_NEAR(rc.graph.cost(incremental), summary.final_cost, 1e-9 * summary.final_cost);
  std::printf(
      "%s: %d of %u keyframes incremental, %d factors swapped; before converge() %.3g, "
      "after %.3g (tangent units)\n",
      GetParam(), fed.incremental_updates, rc.last_keyframe + 1, fed.swaps, before,
      max_difference(incremental, batch));
}

// With swaps never turned into batch steps and a small reserve, every
// mechanism runs: new variables entering reserved rows, rank-k updates, factor swaps (update +
// downdate) and re-orderings. The factor must still be exactly that of the
// system linearised at the smoother's linearisation point.
TEST_P(IncrementalSmootherOnReference, FactorIsThatOfItsLinearizedSystem) {
  const io::ReferenceCase rc = load(GetParam());
  Values batch = rc.initial;
  ASSERT_TRUE(solve(rc.graph, batch, testing::tight_solver()).ok());
  IncrementalOptions options;
  options.thresholds = RelinearizationThresholds::all(1e-4);
  options.relinearize_every = 1;
  options.reserve_dims = 120;
  options.batch_fraction = 1.0;
  IncrementalSmoother smoother(options);
  const Fed fed = feed(smoother, rc, batch);
  EXPECT_GT(fed.swaps, 0);
  EXPECT_GT(smoother.batch_steps(), 1);
  EXPECT_GT(fed.incremental_updates, 0);

  const Values& lin = smoother.linearization_point();
  const Ordering ordering = Ordering::of(lin);
  const LinearSystem sys = linearize(rc.graph, lin, ordering);
  const Eigen::MatrixXd H = Eigen::MatrixXd(sys.H).selfadjointView<Eigen::Upper>();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  const Eigen::MatrixXd inverse = ldlt.solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
  // Marginals: the newest states of every robot and a few landmarks.
  std::vector<Key> keys;
  for (std::uint32_t r : rc.robots) {
    keys.push_back(Key::nav_state(r, rc.last_keyframe));
    keys.push_back(Key::calibration(r, rc.last_keyframe));
    keys.push_back(Key::nav_state(r, 0));
  }
  for (Key k : ordering.keys()) {
    if (k.kind() == VariableKind::kLandmark && keys.size() < 3 * rc.robots.size() + 3) {
      keys.push_back(k);
    }
  }
  std::vector<int> rows;
  for (Key k : keys)
    for (int i = 0; i < dim_of(k.kind()); ++i) rows.push_back(ordering.offset(k) + i);
  Eigen::MatrixXd expected(rows.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows.size(); ++j) expected(i, j) = inverse(rows[i], rows[j]);
  auto marginal = smoother.joint_marginal(keys);
  ASSERT_TRUE(marginal) << marginal.status().to_string();
  const double rel = (*marginal - expected).norm() / expected.norm();
  auto fresh = Marginals::compute(rc.graph, lin);
  ASSERT_TRUE(fresh);
  const double fresh_rel = (fresh->joint(keys) - expected).norm() / expected.norm();
  std::printf("fresh factor vs dense: %.2e, incremental vs fresh %.2e\n", fresh_rel,
              (fresh->joint(keys) - *marginal).norm() / expected.norm());
  // The dense reference itself carries the conditioning error of these stiff
  // graphs (1e-5 m known-landmark priors): measured fresh CHOLMOD factor vs
  // dense 7e-9 (small) and 5.9e-7 (two robots). Swaps add their rounding.
  EXPECT_LT(rel, 1e-8 + 10 * fresh_rel) << "joint marginal of " << keys.size() << " variables";
  // The step: estimate = lin (+) (-H^-1 g).
  Values stepped = lin;
  const Eigen::VectorXd delta = ldlt.solve(Eigen::VectorXd(-sys.g));
  for (Key k : ordering.keys()) stepped.retract_in_place(k, delta.data() + ordering.offset(k));
  EXPECT_LT(max_difference(smoother.estimate(), stepped), 1e-8 * std::max(1.0, delta.norm()));
  std::printf("%s: %d swaps, %d batch steps, marginal relative error %.2e\n", GetParam(), fed.swaps,
              smoother.batch_steps(), rel);
}

TEST(IncrementalOptions, InvalidOptionsAreNamed) {
  const auto message = [](auto change) {
    IncrementalOptions o;
    change(o);
    return o.validate().message();
  };
  EXPECT_TRUE(IncrementalOptions{}.validate());
  EXPECT_NE(message([](IncrementalOptions& o) {
              o.recent_updates_last = -1;
            }).find("recent_updates_last"),
            std::string::npos);
  EXPECT_NE(message([](IncrementalOptions& o) { o.reserve_dims = 0; }).find("reserve_dims"),
            std::string::npos);
  EXPECT_NE(message([](IncrementalOptions& o) {
              o.thresholds.bias = NAN;
            }).find("RelinearizationThresholds"),
            std::string::npos);
  // Refused at update, with nothing changed.
  IncrementalOptions bad;
  bad.recent_updates_last = -3;
  IncrementalSmoother smoother(bad);
  EXPECT_FALSE(smoother.update({}, {}));
  EXPECT_EQ(smoother.graph().size(), 0u);
}

// A keyframe whose new landmarks start at 1% of their distance from the
// camera: undamped Gauss-Newton from there crawls (five steps leave it tens
// of metres off). The smoother iterates, then falls back to
// Levenberg-Marquardt, and the update ends at the batch solution of the
// graph so far; a single undamped step (iteration off) does not.
TEST(IncrementalSmoother, BadInitialValueFallsBackToLevenbergMarquardt) {
  const io::ReferenceCase rc = load("small_case");
  Values batch = rc.initial;
  ASSERT_TRUE(solve(rc.graph, batch, testing::tight_solver()).ok());
  std::vector<KeyframeUpdate> updates = keyframe_updates(rc, batch, 0.05);
  const int k_bad = 12;
  KeyframeUpdate& bad = updates[k_bad];
  Eigen::Vector3d p_WB = Eigen::Vector3d::Zero();
  for (const auto& [key, value] : bad.values) {
    if (key.kind() == VariableKind::kNavState) p_WB = batch.get<NavState>(key).p_WB;
  }
  int moved_landmarks = 0;
  Values moved = bad.values;
  for (const auto& [key, value] : bad.values) {
    if (key.kind() != VariableKind::kLandmark) continue;
    moved.insert_or_assign(key, Point3{p_WB + 0.01 * (batch.get<Point3>(key).p_W - p_WB)});
    ++moved_landmarks;
  }
  bad.values = std::move(moved);
  ASSERT_GT(moved_landmarks, 0);
  const auto run = [&](IncrementalOptions options) {
    options.relinearize_every = 1;
    IncrementalSmoother smoother(options);
    for (int k = 0; k <= k_bad; ++k) {
      auto s = smoother.update(updates[k].factors, updates[k].values);
      EXPECT_TRUE(s) << "update " << k << ": " << s.status().to_string();
    }
    FactorGraph so_far;
    for (const FactorPtr& f : smoother.graph().factors()) so_far.add(f);
    Values expected;  // from the full batch solution, restricted
    for (const auto& [key, value] : smoother.estimate())
      expected.insert_or_assign(key, batch.at(key));
    EXPECT_TRUE(solve(so_far, expected, testing::tight_solver()).ok());
    return std::make_pair(smoother.damped_solves(), max_difference(smoother.estimate(), expected));
  };
  const auto [damped, difference] = run({});
  IncrementalOptions undamped;
  undamped.iterate_above = std::numeric_limits<double>::infinity();  // one step, never iterate
  const auto [none, undamped_difference] = run(undamped);
  std::printf(
      "bad initial landmarks: %d damped solve(s), %.2e from the batch solution; one "
      "undamped step: %.2f\n",
      damped, difference, undamped_difference);
  EXPECT_GE(damped, 1);
  EXPECT_LT(difference, 1e-6);
  EXPECT_EQ(none, 0);
  EXPECT_GT(undamped_difference, 1.0) << "the case must be hard for Gauss-Newton";
}

// After every update the step is only half solved (forward); asking for one
// variable back-substitutes its path to the root alone. Those estimates,
// taken before anything completes the whole step, equal the linearised
// system's step solved densely.
TEST_P(IncrementalSmootherOnReference, OneVariablesEstimateIsThatOfTheWholeStep) {
  const io::ReferenceCase rc = load(GetParam());
  Values batch = rc.initial;
  ASSERT_TRUE(solve(rc.graph, batch, testing::tight_solver()).ok());
  IncrementalOptions options;
  options.relinearize_every = 3;  // checks, swaps and plain updates
  IncrementalSmoother smoother(options);
  double worst = 0, worst_whole = 0;
  int compared = 0;
  for (const KeyframeUpdate& u : keyframe_updates(rc, batch, 0.05)) {
    auto s = smoother.update(u.factors, u.values);
    ASSERT_TRUE(s) << s.status().to_string();
    std::vector<Key> asked;
    for (const auto& [key, value] : u.values) asked.push_back(key);
    asked.push_back(smoother.linearization_point().begin()->first);  // an old one
    std::vector<Variable> one;
    for (Key k : asked) one.push_back(smoother.estimate(k));
    const Values whole = smoother.estimate();  // completes the step
    const Values& lin = smoother.linearization_point();
    const Ordering ordering = Ordering::of(lin);
    const LinearSystem sys = linearize(smoother.graph(), lin, ordering);
    const Eigen::MatrixXd H = Eigen::MatrixXd(sys.H).selfadjointView<Eigen::Upper>();
    const Eigen::VectorXd delta = H.ldlt().solve(Eigen::VectorXd(-sys.g));
    for (std::size_t i = 0; i < asked.size(); ++i) {
      std::visit(
          [&](const auto& x) {
            using T = std::decay_t<decltype(x)>;
            const T expected = lin.get<T>(asked[i]).retract(
                Eigen::Map<const typename T::Tangent>(delta.data() + ordering.offset(asked[i])));
            worst = std::max(worst,
                             x.local(expected).cwiseAbs().maxCoeff() / std::max(1.0, delta.norm()));
            worst_whole =
                std::max(worst_whole, x.local(whole.get<T>(asked[i])).cwiseAbs().maxCoeff());
          },
          one[i]);
      ++compared;
    }
  }
  std::printf(
      "%s: %d estimates of single variables, worst %.2e against the dense step, %.2e against "
      "the whole step\n",
      GetParam(), compared, worst, worst_whole);
  EXPECT_GT(compared, 0);
  // The same arithmetic as the whole back-substitution (exactly equal).
  // Against the dense step: the conditioning of these graphs (1e-5 m known
  // landmarks) and the gradient the updates accumulate; CHOLMOD's whole
  // solve, before the two halves, measured 1.8e-8 / 3.8e-8 here.
  EXPECT_LT(worst_whole, 1e-14);
  EXPECT_LT(worst, 1e-7);
}

INSTANTIATE_TEST_SUITE_P(Reference, IncrementalSmootherOnReference,
                         ::testing::Values("small_case", "two_robot_case"));

TEST(IncrementalSmoother, BadUpdatesAreRefusedAndLoseNothing) {
  const io::ReferenceCase rc = load("small_case");
  std::vector<KeyframeUpdate> updates = keyframe_updates(rc, rc.initial, 0.0);
  IncrementalSmoother smoother;
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(smoother.update(updates[k].factors, updates[k].values));
  const Values before = smoother.estimate();
  const std::size_t factors = smoother.graph().size();

  Values orphan;
  orphan.insert_or_assign(Key::landmark(999999), Point3{Eigen::Vector3d(1, 2, 3)});
  auto s = smoother.update({}, orphan);
  ASSERT_FALSE(s);
  EXPECT_NE(s.status().message().find("l999999 has no factor"), std::string::npos)
      << s.status().message();

  s = smoother.update(updates[11].factors, updates[11].values);  // skips keyframe 10
  ASSERT_FALSE(s);
  EXPECT_NE(s.status().message().find("which has no value"), std::string::npos)
      << s.status().message();

  // A landmark seen once: its depth is unconstrained.
  FactorPtr single;
  for (const FactorPtr& f : updates[10].factors) {
    if (f->keys().size() == 2 && f->keys()[1].kind() == VariableKind::kLandmark &&
        !before.contains(f->keys()[1])) {
      single = f;
      break;
    }
  }
  ASSERT_NE(single, nullptr);
  Values lone;
  lone.insert_or_assign(single->keys()[1], rc.initial.at(single->keys()[1]));
  FactorPtr first;  // the IMU factor: brings x10, c10
  for (const FactorPtr& f : updates[10].factors) {
    if (f->keys().size() == 4) first = f;
  }
  ASSERT_NE(first, nullptr);
  Values with_state = lone;
  for (Key k : first->keys()) {
    if (!before.contains(k)) with_state.insert_or_assign(k, rc.initial.at(k));
  }
  s = smoother.update({first, single}, with_state);
  ASSERT_FALSE(s) << "a singular system must be refused";
  EXPECT_NE(s.status().message().find("singular or ill-posed at variable"), std::string::npos)
      << s.status().message();

  EXPECT_EQ(smoother.graph().size(), factors);
  EXPECT_EQ(smoother.linearization_point().size(), before.size());
  EXPECT_LT(max_difference(smoother.linearization_point(), before), 1e-12)
      << "the estimate before the refused updates is kept as the linearisation point";
  // And it goes on.
  ASSERT_TRUE(smoother.update(updates[10].factors, updates[10].values));

  // The same refusal while the last step is only half solved (nothing asked
  // for the whole of it, as in an estimator that reads its newest state): the
  // refused update modified the factor before it failed, so the smoother
  // goes back to the linearisation point before it.
  IncrementalSmoother half;
  for (int k = 0; k < 10; ++k) ASSERT_TRUE(half.update(updates[k].factors, updates[k].values));
  const Values lin_before = half.linearization_point();
  (void)half.estimate(Key::nav_state(rc.robots.front(), 9));
  s = half.update({first, single}, with_state);
  ASSERT_FALSE(s) << "a singular system must be refused";
  EXPECT_NE(s.status().message().find("singular or ill-posed at variable"), std::string::npos)
      << s.status().message();
  EXPECT_EQ(half.graph().size(), factors);
  EXPECT_LT(max_difference(half.linearization_point(), lin_before), 1e-12);
  ASSERT_TRUE(half.update(updates[10].factors, updates[10].values));
  ASSERT_TRUE(half.converge());
  ASSERT_TRUE(smoother.converge());
  EXPECT_LT(max_difference(half.estimate(), smoother.estimate()), 1e-6)
      << "the same graph, converged from another linearisation point";
}

}  // namespace
}  // namespace cobsp::graph
