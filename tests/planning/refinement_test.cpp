// Route refinement by gradient descent over the via points: converges on a
// smooth cost, stays in free space, is never worse than its start.
#include "planning/refinement.hpp"

#include <gtest/gtest.h>

namespace cobsp::planning {
namespace {

Roadmap open_world(std::vector<Eigen::AlignedBox2d> obstacles = {}) {
  RoadmapOptions o;
  o.bounds = Eigen::AlignedBox2d(Eigen::Vector2d(-200, -800), Eigen::Vector2d(2200, 800));
  o.obstacles = std::move(obstacles);
  o.milestones = 100;
  return *Roadmap::build(o);
}

TEST(Refinement, BendsADirectRouteTowardsWhatTheCostRewards) {
  const Roadmap map = open_world();
  const Eigen::Vector2d start(0, 0), target(1000, 400);
  // Path length plus a reward for passing near `target` (a known region).
  const RouteCost cost = [&](const CandidateRoute& r) -> Result<double> {
    double len = 0, near = 1e9;
    Eigen::Vector2d from = start;
    for (const auto& w : r.waypoints) {
      len += (w - from).norm();
      near = std::min(near, (w - target).norm());
      from = w;
    }
    return len / 1000 + 2.0 * (1 - std::exp(-near * near / (2 * 300.0 * 300.0)));
  };
  const CandidateRoute direct{"straight", {Eigen::Vector2d(2000, 0)}};
  RefinementOptions options;
  options.max_iterations = 40;
  auto r = refine_route(direct, start, cost, map, options);
  ASSERT_TRUE(r) << r.status().to_string();
  EXPECT_LT(r->cost, r->initial_cost - 0.3);
  ASSERT_EQ(r->route.waypoints.size(), 2u);
  EXPECT_GT(r->route.waypoints[0].y(), 200) << "bent towards the reward";
  EXPECT_EQ(r->route.waypoints.back(), Eigen::Vector2d(2000, 0)) << "the goal does not move";
  EXPECT_EQ(r->route.family, "straight (refined)");
  EXPECT_GT(r->evaluations, 5);
}

TEST(Refinement, StaysInFreeSpaceAndNeverWorse) {
  // The reward lies beyond a wall: the via point cannot enter it.
  const Eigen::AlignedBox2d wall(Eigen::Vector2d(900, 150), Eigen::Vector2d(1100, 700));
  const Roadmap map = open_world({wall});
  const Eigen::Vector2d start(0, 0);
  const RouteCost toward_wall = [&](const CandidateRoute& r) -> Result<double> {
    return (r.waypoints.front() - Eigen::Vector2d(1000, 450)).norm();
  };
  const CandidateRoute route{"via", {Eigen::Vector2d(1000, 0), Eigen::Vector2d(2000, 0)}};
  auto r = refine_route(route, start, toward_wall, map, {});
  ASSERT_TRUE(r);
  EXPECT_LE(r->cost, r->initial_cost);
  EXPECT_FALSE(wall.contains(r->route.waypoints.front()));
  EXPECT_TRUE(map.valid_segment(start, r->route.waypoints.front()));
  // A cost that only gets worse: the start comes back unchanged.
  const RouteCost worse = [&](const CandidateRoute& c) -> Result<double> {
    return (c.waypoints.front() - Eigen::Vector2d(1000, 0)).norm();
  };
  auto same = refine_route(route, start, worse, map, {});
  ASSERT_TRUE(same);
  EXPECT_EQ(same->route.waypoints, route.waypoints);
  EXPECT_EQ(same->route.family, "via");
  RefinementOptions bad;
  bad.min_step = 0;
  EXPECT_FALSE(refine_route(route, start, worse, map, bad));
  const RouteCost failing = [](const CandidateRoute&) -> Result<double> {
    return invalid_argument("no belief");
  };
  auto f = refine_route(route, start, failing, map, {});
  ASSERT_FALSE(f);
  EXPECT_NE(f.status().message().find("no belief"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::planning
