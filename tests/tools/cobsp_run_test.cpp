// `cobsp run` as a user runs it: the team over DDS in one process writes the
// same outputs as `cobsp sim` (every CSV, SVG and summary byte for byte,
// plans.json but its wall-clock fields), exits 0 and prints the same
// summaries; bad arguments exit 2 with a message.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "run_outputs.hpp"
#include "tool_run.hpp"

namespace cobsp::testing {
namespace {

namespace fs = std::filesystem;

const std::string kTool = COBSP_TOOL;
const std::string kScenarios = COBSP_SCENARIO_DIR;
const std::string kOut = COBSP_TEST_OUTPUT_DIR;

class CobspRun : public ::testing::TestWithParam<bool> {};

// In one process (mixed vendors) and as processes (Cyclone DDS).
TEST_P(CobspRun, WritesWhatCobspSimWrites) {
  const std::vector<std::string> args{kScenarios + "/e5_expendable_vs_bsp_mr.json",
                                      "--variant", "dark_corridor", "--plan", "Expendable-MR",
                                      "--runs", "1", "--duration", "25", "--replan", "10"};
  const std::string out = kOut + (GetParam() ? "/processes" : "/in_process");
  const std::string sim_dir = out + "/sim", run_dir = out + "/run";
  fs::remove_all(out);
  std::vector<std::string> sim{kTool, "sim"};
  std::vector<std::string> run{kTool, "run", "--domain", GetParam() ? "30" : "29", "--backend"};
  if (GetParam()) {
    run.insert(run.end(), {"cyclone", "--processes"});
  } else {
    run.push_back("mixed");
  }
  sim.insert(sim.end(), args.begin(), args.end());
  run.insert(run.end(), args.begin(), args.end());
  sim.insert(sim.end(), {"--out", sim_dir});
  run.insert(run.end(), {"--out", run_dir});
  const ToolRun a = run_tool(sim);
  const ToolRun b = run_tool(run);
  ASSERT_EQ(a.exit_code, 0) << a.stdout_text;
  ASSERT_EQ(b.exit_code, 0) << b.stdout_text;
  ASSERT_TRUE(a.json.is_array() && b.json.is_array());
  EXPECT_EQ(summaries_without_times(a.json), summaries_without_times(b.json));
  EXPECT_EQ(a.rest, b.rest);  // the outcome table
  // summary, stats, runs/run_000.csv, plans.json, plots
  EXPECT_GE(expect_same_outputs(sim_dir, run_dir), 8);
}

INSTANTIATE_TEST_SUITE_P(Team, CobspRun, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "processes" : "in_process"; });

TEST(CobspRunArguments, BadArgumentsExitTwoWithAMessage) {
  const std::string e5 = kScenarios + "/e5_expendable_vs_bsp_mr.json";
  const auto expect_refused = [](const std::vector<std::string>& argv, const std::string& why) {
    const ToolRun r = run_tool(argv, std::chrono::seconds(60), true);
    EXPECT_EQ(r.exit_code, 2) << r.stdout_text;
    EXPECT_NE(r.stdout_text.find(why), std::string::npos) << r.stdout_text;
  };
  expect_refused({kTool, "run", e5, "--runs", "1"}, "give --plan METHOD");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--backend", "zenoh"},
                 "backend 'zenoh': fastdds, cyclone or mixed");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--live", "--speed", "0"},
                 "speed in (0, 100]");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--live", "--speed", "1000"},
                 "speed in (0, 100]");
  expect_refused({kTool, "fly"}, "usage: cobsp run FILE");
  expect_refused({kTool, "run", kScenarios + "/missing.json", "--plan", "BSP-MR"}, "missing.json");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--team-hosts", "10.0.0.1,,10.0.0.2"},
                 "entry '' is not an IPv4 address");
  // 203.0.113.0/24 is TEST-NET-3: never an address of this host.
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--team-hosts", "203.0.113.1,203.0.113.2"},
                 "none is an address of this host");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--launch", "2=ssh robot2"},
                 "--launch needs --processes");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--processes", "--launch", "rover=ssh r"},
                 "node 'rover' is neither a robot id nor 'planner'");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--processes", "--launch", "planner="},
                 "the prefix of node 'planner' is empty");
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--run-id", "a b"}, "--run-id");
  expect_refused({kTool, "status"}, "--run-id ID is needed");
  expect_refused({kTool, "status", "--run-id", "x", "--for", "0"}, "--for must be");
  expect_refused({kTool, "status", "--run-id", "x", "--backend", "zenoh"},
                 "backend 'zenoh': fastdds or cyclone");
  expect_refused({kTool, "echo", "bogus", "--run-id", "x"}, "topic 'bogus': one of sensors");
  expect_refused({kTool, "echo", "belief"}, "give TOPIC");
  expect_refused({kTool, "echo", "belief", "--run-id", "x", "--count", "0"}, "--count must be");
  // A run nobody runs: exit 1, an empty status and the reason.
  const ToolRun nobody =
      run_tool({kTool, "status", "--run-id", "nobody_runs_this", "--domain", "37", "--for", "0.3"});
  EXPECT_EQ(nobody.exit_code, 1);
  ASSERT_TRUE(nobody.json.is_object()) << nobody.stdout_text;
  EXPECT_TRUE(nobody.json["robots"].empty());
  EXPECT_EQ(nobody.json["run_id"], "nobody_runs_this");
}

}  // namespace
}  // namespace cobsp::testing
