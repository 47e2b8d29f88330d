// Closed loop (planner + simulator + estimator): the planners' choices and
// what they lead to, on fixed seeds (thesis E2: online calibration detours
// through the known region and ends with a much lower accelerometer-bias
// sigma than reaching-goal; the first plans of E3 and E5; E3 planned once,
// BSP over the coarse region; E5's path and dark-corridor orderings in the
// thesis's layout), re-planning on a new belief, the planner's statuses,
// and a three-robot team searched by coordinate descent.
#include "cobsp_sim/closed_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cobsp_sim/report.hpp"

namespace cobsp::sim {
namespace {

struct Loaded {
  Scenario scenario;
  World world;
};

Loaded load(const std::string& file, const std::string& variant) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/" + file);
  EXPECT_TRUE(base) << base.status().to_string();
  Loaded l{variant.empty() ? *base : *with_variant(*base, variant), {}};
  l.world = *generate_world(l.scenario.world, l.scenario.seed);
  return l;
}

const KeyframeRecord& at_keyframe(const RunResult& run, std::uint32_t robot, int keyframe) {
  for (const KeyframeRecord& r : run.records) {
    if (r.robot == robot && r.keyframe == keyframe) return r;
  }
  throw std::runtime_error("no record");
}

TEST(ClosedLoop, OnlineCalibrationDetoursAndCalibrates) {
  Loaded e2 = load("e2_goal_vs_calibration.json", "reaching_goal");
  ASSERT_TRUE(e2.scenario.planning.duration);
  e2.scenario.duration = *e2.scenario.planning.duration;  // the detour is ~1.5 km at 15 m/s
  const ClosedLoopOptions calib =
      closed_loop_options(e2.scenario, planning::PlanningMethod::kBspCalib);
  const ClosedLoopOptions goal =
      closed_loop_options(e2.scenario, planning::PlanningMethod::kShortestPath);
  auto a = run_closed_loop(e2.scenario, e2.world, run_seed(e2.scenario, 0), calib);
  auto b = run_closed_loop(e2.scenario, e2.world, run_seed(e2.scenario, 0), goal);
  ASSERT_TRUE(a) << a.status().to_string();
  ASSERT_TRUE(b) << b.status().to_string();
  ASSERT_FALSE(a->plans.empty());
  ASSERT_FALSE(b->plans.empty());
  for (const PlanRecord& p : a->plans)
    EXPECT_EQ(p.status, planning::PlanStatus::kSolved) << p.message;
  EXPECT_EQ(b->plans.front().families.at(0), "straight");
  // Shortest-Path flies the direct route; BSP-Calib takes a route over the
  // known region, predicting a calibrated accelerometer at the goal.
  EXPECT_LT(std::sqrt(a->plans.front().predicted.at(0).accel_bias_trace / 3), 1 * kMilliG);
  const RobotPath& pa = a->run.paths[0];
  const RobotPath& pb = b->run.paths[0];
  ASSERT_GT(pa.goal_keyframe, 0);
  ASSERT_GT(pb.goal_keyframe, 0);
  const KeyframeRecord& ra = at_keyframe(a->run, 1, pa.goal_keyframe);
  const KeyframeRecord& rb = at_keyframe(b->run, 1, pb.goal_keyframe);
  const double bias_a = std::sqrt(ra.P_bias.trace() / 3), bias_b = std::sqrt(rb.P_bias.trace() / 3);
  std::printf(
      "E2 closed loop, at the goal: accel-bias sigma %.3f mg (BSP-Calib) vs %.3f mg "
      "(Shortest-Path); position sigma %.2f vs %.2f m; path %.0f vs %.0f m\n",
      bias_a / kMilliG, bias_b / kMilliG, std::sqrt(ra.P_position.trace() / 3),
      std::sqrt(rb.P_position.trace() / 3), pa.length_to_goal, pb.length_to_goal);
  EXPECT_LT(bias_a, 0.2 * bias_b);
  EXPECT_LT(ra.P_position.trace(), rb.P_position.trace());
  EXPECT_GT(pa.length_to_goal, pb.length_to_goal);
  // Receding horizon on the new belief: once the accelerometers are
  // calibrated, alpha_c moves and BSP-Calib re-plans before its period is
  // up (Shortest-Path has no weights: timer only).
  const auto early = std::find_if(a->plans.begin(), a->plans.end(), [](const PlanRecord& p) {
    return p.trigger.rfind("belief: robot 1 alpha_c", 0) == 0;
  });
  ASSERT_NE(early, a->plans.end());
  EXPECT_NE(early->keyframe % 20, 0) << early->trigger;
  EXPECT_EQ(early->families.at(0).rfind("straight", 0), 0u) << "calibrated: to the goal";
  EXPECT_EQ(a->plans.front().trigger, "start");
  for (const PlanRecord& p : b->plans) EXPECT_TRUE(p.trigger == "start" || p.trigger == "timer");
}

// The first plan of each method (keyframe 0; the files' objectives):
// the choices the thesis reports. E3: Shortest-Path and BSP straight,
// BSP-Calib through the accurate region (BSP's coarse region is not
// reproduced, docs/results.md). E5: Expendable-MR sends the strategic robot
// straight and the expendable one to the known region, BSP-MR both there.
std::vector<std::string> first_plan(const Loaded& l, planning::PlanningMethod method) {
  Scenario one = l.scenario;
  one.duration = 1;  // the plan at keyframe 0 only
  ClosedLoopOptions options = closed_loop_options(one, method);
  options.decision.time_limit = 3600;  // s: exhaustive however slow the build (sanitizers)
  auto run = run_closed_loop(one, l.world, run_seed(one, 0), options);
  EXPECT_TRUE(run) << run.status().to_string();
  if (!run || run->plans.empty()) return {};
  const PlanRecord& p = run->plans.front();
  EXPECT_EQ(p.status, planning::PlanStatus::kSolved);
  // What plans.json's "alternatives" shows: every combination the search
  // evaluated, the chosen one the cheapest, with the recorded outcomes; the
  // rest pruned by the certified search's bounds (team methods).
  if (p.robots.size() == 2) {
    EXPECT_EQ(static_cast<long>(p.alternatives.size()), p.evaluated);
    EXPECT_EQ(p.evaluated + p.pruned, 400);
    EXPECT_TRUE(p.certified);
  } else {  // and the refinement's evaluations
    EXPECT_GE(static_cast<long>(p.alternatives.size()), 20);
  }
  const auto best = std::min_element(p.alternatives.begin(), p.alternatives.end(),
                                     [](const auto& a, const auto& b) { return a.cost < b.cost; });
  if (best == p.alternatives.end()) return {};
  EXPECT_EQ(best->cost, p.cost);
  for (std::size_t r = 0; r < best->choice.size(); ++r) {
    EXPECT_EQ(p.families[r].rfind(p.candidate_families.at(r).at(best->choice[r]), 0), 0u);
    if (!single_robot(method)) {
      EXPECT_EQ(best->outcomes[r].position_trace, p.predicted[r].position_trace);
    }
  }
  return p.families;
}

// The first plan of each method, from the scenarios' start. What the
// thesis reports: Shortest-Path straight, BSP-Calib via the accurate region
// (E3); Expendable-MR sends the strategic robot straight and the expendable
// one to the known region, BSP-MR both to the region (E5). BSP's first
// choice on this map, the straight family (a route leaning on the coarse
// region's edge, docs/results.md), is ours, not a thesis claim: the thesis
// reports BSP using the coarse region, which our BSP does when planned once
// (ClosedLoop.E3PlannedOnceBspUsesTheCoarseRegion).
TEST(ClosedLoop, FirstPlansAreTheThesisChoicesAndBspStartsStraightHere) {
  using planning::PlanningMethod;
  const Loaded e3 = load("e3_bsp_vs_calib.json", "shortest_path");
  EXPECT_EQ(first_plan(e3, PlanningMethod::kShortestPath), std::vector<std::string>{"straight"});
  const auto bsp = first_plan(e3, PlanningMethod::kBsp);
  ASSERT_EQ(bsp.size(), 1u);
  EXPECT_EQ(bsp[0].rfind("straight", 0), 0u) << bsp[0];
  const auto calib = first_plan(e3, PlanningMethod::kBspCalib);
  ASSERT_EQ(calib.size(), 1u);
  EXPECT_EQ(calib[0].rfind("via accurate", 0), 0u) << calib[0];
  const Loaded e5 = load("e5_expendable_vs_bsp_mr.json", "dark_corridor");
  EXPECT_EQ(first_plan(e5, PlanningMethod::kExpendableMr),
            (std::vector<std::string>{"straight", "via known"}));
  EXPECT_EQ(first_plan(e5, PlanningMethod::kBspMr),
            (std::vector<std::string>{"via known", "via known"}));
}

// E5 in the thesis's proportions (direct route ~1.1 km, ~1.9 km via the
// known region), planned once as the thesis does, with no landmarks between
// the region and the goal: the strategic robot's path is much shorter under
// Expendable-MR, and it reaches the goal with a lower position sigma than
// under BSP-MR, whose robots cross the dark area after the region.
TEST(ClosedLoop, ThesisLayoutE5ShortPathAndBetterInTheDark) {
  Loaded e5 = load("e5_expendable_vs_bsp_mr.json", "thesis_dark_corridor");
  ASSERT_TRUE(e5.scenario.planning.duration);
  e5.scenario.duration = *e5.scenario.planning.duration;
  RobotPath path[2];
  double sigma[2] = {0, 0};
  const planning::PlanningMethod methods[2] = {planning::PlanningMethod::kExpendableMr,
                                               planning::PlanningMethod::kBspMr};
  const std::vector<std::string> families[2] = {{"straight", "via known"},
                                                {"via known", "via known"}};
  for (int m = 0; m < 2; ++m) {
    const ClosedLoopOptions options = closed_loop_options(e5.scenario, methods[m]);
    auto run = run_closed_loop(e5.scenario, e5.world, run_seed(e5.scenario, 0), options);
    ASSERT_TRUE(run) << run.status().to_string();
    ASSERT_EQ(run->plans.size(), 1u) << "planned once";
    EXPECT_EQ(run->plans[0].families, families[m]);
    path[m] = run->run.paths[0];
    ASSERT_GT(path[m].goal_keyframe, 0) << "robot 1 arrived";
    sigma[m] = std::sqrt(at_keyframe(run->run, 1, path[m].goal_keyframe).P_position.trace() / 3);
  }
  std::printf(
      "E5 thesis layout, dark corridor, robot 1 at the goal: path %.0f m (Expendable-MR) vs "
      "%.0f m (BSP-MR); position sigma %.2f vs %.2f m\n",
      path[0].length_to_goal, path[1].length_to_goal, sigma[0], sigma[1]);
  EXPECT_LT(path[0].length_to_goal, 0.65 * path[1].length_to_goal);
  EXPECT_LT(sigma[0], sigma[1]);
}

// E3 planned once, as the thesis does: BSP's route uses the nearer, coarse
// known region (its camera sees the region's landmarks, south of the direct
// route) and reaches the goal with a lower position sigma than
// Shortest-Path's.
TEST(ClosedLoop, E3PlannedOnceBspUsesTheCoarseRegion) {
  Loaded e3 = load("e3_bsp_vs_calib.json", "planned_once");
  ASSERT_TRUE(e3.scenario.planning.duration);
  e3.scenario.duration = *e3.scenario.planning.duration;
  double sigma[2] = {0, 0};
  int coarse[2] = {0, 0};
  const planning::PlanningMethod methods[2] = {planning::PlanningMethod::kBsp,
                                               planning::PlanningMethod::kShortestPath};
  for (int m = 0; m < 2; ++m) {
    const ClosedLoopOptions options = closed_loop_options(e3.scenario, methods[m]);
    auto run = run_closed_loop(e3.scenario, e3.world, run_seed(e3.scenario, 0), options);
    ASSERT_TRUE(run) << run.status().to_string();
    ASSERT_EQ(run->plans.size(), 1u) << "planned once";
    const RobotPath& path = run->run.paths[0];
    ASSERT_GT(path.goal_keyframe, 0) << "arrived";
    for (const KeyframeRecord& r : run->run.records) {
      // The coarse region lies south of the direct route, the accurate one
      // far north.
      if (r.robot == 1 && r.keyframe <= path.goal_keyframe && r.known_observations > 0 &&
          r.p_true.y() < 0) {
        ++coarse[m];
      }
    }
    sigma[m] = std::sqrt(at_keyframe(run->run, 1, path.goal_keyframe).P_position.trace() / 3);
  }
  std::printf(
      "E3 planned once: BSP saw the coarse region at %d keyframes (Shortest-Path %d); position "
      "sigma at the goal %.2f vs %.2f m\n",
      coarse[0], coarse[1], sigma[0], sigma[1]);
  EXPECT_GT(coarse[0], 5);
  EXPECT_EQ(coarse[1], 0);
  EXPECT_LT(sigma[0], 0.8 * sigma[1]);
}

TEST(ClosedLoop, NoCandidatesFromOutsideTheWorldIsAnInvalidStart) {
  Loaded e2 = load("e2_goal_vs_calibration.json", "reaching_goal");
  auto planner = ScenarioPlanner::create(e2.scenario, e2.world, {});
  ASSERT_TRUE(planner) << planner.status().to_string();
  graph::Values estimate;
  geometry::NavState x;
  x.p_WB = Eigen::Vector3d(-5000, 0, 100);  // far outside the world
  estimate.insert_or_assign(graph::Key::nav_state(1, 0), x);
  estimate.insert_or_assign(graph::Key::calibration(1, 0), geometry::ImuCalibration{});
  auto problem =
      planner->problem(estimate, 0, {{&e2.scenario.robots[0], e2.world.spec.region("goal"), 0}});
  ASSERT_TRUE(problem) << problem.status().to_string();
  EXPECT_NE(problem->invalid_start.find("robot 1"), std::string::npos) << problem->invalid_start;
  ClosedLoopOptions bad;
  bad.replan_period = 0;
  EXPECT_FALSE(run_closed_loop(e2.scenario, e2.world, 1, bad));
  bad = {};
  bad.replan_on_alpha_change = 2;  // a weight moves by at most 1
  EXPECT_FALSE(run_closed_loop(e2.scenario, e2.world, 1, bad));
  bad = {};
  bad.nominal_imu_period = 0.3;  // does not divide the 1 s keyframe period
  EXPECT_FALSE(ScenarioPlanner::create(e2.scenario, e2.world, bad));
}

// The planning problem of robot 1 alone at keyframe 0, at `xy` heading
// east at its speed, 100 m up.
Result<PlanningProblem> problem_heading_east(const ScenarioPlanner& planner,
                                             const PlannedRobot& robot, const Eigen::Vector2d& xy) {
  graph::Values estimate;
  geometry::NavState x;
  x.p_WB = Eigen::Vector3d(xy.x(), xy.y(), 100);
  x.v_WB = Eigen::Vector3d(robot.robot->motion.speed, 0, 0);
  estimate.insert_or_assign(graph::Key::nav_state(1, 0), x);
  estimate.insert_or_assign(graph::Key::calibration(1, 0), geometry::ImuCalibration{});
  return planner.problem(estimate, 0, {robot});
}

// A robot 60 m beside a via point (flying east, the point on its left)
// has it inside its turning circle (radius 150 m): its flight gives the
// via point up after a full turn (motion::fly), so the route through it is
// left out of the problem, and counted; every other route stays.
TEST(ClosedLoop, RoutesThroughAWaypointInsideTheTurningCircleAreLeftOut) {
  Loaded e2 = load("e2_goal_vs_calibration.json", "online_calibration");
  auto planner = ScenarioPlanner::create(e2.scenario, e2.world, {});
  ASSERT_TRUE(planner) << planner.status().to_string();
  const PlannedRobot robot{&e2.scenario.robots[0], e2.world.spec.region("goal"), 0};
  const auto problem_at = [&](const Eigen::Vector2d& xy) {
    return problem_heading_east(*planner, robot, xy);
  };
  const Eigen::Vector2d start = robot.robot->motion.start_xy;
  auto from_start = problem_at(start);
  ASSERT_TRUE(from_start) << from_start.status().to_string();
  ASSERT_TRUE(from_start->invalid_start.empty()) << from_start->invalid_start;
  EXPECT_EQ(from_start->dropped_routes, 0);
  const std::vector<planning::CandidateRoute>& routes = from_start->routes[0];
  const auto via = std::find_if(routes.begin(), routes.end(), [](const auto& r) {
    return r.family.rfind("via ", 0) == 0 && r.waypoints.size() == 2;
  });
  ASSERT_NE(via, routes.end());
  const Eigen::Vector2d point = via->waypoints[0];
  auto beside = problem_at(point - Eigen::Vector2d(0, 60));
  ASSERT_TRUE(beside) << beside.status().to_string();
  ASSERT_TRUE(beside->invalid_start.empty()) << beside->invalid_start;
  EXPECT_GE(beside->dropped_routes, 1);
  ASSERT_EQ(beside->candidates[0].size(), beside->routes[0].size());
  EXPECT_GT(beside->routes[0].size(), 0u);
  for (std::size_t i = 0; i < beside->routes[0].size(); ++i) {
    EXPECT_EQ(beside->candidates[0][i].waypoints_missed, 0) << i;
    EXPECT_NE(beside->routes[0][i].waypoints[0], point) << i;
  }
}

// Where every route of a robot gives a waypoint up, the robot has no
// candidate left: the problem is an invalid start naming it (the plan then
// records that status, the robot flies on).
TEST(ClosedLoop, ARobotWhoseEveryRouteGivesAWaypointUpIsAnInvalidStart) {
  Loaded e2 = load("e2_goal_vs_calibration.json", "online_calibration");
  ClosedLoopOptions options;
  options.candidates.straight = 1;  // the direct route alone
  options.candidates.per_via_region = 0;
  auto planner = ScenarioPlanner::create(e2.scenario, e2.world, options);
  ASSERT_TRUE(planner) << planner.status().to_string();
  const PlannedRobot robot{&e2.scenario.robots[0], e2.world.spec.region("goal"), 0};
  const Eigen::Vector2d goal = robot.goal->area.center();
  const auto problem_at = [&](const Eigen::Vector2d& xy) {
    return problem_heading_east(*planner, robot, xy);
  };
  // From far west of the goal the direct route reaches it.
  auto far = problem_at(goal - Eigen::Vector2d(1000, 0));
  ASSERT_TRUE(far) << far.status().to_string();
  ASSERT_TRUE(far->invalid_start.empty()) << far->invalid_start;
  ASSERT_EQ(far->candidates.size(), 1u);
  EXPECT_EQ(far->candidates[0].size(), 1u);
  EXPECT_EQ(far->dropped_routes, 0);
  // 60 m beside it, heading east, the goal is inside the left turning
  // circle (radius speed / max turn rate, well over 60 m): never reached.
  const double radius = robot.robot->motion.speed / robot.robot->motion.max_turn_rate;
  ASSERT_GT(radius, 2 * 60.0);
  auto beside = problem_at(goal - Eigen::Vector2d(0, 60));
  ASSERT_TRUE(beside) << beside.status().to_string();
  EXPECT_EQ(beside->dropped_routes, 1);
  EXPECT_TRUE(beside->candidates.empty());
  EXPECT_NE(beside->invalid_start.find("robot 1: every one of its 1 candidate routes gives a "
                                       "waypoint up"),
            std::string::npos)
      << beside->invalid_start;
}

}  // namespace
}  // namespace cobsp::sim

