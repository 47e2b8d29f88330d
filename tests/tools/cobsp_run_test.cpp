// `cobsp run` as a user runs it: the team over DDS in one process writes the
// same outputs as `cobsp sim` (every CSV, SVG and summary byte for byte,
// plans.json but its wall-clock fields), exits 0 and prints the same
// summaries; bad arguments exit 2 with a message.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tool_run.hpp"

namespace cobsp::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kTool = COBSP_TOOL;
const std::string kScenarios = COBSP_SCENARIO_DIR;
const std::string kOut = COBSP_TEST_OUTPUT_DIR;

std::string contents(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json without_wall_clock(json plans) {
  for (json& run : plans) {
    for (json& p : run) {
      for (const char* k : {"seconds", "setup_seconds", "search_seconds"}) p.erase(k);
    }
  }
  return plans;
}

json without_times(json summaries) {
  for (json& s : summaries) {
    s.erase("seconds");
    s.erase("output");
  }
  return summaries;
}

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
  EXPECT_EQ(without_times(a.json), without_times(b.json));
  EXPECT_EQ(a.rest, b.rest);  // the outcome table
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(sim_dir)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), sim_dir);
    ASSERT_TRUE(fs::exists(run_dir / rel)) << rel;
    if (rel.filename() == "plans.json") {
      EXPECT_EQ(without_wall_clock(json::parse(contents(e.path()))),
                without_wall_clock(json::parse(contents(run_dir / rel))));
    } else {
      EXPECT_EQ(contents(e.path()), contents(run_dir / rel)) << rel;
    }
    ++files;
  }
  EXPECT_GE(files, 8);  // summary, stats, runs/run_000.csv, plans.json, plots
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
  expect_refused({kTool, "run", e5, "--plan", "BSP-MR", "--live"}, "is not built yet");
  expect_refused({kTool, "fly"}, "usage: cobsp run FILE");
  expect_refused({kTool, "run", kScenarios + "/missing.json", "--plan", "BSP-MR"}, "missing.json");
}

}  // namespace
}  // namespace cobsp::testing
