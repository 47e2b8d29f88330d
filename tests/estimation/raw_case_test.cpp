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

TEST(RawCase, MissingFolderIsAClearError) {
  auto rc = load_raw_case("/nonexistent/cobsp");
  ASSERT_FALSE(rc);
  EXPECT_NE(rc.status().message().find("cannot read /nonexistent/cobsp/params.json"),
            std::string::npos);
}

}  // namespace
}  // namespace cobsp::io
