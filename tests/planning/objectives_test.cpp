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

// Planning from a belief with the accelerometers uncalibrated (10 mg per
// axis) and a position trace of 3 m^2, two candidates over the same
// horizon: towards the goal (ends 200 m from it, bias stays at 10 mg per
// axis, position trace 60 m^2) and a detour through a known region (ends
// 700 m from it, bias calibrated to 1 mg per axis, position trace 4 m^2).
constexpr double kUncalibrated = 3 * (10 * kMg) * (10 * kMg);
CandidateOutcome straight() { return {600, 200, 0.0, 60.0, kUncalibrated, 3.0, kUncalibrated}; }
CandidateOutcome detour() {
  return {600, 700, 1.2, 4.0, 3 * std::pow(1 * kMg, 2), 3.0, kUncalibrated};
}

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
  o.beta_x = 70.0;  // the current belief nearly exhausts it
  o.position_scale = 70.0;
  CandidateOutcome s = straight(), d = detour();
  s.current_position_trace = d.current_position_trace = 60.0;
  // The goal term counts the way to the goal (path + distance left, 0.8 km
  // vs 1.3 km here); at 2 km per unit the detour's extra 0.5 km costs less
  // than the straight path's uncertainty.
  o.distance_scale = 2000.0;
  EXPECT_LT(single_robot_cost(SingleRobotMethod::kBsp, d, o).total(),
            single_robot_cost(SingleRobotMethod::kBsp, s, o).total());
}

TEST(Objectives, ExpendableMrLetsTheStrategicRobotGoStraight) {
  const ObjectiveOptions o;
  // Strategic robot straight in both; the expendable either follows it or
  // goes to the known region, which lowers the strategic robot's trace.
  TeamMemberOutcome r1{true, {1100, 0, 0, 40.0, 0.001, 20.0, 0.001}};
  TeamMemberOutcome r2_follow{false, {1100, 0, 0, 40.0, 0.001, 20.0, 0.001}};
  TeamMemberOutcome r1_helped{true, {1100, 0, 0, 9.0, 0.001, 20.0, 0.001}};
  TeamMemberOutcome r2_detour{false, {2000, 0, 2.0, 5.0, 0.0001, 20.0, 0.001}};
  EXPECT_LT(expendable_mr_cost({r1_helped, r2_detour}, o), expendable_mr_cost({r1, r2_follow}, o));
  // BSP-MR also charges the expendable robot's own path.
  EXPECT_GT(bsp_mr_cost({r1_helped, r2_detour}, o), expendable_mr_cost({r1_helped, r2_detour}, o));
}

// alpha from the current belief: the weights are the same for every
// candidate, so of two candidates that differ only in their predicted
// uncertainty the less uncertain one costs less. From each candidate's own
// prediction, the uncalibrated one switches its goal term off and wins.
TEST(Objectives, WeightsFromTheCurrentBeliefRankByPredictedUncertainty) {
  CandidateOutcome calibrated = straight(), uncalibrated = straight();
  calibrated.accel_bias_trace = 3 * std::pow(0.3 * kMg, 2);
  uncalibrated.accel_bias_trace = 3 * std::pow(3 * kMg, 2);
  for (const ObjectiveOptions& o : {ObjectiveOptions{}, ObjectiveOptions{}.thesis_units()}) {
    EXPECT_LT(single_robot_cost(SingleRobotMethod::kBspCalib, calibrated, o).total(),
              single_robot_cost(SingleRobotMethod::kBspCalib, uncalibrated, o).total());
    CandidateOutcome near = straight(), far = straight();
    near.current_position_trace = far.current_position_trace = 5000;
    far.position_trace = 2 * near.position_trace;
    EXPECT_LT(single_robot_cost(SingleRobotMethod::kBsp, near, o).total(),
              single_robot_cost(SingleRobotMethod::kBsp, far, o).total());
  }
  ObjectiveOptions own = ObjectiveOptions{}.thesis_units();
  own.alpha_from = AlphaFrom::kCandidate;
  const CostTerms c = single_robot_cost(SingleRobotMethod::kBspCalib, calibrated, own);
  const CostTerms u = single_robot_cost(SingleRobotMethod::kBspCalib, uncalibrated, own);
  EXPECT_EQ(u.alpha_c, 0.0);
  EXPECT_GT(c.alpha_c, 0.9);
  EXPECT_LT(u.total(), c.total()) << "the pathology AlphaFrom::kCurrentBelief avoids";
}