namespace cobsp::sim {
namespace {

// Expendable-MR's stopping rule: once a plan predicts the strategic robot at
// its goal with a position sigma below expendable_stop_sigma, the expendable
// robot is no longer planned.
TEST(ClosedLoop, ExpendableRobotStopsOnceTheStrategicOneIsLocalised) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  ASSERT_TRUE(base);
  Scenario e5 = *with_variant(*base, "full");
  e5.duration = 41;  // plans at 0, 20 and 40 s
  const World world = *generate_world(e5.world, e5.seed);
  ClosedLoopOptions options = closed_loop_options(e5, planning::PlanningMethod::kExpendableMr);
  options.decision.time_limit = 3600;  // s: all 400 combinations in any build
  // m: the first plan predicts robot 1 at ~120 m at the goal (nothing
  // mapped ahead of it yet), the second at ~60 m.
  options.expendable_stop_sigma = 90;
  auto run = run_closed_loop(e5, world, run_seed(e5, 0), options);
  ASSERT_TRUE(run) << run.status().to_string();
  ASSERT_EQ(run->plans.size(), 3u);
  EXPECT_EQ(run->plans[0].robots, (std::vector<std::uint32_t>{1, 2}));
  EXPECT_EQ(run->plans[0].evaluated + run->plans[0].pruned, 400);
  EXPECT_TRUE(run->plans[0].certified);
  EXPECT_GT(std::sqrt(run->plans[0].predicted.at(0).position_trace / 3), 90);
  EXPECT_LT(std::sqrt(run->plans[1].predicted.at(0).position_trace / 3), 90);
  EXPECT_EQ(run->plans[1].robots, (std::vector<std::uint32_t>{1, 2}));
  EXPECT_EQ(run->plans[2].robots, (std::vector<std::uint32_t>{1})) << "robot 2 has stopped";
  EXPECT_EQ(run->plans[2].evaluated + run->plans[2].pruned, 20);
  ClosedLoopOptions never = options;
  never.expendable_stop_sigma = 0;
  never.decision.threads = 2;  // and planned on two threads: the same plans
  auto helped = run_closed_loop(e5, world, run_seed(e5, 0), never);
  ASSERT_TRUE(helped);
  EXPECT_EQ(helped->plans[2].robots, (std::vector<std::uint32_t>{1, 2}));
  for (std::size_t i = 0; i < 2; ++i) {  // the same flight until the rule applies
    const PlanRecord &a = run->plans[i], &b = helped->plans[i];
    EXPECT_EQ(b.families, a.families);
    EXPECT_EQ(b.cost, a.cost);  // bitwise
    EXPECT_EQ(b.evaluated, a.evaluated);
    ASSERT_EQ(b.alternatives.size(), a.alternatives.size());
    for (std::size_t j = 0; j < a.alternatives.size(); ++j) {
      EXPECT_EQ(b.alternatives[j].choice, a.alternatives[j].choice);
      EXPECT_EQ(b.alternatives[j].cost, a.alternatives[j].cost);
    }
  }
}

// The decision check of the closed loop: E5's first team plan, both
// methods, also decided by the naive evaluator's exhaustive search; the
// same choice (or a tie the reference cannot order), recorded in plans.json,
// and the plan itself unchanged by the check.
TEST(ClosedLoop, TeamDecisionsAgreeWithNaiveExhaustiveSearch) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  ASSERT_TRUE(base);
  Scenario e5 = *with_variant(*base, "full");
  e5.duration = 1;  // the plan at 0 s
  const World world = *generate_world(e5.world, e5.seed);
  for (planning::PlanningMethod method :
       {planning::PlanningMethod::kExpendableMr, planning::PlanningMethod::kBspMr}) {
    ClosedLoopOptions options = closed_loop_options(e5, method);
    options.decision.time_limit = 3600;  // s
    options.decision.threads = 2;
    auto plain = run_closed_loop(e5, world, run_seed(e5, 0), options);
    options.check_against_naive = true;
    auto checked = run_closed_loop(e5, world, run_seed(e5, 0), options);
    ASSERT_TRUE(plain && checked) << checked.status().to_string();
    ASSERT_EQ(checked->plans.size(), 1u);
    const PlanRecord& p = checked->plans[0];
    EXPECT_FALSE(plain->plans[0].naive_check);
    ASSERT_TRUE(p.naive_check);
    std::printf("%s at keyframe 0: %s (naive exhaustive search %.1f s; certified %ld of 400)\n",
                planning::to_string(method), planning::to_string(p.naive_check->verdict),
                p.naive_seconds, p.evaluated);
    EXPECT_TRUE(p.naive_check->verdict == planning::DecisionAgreement::Verdict::kSame ||
                p.naive_check->verdict == planning::DecisionAgreement::Verdict::kTie);
    EXPECT_GT(p.naive_seconds, 0.0);
    EXPECT_EQ(p.cost, plain->plans[0].cost);  // bitwise: the check changes no plan
    EXPECT_EQ(p.families, plain->plans[0].families);
    const nlohmann::json j = plan_record_json(p);
    EXPECT_EQ(j.at("naive_check").at("verdict"), planning::to_string(p.naive_check->verdict));
    EXPECT_EQ(j.at("naive_check").at("naive_choice").size(), 2u);
    EXPECT_FALSE(plan_record_json(plain->plans[0]).contains("naive_check"));
  }
  // A check that could not be made is recorded as such.
  PlanRecord failed;
  failed.naive_check_error = "the naive exhaustive search: no combination evaluated";
  const nlohmann::json j = plan_record_json(failed);
  EXPECT_EQ(j.at("naive_check").at("verdict"), "error");
  EXPECT_EQ(j.at("naive_check").at("error"), failed.naive_check_error);
}

