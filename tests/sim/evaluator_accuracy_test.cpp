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

namespace cobsp::sim {
namespace {

TEST(EvaluatorAccuracy, E5FastWithinItsRoundoffBoundOfTheReferenceAndNoWorseThanNaive) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  ASSERT_TRUE(base) << base.status().to_string();
  auto variant = with_variant(*base, "full");
  ASSERT_TRUE(variant);
  auto snapshot = planning_snapshot(*variant, 0);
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

}  // namespace
}  // namespace cobsp::sim