// In the thesis's units a term is its raw value: alpha_x pathlen in m plus
// (1 - alpha_x) tr(Sigma_x) in m^2.
TEST(Objectives, ThesisUnitsAreTheRawTerms) {
  const ObjectiveOptions o = ObjectiveOptions{}.thesis_units();
  const CandidateOutcome c = straight();
  const double alpha = 1 - c.current_position_trace / o.beta_x;
  const CostTerms bsp = single_robot_cost(SingleRobotMethod::kBsp, c, o);
  EXPECT_DOUBLE_EQ(bsp.goal, alpha * (600 + 200));
  EXPECT_DOUBLE_EQ(bsp.position, (1 - alpha) * 60.0);
  const CostTerms calib = single_robot_cost(SingleRobotMethod::kBspCalib, c, o);
  EXPECT_NEAR(calib.calibration, (1 - calib.alpha_c) * 300.0, 1e-9) << "3 (10 mg)^2 in mg^2";
  EXPECT_DOUBLE_EQ(bsp_mr_cost({{true, c}}, o), bsp.total());
  // The same outcome in the unitless defaults: the position term is
  // (trace / beta_x)^2, the path in km.
  const CostTerms unitless = single_robot_cost(SingleRobotMethod::kBsp, c, ObjectiveOptions{});
  EXPECT_DOUBLE_EQ(unitless.position, (1 - alpha) * 60.0 / (150.0 * 150.0));
  EXPECT_DOUBLE_EQ(unitless.goal, alpha * 0.8);
}

// BSP-MR with the literature's constant weights: M_Theta pathlen + M_Sigma
// tr(Sigma) per robot, whatever the current belief (the adaptive form
// weighs a well-localised team's uncertainty by (1 - alpha_x) ~ 0).
TEST(Objectives, BspMrWithFixedWeightsCountsUncertaintyAtFullWeight) {
  ObjectiveOptions o = ObjectiveOptions{}.thesis_units();
  const TeamMemberOutcome straight_r1{true, {1100, 0, 0, 40000.0, 0.001, 3.0, 0.001}};
  const TeamMemberOutcome detour_r1{true, {2000, 0, 0, 10.0, 0.0001, 3.0, 0.001}};
  EXPECT_LT(bsp_mr_cost({straight_r1}, o), bsp_mr_cost({detour_r1}, o)) << "adaptive: ~path";
  o.bsp_mr_fixed_weights = true;
  o.bsp_mr_path_weight = 2.0;
  o.bsp_mr_position_weight = 0.5;
  EXPECT_DOUBLE_EQ(bsp_mr_cost({straight_r1}, o), 2.0 * 1100 + 0.5 * 40000.0);
  EXPECT_LT(bsp_mr_cost({detour_r1}, o), bsp_mr_cost({straight_r1}, o));
  o.bsp_mr_position_weight = -1;
  EXPECT_FALSE(o.validate());
}

TEST(Objectives, OptionsAreValidated) {
  ObjectiveOptions o;
  o.beta_c = 0;
  EXPECT_FALSE(o.validate());
  o = ObjectiveOptions{};
  o.position_scale = std::nan("");
  EXPECT_FALSE(o.validate());
  EXPECT_TRUE(ObjectiveOptions{}.validate());
  EXPECT_TRUE(ObjectiveOptions{}.thesis_units().validate());
}

}  // namespace
}  // namespace cobsp::planning
