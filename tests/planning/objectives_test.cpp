// The objectives of §5.1.3 and (5.1)/(5.2) behave as the thesis describes:
// Shortest-Path counts only the path; BSP trades path for position
// uncertainty as it nears its bound; BSP-Calib disables the goal term
// while the accelerometers are uncalibrated, so a detour through an
// accurate known region wins.
#include "planning/objectives.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace cobsp::planning {
namespace {

constexpr double kMg = 9.80665e-3;

TEST(Objectives, AlphaIsTheSaturatedSoftBound) {
  EXPECT_DOUBLE_EQ(adaptive_alpha(0.0, 4.0), 1.0);
  EXPECT_DOUBLE_EQ(adaptive_alpha(1.0, 4.0), 0.75);
  EXPECT_DOUBLE_EQ(adaptive_alpha(9.0, 4.0), 0.0);
}

// Two candidates over the same horizon: towards the goal (ends 200 m from
// it, bias stays at 10 mg per axis, position trace 60 m^2) and a detour
// through a known region (ends 700 m from it, bias calibrated to 1 mg per
// axis, position trace 4 m^2).
CandidateOutcome straight() { return {600, 200, 0.0, 60.0, 3 * std::pow(10 * kMg, 2)}; }
CandidateOutcome detour() { return {600, 700, 1.2, 4.0, 3 * std::pow(1 * kMg, 2)}; }

TEST(Objectives, ShortestPathPrefersTheShorterPath) {
  const ObjectiveOptions o;
  EXPECT_LT(single_robot_cost(SingleRobotMethod::kShortestPath, straight(), o).total(),
            single_robot_cost(SingleRobotMethod::kShortestPath, detour(), o).total());
}

TEST(Objectives, BspCalibDetoursToCalibrate) {
  const ObjectiveOptions o;
  const CostTerms s = single_robot_cost(SingleRobotMethod::kBspCalib, straight(), o);
  const CostTerms d = single_robot_cost(SingleRobotMethod::kBspCalib, detour(), o);
  EXPECT_EQ(s.alpha_c, 0.0) << "10 mg per axis is far above the 2 mg bound";
  EXPECT_EQ(s.goal, 0.0) << "the goal term is off while uncalibrated";
  EXPECT_LT(d.total(), s.total());
  // BSP does not see the calibration: position trace far below its bound,
  // so the shorter path wins.
  EXPECT_LT(single_robot_cost(SingleRobotMethod::kBsp, straight(), o).total(),
            single_robot_cost(SingleRobotMethod::kBsp, detour(), o).total());
}

TEST(Objectives, BspTradesPathForPositionNearItsBound) {
  ObjectiveOptions o;
  o.beta_x = 70.0;  // the straight path nearly exhausts it
  // The goal term counts the way to the goal (path + distance left, 0.8 km
  // vs 1.3 km here); at 2 km per unit the detour's extra 0.5 km costs less
  // than the straight path's uncertainty.
  o.distance_scale = 2000.0;
  EXPECT_LT(single_robot_cost(SingleRobotMethod::kBsp, detour(), o).total(),
            single_robot_cost(SingleRobotMethod::kBsp, straight(), o).total());
}

TEST(Objectives, ExpendableMrLetsTheStrategicRobotGoStraight) {
  const ObjectiveOptions o;
  // Strategic robot straight in both; the expendable either follows it or
  // goes to the known region, which lowers the strategic robot's trace.
  TeamMemberOutcome r1{true, {1100, 0, 0, 40.0, 0.001}};
  TeamMemberOutcome r2_follow{false, {1100, 0, 0, 40.0, 0.001}};
  TeamMemberOutcome r1_helped{true, {1100, 0, 0, 9.0, 0.001}};
  TeamMemberOutcome r2_detour{false, {2000, 0, 2.0, 5.0, 0.0001}};
  EXPECT_LT(expendable_mr_cost({r1_helped, r2_detour}, o), expendable_mr_cost({r1, r2_follow}, o));
  // BSP-MR also charges the expendable robot's own path.
  EXPECT_GT(bsp_mr_cost({r1_helped, r2_detour}, o), expendable_mr_cost({r1_helped, r2_detour}, o));
}

TEST(Objectives, OptionsAreValidated) {
  ObjectiveOptions o;
  o.beta_c = 0;
  EXPECT_FALSE(o.validate());
  EXPECT_TRUE(ObjectiveOptions{}.validate());
}

}  // namespace
}  // namespace cobsp::planning
