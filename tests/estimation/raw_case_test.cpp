// The visual-inertial estimator on the raw scenario of
// ../shared/reference/gtsam/scenario_full, keyframe by keyframe as the
// reference README's estimator flow: the same graph as GTSAM's (factor and
// landmark counts by the insertion rule) and a final graph error at least as
// low as GTSAM's iSAM2 with tight relinearisation (benchmarks/res_N*.json),
// and within 0.2% of it.
#include "io/raw_case.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "reference_data.hpp"

namespace cobsp::io {
namespace {

void expect_matches_gtsam(int keyframes) {
  const std::string dir = testing::reference_dir() + "/scenario_full";
  auto rc = load_raw_case(dir);
  ASSERT_TRUE(rc) << rc.status().to_string();
  auto run = run_raw_case(*rc, keyframes);
  ASSERT_TRUE(run) << run.status().to_string();
  const auto ref = testing::load_json(testing::reference_dir() + "/benchmarks/res_N" +
                                      std::to_string(keyframes) + ".json");
  EXPECT_EQ(run->keyframes, keyframes);
  EXPECT_EQ(run->factors, ref["n_factors"].get<std::size_t>());
  EXPECT_EQ(run->landmarks, ref["n_landmarks"].get<std::size_t>());
  const double gtsam = ref["graph_error_at_isam_estimate"].get<double>();
  const double ours = run->final_solve.final_cost;
  EXPECT_LT(std::abs(ours - gtsam) / gtsam, 2e-3) << ours << " vs " << gtsam;
  EXPECT_LE(ours, gtsam * (1 + 1e-6)) << "a converged batch solution is at least as good";
  std::printf("%d keyframes: graph error %.6f (GTSAM iSAM2 tight %.6f), %zu factors, %.2f s\n",
              keyframes, ours, gtsam, run->factors, run->total_seconds);
}

TEST(RawCase, HundredKeyframesMatchGtsam) { expect_matches_gtsam(100); }
TEST(RawCase, ThreeHundredKeyframesMatchGtsam) { expect_matches_gtsam(300); }

// Fixed-lag smoothing (a 20-keyframe window, solved every keyframe) on a
// stretch without revisits agrees with full smoothing on the newest state:
// marginalisation is exact at its linearisation point, so only the frozen
// linearisation of the marginalised part differs (measured: 1.9 cm at
// sigma ~2 m, covariance trace 0.08% lower).
TEST(RawCase, FixedLagMatchesFullSmoothingOnTheNewestState) {
  auto rc = load_raw_case(testing::reference_dir() + "/scenario_full");
  ASSERT_TRUE(rc) << rc.status().to_string();
  RawRunOptions full;
  full.max_keyframes = 100;
  RawRunOptions lag = full;
  lag.solve_every = 1;
  lag.lag_keyframes = 20;
  auto a = run_raw_case(*rc, full);
  auto b = run_raw_case(*rc, lag);
  ASSERT_TRUE(a && b);
  const auto key = graph::Key::nav_state(1, 99);
  const double sigma = std::sqrt(a->last_covariance.block(0, 0, 3, 3).trace() / 3.0);
  const double diff =
      (a->estimate.get<graph::NavState>(key).p_WB - b->estimate.get<graph::NavState>(key).p_WB)
          .norm();
  EXPECT_LT(diff, 0.05 * sigma) << diff << " m at sigma " << sigma << " m";
  const double ta = a->last_covariance.trace(), tb = b->last_covariance.trace();
  EXPECT_LT(std::abs(ta - tb) / ta, 1e-2);
  EXPECT_LT(b->factors, a->factors / 3) << "the window must stay bounded";
}

// The incremental smoother through the estimator: most keyframes are
// absorbed without re-factoring, and after the final converge() the
// estimate is the batch solution of the same graph to 1e-6. (Its graph is
// not the batch run's: re-integration follows the estimates each run saw,
// so IMU factors differ in their bias_hat; the cost of each run's own
// optimum agrees to 1e-8.)
TEST(RawCase, IncrementalRunEndsAtTheBatchSolution) {
  auto rc = load_raw_case(testing::reference_dir() + "/scenario_full");
  ASSERT_TRUE(rc) << rc.status().to_string();
  RawRunOptions options;
  options.max_keyframes = 150;
  auto batch_run = run_raw_case(*rc, options);
  options.incremental = true;
  options.accuracy_every = 37;
  auto run = run_raw_case(*rc, options);
  ASSERT_TRUE(run && batch_run) << (run ? batch_run.status() : run.status()).to_string();
  EXPECT_EQ(run->factors, batch_run->factors);
  // Between re-linearisation checks the online estimate carries the
  // linearisation error of the updates since, largest early in a run while
  // the calibration converges. Measured here (every 25th update checked):
  // cost up to 2.6% above the batch solution of the graph so far, newest
  // position up to 0.29 sigma off; checking every 10th: 0.17%, 0.04 sigma
  // (docs/estimation.md, "Accuracy between checks").
  ASSERT_EQ(run->accuracy.size(), 4u);
  for (const RawCaseRun::AccuracySample& a : run->accuracy) {
    EXPECT_LE(a.batch_cost, a.online_cost * (1 + 1e-9)) << "keyframe " << a.keyframe;
    EXPECT_LT(a.online_cost, 1.05 * a.batch_cost) << "keyframe " << a.keyframe;
    EXPECT_LT(a.newest_position_error_m, 0.5 * a.newest_position_sigma_m)
        << "keyframe " << a.keyframe;
    std::printf(
        "keyframe %d: online cost %.2f, batch %.2f; newest position %.3f m off (sigma %.2f m)\n",
        a.keyframe, a.online_cost, a.batch_cost, a.newest_position_error_m,
        a.newest_position_sigma_m);
  }
  EXPECT_GT(run->incremental_keyframes, 149 * 8 / 10) << "most keyframes incremental";
  // The newest state's covariance was recovered at every keyframe; after the
  // last one it is (near the optimum) that of the converged estimate.
  ASSERT_EQ(run->newest_position_trace_m2.size(), 149u);
  for (double t : run->newest_position_trace_m2) EXPECT_TRUE(t > 0 && std::isfinite(t)) << t;
  const double final_trace = run->last_covariance.topLeftCorner<3, 3>().trace();
  EXPECT_NEAR(run->newest_position_trace_m2.back(), final_trace, 1e-3 * final_trace);
  // Batch-solve the incremental run's graph from the other run's optimum.
  graph::Values batch = batch_run->estimate;
  graph::SolverOptions tight;  // Gauss-Newton, stopping on the step, not on the cost
  tight.method = graph::SolverOptions::Method::kGaussNewton;
  tight.relative_tolerance = tight.absolute_tolerance = 0.0;
  tight.step_tolerance = 1e-10;
  tight.max_iterations = 50;
  const graph::SolveSummary s = graph::solve(run->graph, batch, tight);
  ASSERT_TRUE(s.ok()) << s.message;
  double worst = 0.0, worst_landmark = 0.0;
  graph::Key worst_key;
  for (const auto& [key, value] : batch) {
    std::visit(
        [&](const auto& x) {
          using T = std::decay_t<decltype(x)>;
          const double d = x.local(run->estimate.get<T>(key)).cwiseAbs().maxCoeff();
          if (key.kind() == graph::VariableKind::kLandmark) {
            worst_landmark = std::max(worst_landmark, d);
          } else if (d > worst) {
            worst = d;
            worst_key = key;
          }
        },
        value);
  }
  EXPECT_LT(worst, 1e-6) << "largest difference from the batch solution (tangent units), at "
                         << worst_key.str() << "; costs " << run->final_solve.final_cost << " vs "
                         << s.final_cost;
  EXPECT_LT(worst_landmark, 1e-6);
  EXPECT_GT(s.iterations, 1) << "the batch solve must have had work to do";
  std::printf("batch: %s\n", s.message.c_str());
  EXPECT_NEAR(run->final_solve.final_cost, s.final_cost, 1e-9 * s.final_cost);
  EXPECT_NEAR(run->final_solve.final_cost, batch_run->final_solve.final_cost, 1e-8 * s.final_cost);
  std::printf(
      "incremental: %d of 149 keyframes without a batch step; differs from batch by %.2e "
      "(states), %.2e m (landmarks); batch: %d iterations\n",
      run->incremental_keyframes, worst, worst_landmark, s.iterations);
}

TEST(RawCase, MissingFolderIsAClearError) {
  auto rc = load_raw_case("/nonexistent/cobsp");
  ASSERT_FALSE(rc);
  EXPECT_NE(rc.status().message().find("cannot read /nonexistent/cobsp/params.json"),
            std::string::npos);
}

}  // namespace
}  // namespace cobsp::io
