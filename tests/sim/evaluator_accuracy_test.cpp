// The fast candidate evaluator on E5 (the README's scenario) against the
// extended-precision reference, beside the naive evaluator: straight and
// via-region candidates for each robot at keyframe 0, where the straight
// ones dead-reckon 2 km (position variances of 5e4 m² next to 1e-5 m known
// landmarks). The information-form summaries of issue 20 were 20-250x worse
// than the naive evaluator in the accelerometer-bias traces here.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "cobsp_sim/closed_loop.hpp"
#include "planning/candidate_evaluator.hpp"
#include "planning/decision.hpp"

namespace cobsp::sim {
namespace {

// E5's full variant planned at `keyframe` (after the passive flight so far).
Result<std::unique_ptr<PlanningSnapshot>> e5_snapshot(int keyframe) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  if (!base) return base.status();
  auto variant = with_variant(*base, "full");
  if (!variant) return variant.status();
  return planning_snapshot(*variant, keyframe);
}

TEST(EvaluatorAccuracy, E5FastWithinItsRoundoffBoundOfTheReferenceAndNoWorseThanNaive) {
  auto snapshot = e5_snapshot(0);
  ASSERT_TRUE(snapshot) << snapshot.status().to_string();
  const PlanningSnapshot& s = **snapshot;
  const auto marginal = [&](const std::vector<graph::Key>& keys) {
    return s.team->joint_marginal(keys);
  };
  auto ev = planning::CandidateEvaluator::create(s.problem.candidates, s.robots, s.team->estimate(),
                                                 s.problem.future, marginal);
  ASSERT_TRUE(ev) << ev.status().to_string();
  // The other route: every combination on its whole boundary system.
  auto whole = planning::CandidateEvaluator::create(
      s.problem.candidates, s.robots, s.team->estimate(), s.problem.future, marginal, 1,
      planning::CandidateEvaluator::Route::kWholeSystem);
  ASSERT_TRUE(whole) << whole.status().to_string();
  ASSERT_EQ(ev->candidate_count(0), 20u);
  ASSERT_EQ(ev->candidate_count(1), 20u);
  constexpr double kUnit = std::numeric_limits<double>::epsilon() / 2;
  const graph::Values current = s.team->estimate();
  // Candidates 0 (straight) and 12 (via the known region) of each robot.
  for (const auto& [a, b] :
       {std::pair<std::size_t, std::size_t>{0, 0}, {0, 12}, {12, 0}, {12, 12}}) {
    const std::vector<const planning::CandidatePath*> paths = {&ev->candidate(0, a),
                                                               &ev->candidate(1, b)};
    auto fast = ev->final_covariance({a, b});
    auto fast_whole = whole->final_covariance({a, b});
    auto naive = planning::naive_final_covariance(s.team->graph(), current, paths, s.robots,
                                                  s.problem.future);
    auto reference =
        planning::reference_final_covariance(marginal, current, paths, s.robots, s.problem.future);
    ASSERT_TRUE(fast && fast_whole && naive && reference);
    EXPECT_TRUE(fast->conditional) << a << ", " << b;  // E5's relative poses fit them
    double e_fast = 0, e_whole = 0, e_naive = 0;
    for (int r = 0; r < 2; ++r) {
      for (int o : {0, 9, 12}) {  // position, gyro drift, accelerometer bias
        const auto trace = [&](const Eigen::MatrixXd& P) {
          return P.block<3, 3>(15 * r + o, 15 * r + o).trace();
        };
        const double t = trace(*reference);
        e_fast = std::max(e_fast, std::abs(trace(fast->covariance) - t) / t);
        e_whole = std::max(e_whole, std::abs(trace(fast_whole->covariance) - t) / t);
        e_naive = std::max(e_naive, std::abs(trace(*naive) - t) / t);
      }
    }
    std::printf(
        "combination (%zu, %zu): kappa %.1e; worst trace error: fast %.1e (bound %.1e; on the "
        "whole boundary system %.1e), naive %.1e\n",
        a, b, fast->condition, e_fast, 10 * fast->condition * kUnit, e_whole, e_naive);
    EXPECT_LE(e_fast, 10 * fast->condition * kUnit) << a << ", " << b;
    EXPECT_LE(e_fast, 3 * e_naive) << a << ", " << b;
    EXPECT_LE(e_whole, 10 * fast_whole->condition * kUnit) << a << ", " << b;
    EXPECT_LE(e_whole, 3 * e_naive) << a << ", " << b;
  }
}

// A new evaluator of a snapshot's problem (its summaries made on need).
planning::CandidateEvaluator fresh_evaluator(const PlanningSnapshot& s) {
  const auto marginal = [&](const std::vector<graph::Key>& keys) {
    return s.team->joint_marginal(keys);
  };
  auto ev = planning::CandidateEvaluator::create(s.problem.candidates, s.robots, s.team->estimate(),
                                                 s.problem.future, marginal);
  EXPECT_TRUE(ev) << ev.status().to_string();
  return std::move(*ev);
}

// The scenario's decision options, no time limit to hit.
planning::DecisionOptions decision_options(const PlanningSnapshot& s) {
  planning::DecisionOptions options;
  options.objective = s.scenario.planning.objective;
  options.time_limit = 3600;  // s
  return options;
}

// E5 at keyframe 60 (after the passive flight so far), BSP-MR: the
// certified search on traces at zero, with and without the candidates' own
// lower bounds, makes exhaustive search's plan, and the own bounds leave
// fewer combinations to evaluate (212 without them, 41 with them and the
// known-map ones, when written).
TEST(E5Decision, OwnBoundsPruneEvaluationsAndKeepTheCertifiedPlan) {
  auto snapshot = e5_snapshot(60);
  ASSERT_TRUE(snapshot) << snapshot.status().to_string();
  const PlanningSnapshot& s = **snapshot;
  const auto fresh = [&] { return fresh_evaluator(s); };
  const planning::DecisionOptions options = decision_options(s);
  planning::DecisionOptions zero_only = options, exhaustive = options;
  zero_only.own_bounds_max_prior = 0;
  exhaustive.certified = false;
  const planning::CandidateEvaluator with_own = fresh(), without = fresh(), all = fresh();
  ASSERT_LE(with_own.prior_dimension(), options.own_bounds_max_prior);
  const auto method = planning::PlanningMethod::kBspMr;
  auto own = planning::plan(with_own, s.problem.members, method, options);
  auto zero = planning::plan(without, s.problem.members, method, zero_only);
  auto every = planning::plan(all, s.problem.members, method, exhaustive);
  ASSERT_TRUE(own && zero && every);
  for (const planning::TeamPlan* p : {&*own, &*zero}) {
    EXPECT_TRUE(p->search.certified) << p->search.message;
    EXPECT_EQ(p->search.bounds, "traces at zero");
    EXPECT_EQ(p->search.choice, every->search.choice);
    EXPECT_EQ(p->search.cost, every->search.cost);
  }
  EXPECT_EQ(every->search.evaluated, 400);
  EXPECT_LT(own->search.evaluated, zero->search.evaluated);
  EXPECT_LE(with_own.summaries_made(), without.summaries_made());
  std::printf(
      "E5 keyframe 60, BSP-MR: %ld evaluated with own bounds (%zu summarised), %ld "
      "without (%zu), of 400\n",
      own->search.evaluated, with_own.summaries_made(), zero->search.evaluated,
      without.summaries_made());
}

// E5 at keyframe 0, BSP-MR: the certified search on the candidates' own
// bounds. The known-map bounds (no summary) are the own bounds there
// (every landmark a candidate sees is seen by some candidate of the other
// robot or known a priori: the own bound's relaxation knows them too), so
// the routes through the known region (their traces the IMU's noise after
// it, which the noiseless bound drops) stay unsummarised unless an
// evaluation needs them (10 of 40 summarised against 22 without, when
// written); the plan is exhaustive search's.
TEST(E5Decision, KnownMapBoundsLeaveCandidatesUnsummarisedAndKeepTheCertifiedPlan) {
  auto snapshot = e5_snapshot(0);
  ASSERT_TRUE(snapshot) << snapshot.status().to_string();
  const PlanningSnapshot& s = **snapshot;
  const auto fresh = [&] { return fresh_evaluator(s); };
  const planning::DecisionOptions options = decision_options(s);
  planning::DecisionOptions without_known_map = options, exhaustive = options;
  without_known_map.known_map_bounds = false;
  exhaustive.certified = false;
  const planning::CandidateEvaluator with = fresh(), without = fresh(), all = fresh();
  const auto method = planning::PlanningMethod::kBspMr;
  auto known = planning::plan(with, s.problem.members, method, options);
  auto own = planning::plan(without, s.problem.members, method, without_known_map);
  auto every = planning::plan(all, s.problem.members, method, exhaustive);
  ASSERT_TRUE(known && own && every);
  for (const planning::TeamPlan* p : {&*known, &*own}) {
    EXPECT_TRUE(p->search.certified) << p->search.message;
    EXPECT_EQ(p->search.bounds, "own trace bounds");
    EXPECT_EQ(p->search.choice, every->search.choice);
    EXPECT_EQ(p->search.cost, every->search.cost);
  }
  EXPECT_GT(known->search.known_map_bounds, 0);
  EXPECT_EQ(own->search.known_map_bounds, 0);
  EXPECT_LT(with.summaries_made(), without.summaries_made());
  // The same bound both ways, to the rounding of their systems.
  constexpr double kUnit = std::numeric_limits<double>::epsilon() / 2;
  for (std::size_t r = 0; r < all.robot_count(); ++r) {
    for (std::size_t i = 0; i < all.candidate_count(r); ++i) {
      auto k = all.position_trace_known_map_lower_bound(r, i);
      auto o = all.position_trace_own_lower_bound(r, i);
      ASSERT_TRUE(k && o);
      EXPECT_NEAR(k->lower, o->lower,
                  10 * kUnit * std::max(k->lower_condition, o->lower_condition) * o->lower)
          << "robot #" << r << " candidate " << i;
    }
  }
  std::printf(
      "E5 keyframe 0, BSP-MR: %zu of 40 summarised with known-map bounds (%ld made, %ld "
      "evaluated), %zu without (%ld evaluated)\n",
      with.summaries_made(), known->search.known_map_bounds, known->search.evaluated,
      without.summaries_made(), own->search.evaluated);
}

}  // namespace
}  // namespace cobsp::sim
