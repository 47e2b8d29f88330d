#include "graph/index_runs.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

namespace cobsp::graph {
namespace {

// n distinct indices below `extent`, in blocks of 1-9 consecutive ones
// (as a conditional's keys land in a system), in shuffled block order.
std::vector<int> blocky_indices(int extent, int n, std::mt19937& rng) {
  std::vector<int> all(static_cast<std::size_t>(extent));
  std::iota(all.begin(), all.end(), 0);
  std::vector<std::vector<int>> blocks;
  for (std::size_t i = 0; i < all.size();) {
    const auto len = std::min<std::size_t>(1 + rng() % 9, all.size() - i);
    blocks.emplace_back(all.begin() + static_cast<long>(i),
                        all.begin() + static_cast<long>(i + len));
    i += len;
  }
  std::shuffle(blocks.begin(), blocks.end(), rng);
  std::vector<int> out;
  for (const auto& b : blocks) {
    for (int v : b) {
      if (static_cast<int>(out.size()) < n) out.push_back(v);
    }
  }
  return out;
}

TEST(IndexRuns, RunsCoverTheMap) {
  const IndexRuns runs({4, 5, 6, 0, 1, 9, 7, 8});
  ASSERT_EQ(runs.size(), 8);
  EXPECT_EQ(runs.extent(), 10);
  ASSERT_EQ(runs.runs().size(), 4u);
  EXPECT_EQ(runs.runs()[0].from, 0);
  EXPECT_EQ(runs.runs()[0].to, 4);
  EXPECT_EQ(runs.runs()[0].length, 3);
  EXPECT_EQ(runs.runs()[1].to, 0);
  EXPECT_EQ(runs.runs()[1].length, 2);
  EXPECT_EQ(runs.runs()[2].to, 9);
  EXPECT_EQ(runs.runs()[2].length, 1);
  EXPECT_EQ(runs.runs()[3].from, 6);
  EXPECT_EQ(runs.runs()[3].length, 2);
  EXPECT_TRUE(IndexRuns(std::vector<int>{}).runs().empty());
  const IndexRuns stretch = IndexRuns::stretch(15, 15);
  ASSERT_EQ(stretch.runs().size(), 1u);
  EXPECT_EQ(stretch.size(), 15);
  EXPECT_EQ(stretch.extent(), 30);
  EXPECT_EQ(stretch.runs()[0].to, 15);
}

// Bit for bit what the indexed views give, on maps of many shapes.
TEST(IndexRuns, AddAndGatherAreTheIndexedViews) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const int extent = 5 + static_cast<int>(rng() % 120);
    const int nr = 1 + static_cast<int>(rng() % static_cast<unsigned>(extent));
    const int nc = 1 + static_cast<int>(rng() % static_cast<unsigned>(extent));
    const std::vector<int> rows = blocky_indices(extent, nr, rng);
    const std::vector<int> cols = trial % 2 == 0 ? rows : blocky_indices(extent, nc, rng);
    const Eigen::MatrixXd in = Eigen::MatrixXd::Random(static_cast<Eigen::Index>(rows.size()),
                                                       static_cast<Eigen::Index>(cols.size()));
    Eigen::MatrixXd by_runs = Eigen::MatrixXd::Random(extent + 3, extent + 2);
    Eigen::MatrixXd by_view = by_runs;
    add_at(IndexRuns(rows), IndexRuns(cols), in, by_runs);
    by_view(rows, cols) += in;
    ASSERT_EQ(by_runs, by_view) << "trial " << trial;
    ASSERT_EQ(gather(by_view, IndexRuns(rows), IndexRuns(cols)),
              Eigen::MatrixXd(by_view(rows, cols)))
        << "trial " << trial;
  }
}

// The lower triangle as the indexed view's, the strict upper untouched.
TEST(IndexRuns, AddLowerIsTheIndexedViewsLowerTriangle) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const int extent = 5 + static_cast<int>(rng() % 120);
    const int n = 1 + static_cast<int>(rng() % static_cast<unsigned>(extent));
    const std::vector<int> at = blocky_indices(extent, n, rng);
    const Eigen::MatrixXd in = Eigen::MatrixXd::Random(n, n);
    const Eigen::MatrixXd before = Eigen::MatrixXd::Random(extent + 1, extent + 1);
    Eigen::MatrixXd by_runs = before, by_view = before;
    add_lower_at(IndexRuns(at), in, by_runs);
    by_view(at, at) += in;
    for (Eigen::Index j = 0; j < by_runs.cols(); ++j) {
      for (Eigen::Index i = 0; i < by_runs.rows(); ++i) {
        ASSERT_EQ(by_runs(i, j), i >= j ? by_view(i, j) : before(i, j))
            << "trial " << trial << " at (" << i << ", " << j << ")";
      }
    }
  }
}

TEST(IndexRuns, BlocksIntoAView) {
  // Into a corner of a larger matrix (an Eigen::Ref with an outer stride).
  Eigen::MatrixXd big = Eigen::MatrixXd::Zero(8, 8);
  add_at(IndexRuns({2, 0}), IndexRuns({1}), Eigen::Vector2d(3, 4), big.bottomRightCorner(4, 4));
  EXPECT_EQ(big(6, 5), 3);
  EXPECT_EQ(big(4, 5), 4);
  EXPECT_EQ(big.sum(), 7);
}

}  // namespace
}  // namespace cobsp::graph
