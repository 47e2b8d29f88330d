// Roadmaps (OMPL PRM) and candidate routes: deterministic, collision-free,
// distinct, and flown into keyframes whose nominal IMU integrates back to
// the nominal states.
#include "planning/roadmap.hpp"

#include <gtest/gtest.h>

#include "imu/preintegrated_imu.hpp"
#include "planning/candidates.hpp"

namespace cobsp::planning {
namespace {

RoadmapOptions walled_world() {
  RoadmapOptions o;
  o.bounds = Eigen::AlignedBox2d(Eigen::Vector2d(-200, -600), Eigen::Vector2d(2200, 600));
  // A wall across the direct line, open at both ends.
  o.obstacles.emplace_back(Eigen::Vector2d(900, -400), Eigen::Vector2d(1000, 400));
  o.milestones = 400;
  return o;
}

TEST(Roadmap, SameOptionsSameRoadmap) {
  auto a = Roadmap::build(walled_world());
  auto b = Roadmap::build(walled_world());
  ASSERT_TRUE(a && b) << a.status().to_string();
  ASSERT_EQ(a->milestone_count(), 400u);
  ASSERT_EQ(a->milestone_count(), b->milestone_count());
  EXPECT_EQ(a->edge_count(), b->edge_count());
  EXPECT_GT(a->edge_count(), a->milestone_count());
  for (std::size_t i = 0; i < a->milestone_count(); ++i) {
    EXPECT_EQ(a->milestones()[i], b->milestones()[i]);
    EXPECT_TRUE(a->valid(a->milestones()[i]));
  }
}

TEST(Roadmap, PathGoesAroundTheWall) {
  auto map = Roadmap::build(walled_world());
  ASSERT_TRUE(map);
  const Eigen::Vector2d start(0, 0), goal(2000, 0);
  EXPECT_FALSE(map->valid_segment(start, goal));
  auto path = map->path({start, goal});
  ASSERT_TRUE(path) << path.status().to_string();
  ASSERT_GE(path->size(), 3u);
  EXPECT_EQ(path->front(), start);
  EXPECT_EQ(path->back(), goal);
  double length = 0;
  for (std::size_t i = 1; i < path->size(); ++i) {
    EXPECT_TRUE(map->valid_segment((*path)[i - 1], (*path)[i])) << "segment " << i;
    length += ((*path)[i] - (*path)[i - 1]).norm();
  }
  // Around an end of the wall (|y| >= 400): at least 2 * hypot(950, 400).
  EXPECT_GT(length, 2 * std::hypot(950.0, 400.0) - 1);
  EXPECT_LT(length, 2600);
}

TEST(Roadmap, BadQueriesAreClearErrors) {
  auto map = Roadmap::build(walled_world());
  ASSERT_TRUE(map);
  auto inside = map->path({{0, 0}, {950, 0}});
  ASSERT_FALSE(inside);
  EXPECT_NE(inside.status().message().find("obstacle"), std::string::npos);
  RoadmapOptions closed = walled_world();
  closed.obstacles = {Eigen::AlignedBox2d(Eigen::Vector2d(900, -700), Eigen::Vector2d(1000, 700))};
  auto blocked = Roadmap::build(closed);
  ASSERT_TRUE(blocked);
  auto none = blocked->path({{0, 0}, {2000, 0}});
  ASSERT_FALSE(none);
  EXPECT_NE(none.status().message().find("no path"), std::string::npos);
  RoadmapOptions bad = walled_world();
  bad.milestones = 1;
  EXPECT_FALSE(Roadmap::build(bad));
}

TEST(Candidates, TwentyDistinctRoutesFlownIntoKeyframes) {
  RoadmapOptions o;
  o.bounds = Eigen::AlignedBox2d(Eigen::Vector2d(-200, -600), Eigen::Vector2d(2300, 1000));
  auto map = Roadmap::build(o);
  ASSERT_TRUE(map);
  const ViaRegion known{"known",
                        Eigen::AlignedBox2d(Eigen::Vector2d(800, 500), Eigen::Vector2d(1100, 800))};
  CandidateOptions options;
  auto routes = candidate_routes(*map, {0, 0}, {2000, 0}, {known}, options);
  ASSERT_TRUE(routes) << routes.status().to_string();
  ASSERT_EQ(routes->size(), 20u);
  int via = 0;
  for (const CandidateRoute& r : *routes) via += r.family == "via known";
  EXPECT_EQ(via, 10);
  EXPECT_EQ(routes->front().waypoints.size(), 1u) << "the first straight route is direct";

  motion::MotionSpec m;
  m.speed = 15;
  m.max_turn_rate = 0.1;
  const Eigen::AlignedBox2d goal(Eigen::Vector2d(1950, -50), Eigen::Vector2d(2050, 50));
  geometry::ImuCalibration calibration;
  calibration.accel_bias = Eigen::Vector3d(0.05, -0.03, 0.02);
  calibration.gyro_drift = Eigen::Vector3d(1e-5, -2e-5, 3e-5);
  const Eigen::Vector3d g(0, 0, -9.81);
  std::vector<double> lengths;
  for (const CandidateRoute& r : *routes) {
    auto path = discretise(r, {1, 4, {0, 0}, 0.0}, m, goal, calibration, g, options);
    ASSERT_TRUE(path) << path.status().to_string();
    EXPECT_EQ(path->robot, 1u);
    EXPECT_EQ(path->first_keyframe, 4);
    EXPECT_EQ(path->waypoints_missed, 0) << r.family;
    const auto& last = path->keyframes.back().x.p_WB;
    EXPECT_TRUE(goal.contains(Eigen::Vector2d(last.head<2>()))) << r.family;
    lengths.push_back(path->length());
    // Keyframes every second at 15 m/s; the nominal IMU (true + calibration)
    // integrates with that calibration to the next nominal state.
    for (std::size_t k = 1; k < path->keyframes.size(); k += 17) {
      imu::ImuNoise noise;
      noise.gravity_W = g;
      imu::PreintegratedImu pim(noise, calibration);
      ASSERT_EQ(path->keyframes[k].imu.size(), 200u);
      for (const auto& s : path->keyframes[k].imu) {
        ASSERT_TRUE(pim.integrate(s.head<3>(), s.segment<3>(3), s(6)));
      }
      const geometry::NavState predicted = pim.predict(path->keyframes[k - 1].x, calibration);
      EXPECT_LT((predicted.p_WB - path->keyframes[k].x.p_WB).norm(), 1e-6);
      EXPECT_NEAR((path->keyframes[k].x.p_WB - path->keyframes[k - 1].x.p_WB).norm(), 15.0, 0.1);
    }
  }
  // The direct route is the shortest; those through the region are longer.
  EXPECT_NEAR(lengths.front(), 1950, 20);
  for (std::size_t i = 10; i < lengths.size(); ++i) EXPECT_GT(lengths[i], lengths.front() + 250);
  EXPECT_NEAR(heading_change(*discretise(routes->front(), {1, 0, {0, 0}, 0.0}, m, goal, calibration,
                                         g, options)),
              0.0, 1e-9);
}

}  // namespace
}  // namespace cobsp::planning
