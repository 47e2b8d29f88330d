// The visual-inertial estimator on the raw scenario of
// ../shared/reference/gtsam/scenario_full, keyframe by keyframe as the
// reference README's estimator flow: the same graph as GTSAM's (factor and
// landmark counts by the insertion rule) and a final graph error at least as
// low as GTSAM's iSAM2 with tight relinearisation (benchmarks/res_N*.json),
// and within 0.2% of it.
#include "io/raw_case.hpp"

#include <gtest/gtest.h>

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
  const double diff = (a->estimate.get<graph::NavState>(key).p_WB -
                       b->estimate.get<graph::NavState>(key).p_WB).norm();
  EXPECT_LT(diff, 0.05 * sigma) << diff << " m at sigma " << sigma << " m";
  const double ta = a->last_covariance.trace(), tb = b->last_covariance.trace();
  EXPECT_LT(std::abs(ta - tb) / ta, 1e-2);
  EXPECT_LT(b->factors, a->factors / 3) << "the window must stay bounded";
}

TEST(RawCase, MissingFolderIsAClearError) {
  auto rc = load_raw_case("/nonexistent/cobsp");
  ASSERT_FALSE(rc);
  EXPECT_NE(rc.status().message().find("cannot read /nonexistent/cobsp/params.json"),
            std::string::npos);
}

}  // namespace
}  // namespace cobsp::io
