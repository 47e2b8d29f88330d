// cobsp-sim as a user runs it: every scenario file with all its variants and
// the reduced CI run count, and the closed loop from the command line. Each
// test checks the exit code and the claims docs/results.md makes, on the
// JSON summaries the tool prints (one per variant, and per method in closed
// loop).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "tool_run.hpp"

namespace cobsp::testing {
namespace {

using nlohmann::json;

const std::string kTool = COBSP_SIM_TOOL;
const std::string kScenarios = COBSP_SCENARIO_DIR;
const std::string kOut = COBSP_TEST_OUTPUT_DIR;

ToolRun run_sim(const std::string& file, const std::vector<std::string>& args) {
  std::vector<std::string> argv{kTool, kScenarios + "/" + file + ".json"};
  argv.insert(argv.end(), args.begin(), args.end());
  ToolRun run = run_tool(argv);
  EXPECT_EQ(run.exit_code, 0) << run.stdout_text;
  EXPECT_TRUE(run.json.is_array()) << run.stdout_text;
  if (run.json.is_array()) {
    for (const json& s : run.json) {
      EXPECT_EQ(s.value("retired_landmarks", -1), 0)
          << s.value("variant", "") << ": landmarks thrown behind their cameras";
    }
  }
  return run;
}

// Every variant of the file, passive, with its CI run count.
ToolRun run_all_variants(const std::string& file) {
  return run_sim(file, {"--all-variants", "--ci", "--out", kOut + "/" + file});
}

const json& summary_of(const ToolRun& run, const std::string& variant,
                       const std::string& method = "") {
  static const json kNone = json::object();
  if (!run.json.is_array()) return kNone;
  for (const json& s : run.json) {
    if (s.value("variant", "") == variant && s.value("method", "") == method) return s;
  }
  ADD_FAILURE() << "no summary for variant '" << variant << "' method '" << method << "'";
  return kNone;
}

// A robot's number at a JSON pointer below its summary entry ("/final/
// position_sigma_m"); NaN when missing, so that comparisons fail.
double robot_value(const json& summary, std::uint32_t robot, const std::string& pointer) {
  if (summary.contains("robots")) {
    for (const json& r : summary["robots"]) {
      if (r.value("robot", 0u) == robot) return number_at(r, pointer);
    }
  }
  ADD_FAILURE() << "no robot " << robot << " in " << summary.value("variant", "?");
  return std::numeric_limits<double>::quiet_NaN();
}

TEST(CobspSim, ConsistencyPositionNeesInsideTheBand) {
  const ToolRun run = run_all_variants("consistency_straight");
  for (const char* v : {"attitude_prior_1e-3", "attitude_prior_1e-2", "outliers_5pct_gate_huber"}) {
    const json& s = summary_of(run, v);
    ASSERT_TRUE(s.contains("nees_band_95")) << v;
    const double nees = robot_value(s, 1, "/mean_nees_position");
    EXPECT_GT(nees, s["nees_band_95"][0].get<double>()) << v;
    EXPECT_LT(nees, s["nees_band_95"][1].get<double>()) << v;
  }
}

// E1: only an accurate region calibrates the accelerometers; a coarse one
// still updates position; the gyro drift is not calibrated by any.
TEST(CobspSim, E1OnlyAnAccurateRegionCalibratesTheAccelerometers) {
  const ToolRun run = run_all_variants("e1_known_region");
  const auto bias = [&](const char* v) {
    return robot_value(summary_of(run, v), 1, "/final/accel_bias_sigma_m_s2");
  };
  const auto position = [&](const char* v) {
    return robot_value(summary_of(run, v), 1, "/final/position_sigma_m");
  };
  const auto drift = [&](const char* v) {
    return robot_value(summary_of(run, v), 1, "/final/gyro_drift_sigma_rad_s");
  };
  EXPECT_GT(bias("no_region") / bias("sigma_1e-5"), 10.0);
  EXPECT_LT(bias("no_region") / bias("sigma_10"), 1.5);
  EXPECT_LE(bias("sigma_1e-5"), bias("sigma_1e-1"));
  EXPECT_LT(bias("sigma_1e-1"), bias("sigma_10"));
  EXPECT_LT(bias("sigma_10"), bias("no_region"));
  EXPECT_GT(position("no_region") / position("sigma_10"), 1.5);
  EXPECT_LT(drift("no_region") / drift("sigma_1e-5"), 1.5);
}

// E2 passive: the detour through the known region ends with a much lower
// accelerometer-bias sigma and a lower position sigma at the goal.
TEST(CobspSim, E2DetourCalibratesAndLocalisesBetterAtTheGoal) {
  const ToolRun run = run_all_variants("e2_goal_vs_calibration");
  const json& straight = summary_of(run, "reaching_goal");
  const json& detour = summary_of(run, "online_calibration");
  EXPECT_LT(robot_value(detour, 1, "/final/accel_bias_sigma_m_s2"),
            robot_value(straight, 1, "/final/accel_bias_sigma_m_s2") / 10);
  EXPECT_LT(robot_value(detour, 1, "/goal/position_sigma_at_goal_m"),
            robot_value(straight, 1, "/goal/position_sigma_at_goal_m") / 5);
  EXPECT_GT(robot_value(detour, 1, "/goal/length_to_goal_m"),
            robot_value(straight, 1, "/goal/length_to_goal_m"));
}

// E3 passive: at the goal, via the accurate region < via the coarse one <
// straight.
TEST(CobspSim, E3PathsOrderedAsTheThesisMethods) {
  const ToolRun run = run_all_variants("e3_bsp_vs_calib");
  const auto at_goal = [&](const char* v) {
    return robot_value(summary_of(run, v), 1, "/goal/position_sigma_at_goal_m");
  };
  EXPECT_LT(at_goal("via_accurate"), at_goal("via_coarse"));
  EXPECT_LT(at_goal("via_coarse"), at_goal("shortest_path"));
}

// E4: robot 1 gains from robot 2's known region only through correlation.
TEST(CobspSim, E4IndirectUpdateOnlyThroughCorrelation) {
  const ToolRun run = run_all_variants("e4_indirect_cooperation");
  const auto final_sigma = [&](const char* v) {
    return robot_value(summary_of(run, v), 1, "/final/position_sigma_m");
  };
  const double alone = final_sigma("robot1_alone");
  EXPECT_NEAR(final_sigma("uncorrelated") / alone, 1.0, 1e-3);
  EXPECT_LT(final_sigma("highest_correlation"), 0.5 * alone);
  EXPECT_LT(final_sigma("common_cooperation"), 0.5 * alone);
  EXPECT_LT(final_sigma("shortest_path"), 0.75 * alone);
}

// E5 passive: the strategic robot on the direct route reaches the goal far
// worse localised when the route is dark.
TEST(CobspSim, E5DarkCorridorDriftsOnTheDirectRoute) {
  // The two variants compared, not all four (half the test's time).
  const ToolRun run = run_sim(
      "e5_expendable_vs_bsp_mr",
      {"--variant", "dark_corridor", "--variant", "full", "--ci", "--out", kOut + "/e5_passive"});
  EXPECT_GT(robot_value(summary_of(run, "dark_corridor"), 1, "/goal/position_sigma_at_goal_m"),
            3 * robot_value(summary_of(run, "full"), 1, "/goal/position_sigma_at_goal_m"));
}

// E3 closed loop, one run per method: every method reaches the goal;
// BSP-Calib flies the longest path and arrives best localised.
TEST(CobspSim, E3ClosedLoopBspCalibLongestAndBestLocalised) {
  const ToolRun run = run_sim(
      "e3_bsp_vs_calib", {"--variant", "shortest_path", "--plan", "Shortest-Path", "--plan", "BSP",
                          "--plan", "BSP-Calib", "--runs", "1", "--out", kOut + "/e3_closed_loop"});
  const auto value = [&](const char* method, const std::string& pointer) {
    return robot_value(summary_of(run, "shortest_path", method), 1, pointer);
  };
  for (const char* m : {"Shortest-Path", "BSP", "BSP-Calib"}) {
    EXPECT_EQ(value(m, "/goal/runs_reached"), 1.0) << m;
  }
  EXPECT_GT(value("BSP-Calib", "/goal/length_to_goal_m"),
            value("Shortest-Path", "/goal/length_to_goal_m") + 100);
  EXPECT_GT(value("BSP-Calib", "/goal/length_to_goal_m"), value("BSP", "/goal/length_to_goal_m"));
  for (const char* m : {"Shortest-Path", "BSP"}) {
    EXPECT_LT(value("BSP-Calib", "/goal/position_sigma_at_goal_m"),
              value(m, "/goal/position_sigma_at_goal_m"))
        << m;
  }
  EXPECT_EQ(run.rest.find("FAILED"), std::string::npos) << run.rest;
}

// A quarter of the README's main command (E5, full environment,
// Expendable-MR): the strategic robot goes straight to the goal, the
// expendable one through the known region, and the strategic robot's
// accelerometers end calibrated through their correlation (it never sees
// the region itself).
TEST(CobspSim, E5ClosedLoopExpendableMrSendsTheStrategicRobotStraight) {
  const ToolRun run =
      run_sim("e5_expendable_vs_bsp_mr", {"--variant", "full", "--plan", "Expendable-MR", "--runs",
                                          "1", "--out", kOut + "/e5_closed_loop"});
  const json& s = summary_of(run, "full", "Expendable-MR");
  EXPECT_EQ(robot_value(s, 1, "/goal/runs_reached"), 1.0);
  EXPECT_LT(robot_value(s, 1, "/goal/length_to_goal_m"), 2100.0);  // straight: ~1960 m
  // The expendable robot went through the known region: it ends localised
  // to a fraction of the strategic robot's sigma.
  EXPECT_LT(robot_value(s, 2, "/final/position_sigma_m"),
            0.2 * robot_value(s, 1, "/final/position_sigma_m"));
  EXPECT_LT(robot_value(s, 1, "/final/accel_bias_sigma_m_s2"), 0.01 * 9.80665 / 10);
  EXPECT_EQ(run.rest.find("FAILED"), std::string::npos) << run.rest;
}

// The plan that had combinations the fast evaluator could not evaluate
// (issue 20: E5 dark corridor, Expendable-MR, seed 0, keyframe 120: a
// candidate flying the corridor on the IMU alone had an indefinite summary
// in information form): every plan of the first 122 s, searched
// exhaustively, evaluates every combination (400 where no route is left
// out; at keyframe 120 each robot's six routes through a via point inside
// its turning circle are: 14 x 14).
TEST(CobspSim, E5DarkCorridorPlansEvaluateEveryCombination) {
  const std::string out = kOut + "/e5_dark_corridor_plans";
  const ToolRun run = run_sim("e5_expendable_vs_bsp_mr",
                              {"--variant", "dark_corridor", "--plan", "Expendable-MR", "--runs",
                               "1", "--duration", "122", "--exhaustive", "--out", out});
  std::ifstream in(out + "/dark_corridor/Expendable-MR/plans.json");
  ASSERT_TRUE(in);
  const json runs = json::parse(in);  // per run, its plans
  ASSERT_TRUE(runs.is_array() && runs.size() == 1u && runs[0].is_array());
  bool at_120 = false;
  for (const json& plan : runs[0]) {
    const int keyframe = plan.value("keyframe", -1);
    at_120 = at_120 || keyframe == 120;
    EXPECT_EQ(plan.value("status", ""), "solved") << "keyframe " << keyframe;
    EXPECT_EQ(plan.value("message", "?"), "") << "keyframe " << keyframe;
    long combinations = 1, routes = 0;
    for (const json& n : plan["candidates"]) {
      combinations *= n.get<long>();
      routes += n.get<long>();
    }
    EXPECT_EQ(routes + plan.value("dropped_routes", -1), 40) << "keyframe " << keyframe;
    if (keyframe == 120) {
      EXPECT_EQ(combinations, 196);
    }
    EXPECT_EQ(plan.value("evaluated", 0), combinations) << "keyframe " << keyframe;
    EXPECT_EQ(plan.value("pruned", -1), 0) << "keyframe " << keyframe;
    EXPECT_EQ(static_cast<long>(plan["alternatives"].size()), combinations)
        << "keyframe " << keyframe;
  }
  EXPECT_TRUE(at_120);
}

// A malformed copy of a scenario file, one per kind of field (number,
// integer, string, array, object, boolean, name) and one that is not JSON:
// exit code 2 and an error naming the file and the field.
TEST(CobspSim, MalformedScenarioFieldIsAClearErrorWithExitCode2) {
  // The files are written first (the tool's runs write nothing here).
  std::filesystem::create_directories(kOut);
  std::ifstream in(kScenarios + "/e1_known_region.json");
  ASSERT_TRUE(in);
  const json base = json::parse(in);
  struct Case {
    std::string name;
    std::function<void(json&)> change;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"number", [](json& j) { j["robots"][0]["speed_m_s"] = "fast"; },
       "field 'robots[0].speed_m_s' must be a number"},
      {"integer", [](json& j) { j["seed"] = 1.5; }, "field 'seed'"},
      {"array",
       [](json& j) {
         j["world"]["area_m"] = {0, 0, 10};
       },
       "field 'world.area_m'"},
      {"object", [](json& j) { j["imu"] = 3; }, "field 'imu'"},
      {"string", [](json& j) { j["world"]["regions"][0]["kind"] = "shiny"; },
       "field 'world.regions[0].kind'"},
      {"unknown", [](json& j) { j["robots"][0]["sped_m_s"] = 12; },
       "field 'robots[0].sped_m_s' is unknown"},
      {"negative", [](json& j) { j["world"]["regions"][0]["prior_sigma_m"] = -1; },
       "field 'world' world.regions[0] (known): a known region needs prior_sigma_m > 0"},
  };
  for (const Case& c : cases) {
    json j = base;
    c.change(j);
    const std::string file = kOut + "/malformed_" + c.name + ".json";
    std::ofstream(file, std::ios::trunc) << j.dump(1);
    const ToolRun run = run_tool({kTool, file, "--runs", "1", "--out", kOut + "/malformed"},
                                 std::chrono::seconds(60), /*merge_stderr=*/true);
    EXPECT_EQ(run.exit_code, 2) << c.name;
    EXPECT_NE(run.stdout_text.find(file + ": " + c.expected), std::string::npos)
        << c.name << ": " << run.stdout_text;
    EXPECT_FALSE(std::filesystem::exists(kOut + "/malformed")) << c.name << ": wrote output";
  }
  const std::string not_json = kOut + "/malformed_not_json.json";
  std::ofstream(not_json, std::ios::trunc) << "{\"name\": ";
  const ToolRun run = run_tool({kTool, not_json}, std::chrono::seconds(60), true);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.stdout_text.find(not_json), std::string::npos) << run.stdout_text;
}

}  // namespace
}  // namespace cobsp::testing