// A larger team: E5 with a second expendable robot (60 m north of robot
// 1, mirroring robot 2's detour). With 20 candidates each (8000
// combinations) the certified search finds the optimum (coordinate descent
// without it); with 10 each (1000) descent and the certified search reach
// exhaustive search's optimum on the same belief.
TEST(ClosedLoop, ThreeRobotTeamPlansByCoordinateDescent) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  ASSERT_TRUE(base);
  Scenario e5 = *with_variant(*base, "full");
  ASSERT_EQ(e5.robots.size(), 2u);
  RobotScenario third = e5.robots[1];
  third.id = 3;
  third.motion.start_xy.y() = -third.motion.start_xy.y();
  for (Eigen::Vector2d& w : third.motion.waypoints) w.y() = -w.y();
  e5.robots.push_back(third);
  e5.duration = 1;  // the plan at keyframe 0
  const World world = *generate_world(e5.world, e5.seed);
  ClosedLoopOptions options = closed_loop_options(e5, planning::PlanningMethod::kExpendableMr);
  options.decision.time_limit = 3600;  // s: never approximate, in any build
  const auto first_plan = [&](const ClosedLoopOptions& o) {
    auto run = run_closed_loop(e5, world, run_seed(e5, 0), o);
    EXPECT_TRUE(run) << run.status().to_string();
    EXPECT_EQ(run->plans.size(), 1u);
    EXPECT_EQ(run->plans[0].robots, (std::vector<std::uint32_t>{1, 2, 3}));
    EXPECT_EQ(run->plans[0].status, planning::PlanStatus::kSolved);
    return run->plans[0];
  };
  const PlanRecord certified_twenty = first_plan(options);
  EXPECT_TRUE(certified_twenty.certified);
  EXPECT_EQ(certified_twenty.evaluated + certified_twenty.pruned, 8000);
  ClosedLoopOptions uncertified = options;
  uncertified.decision.certified = false;
  const PlanRecord twenty = first_plan(uncertified);
  EXPECT_LT(twenty.evaluated, 400) << "coordinate descent, not 8000 combinations";
  EXPECT_LE(certified_twenty.cost, twenty.cost) << "the optimum, at most descent's";
  options.candidates.straight = uncertified.candidates.straight = 5;
  options.candidates.per_via_region = uncertified.candidates.per_via_region = 5;
  const PlanRecord all = first_plan(uncertified);
  EXPECT_EQ(all.evaluated, 1000);
  const PlanRecord certified = first_plan(options);
  EXPECT_TRUE(certified.certified);
  EXPECT_EQ(certified.families, all.families);
  EXPECT_EQ(certified.cost, all.cost);  // the same evaluation of the same combination
  uncertified.decision.max_exhaustive = 1;
  const PlanRecord descent = first_plan(uncertified);
  EXPECT_LT(descent.evaluated, 1000);
  EXPECT_EQ(descent.families, all.families);
  EXPECT_NEAR(descent.cost, all.cost, 1e-12 * std::abs(all.cost));
  std::printf(
      "E5 with three robots, 20 candidates each: certified %s / %s / %s after %ld of 8000 "
      "evaluations (%.2f s), cost %.6f; descent %ld evaluations, cost %.6f; 10 each: certified "
      "%ld evaluations, descent %ld, cost %.6f, exhaustive 1000, cost %.6f\n",
      certified_twenty.families[0].c_str(), certified_twenty.families[1].c_str(),
      certified_twenty.families[2].c_str(), certified_twenty.evaluated,
      certified_twenty.search_seconds, certified_twenty.cost, twenty.evaluated, twenty.cost,
      certified.evaluated, descent.evaluated, descent.cost, all.cost);
}

}  // namespace
}  // namespace cobsp::sim
