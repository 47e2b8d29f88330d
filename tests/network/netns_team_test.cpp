// The team across hosts: deploy/netns-team.sh makes three network
// namespaces on a bridge (private /dev/shm each, the unicast-peer scope),
// the runner on host 1, robot 1's estimator on host 2, robot 2's and the
// planner on host 3, and `cobsp run` must write exactly what `cobsp sim`
// writes in memory — on a clean link, with 20% of the packets dropped on
// every host's link, and with host 3 cut off for 30 s mid-run (longer than
// either vendor's participant lease). Every batch crossed the link once
// (the runner on host 1 received robots x keyframes batches, no two the
// same); RTPS crossed between every pair of hosts and none left the
// namespaces. Needs root (CI runs as root); skipped otherwise.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <regex>
#include <string>

#include "run_outputs.hpp"
#include "tool_run.hpp"

namespace cobsp::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kTool = COBSP_TOOL;
const std::string kScript = COBSP_NETNS_TEAM;
const std::string kScenarios = COBSP_SCENARIO_DIR;
const std::string kOut = COBSP_TEST_OUTPUT_DIR;

const std::vector<std::string> kRun{kScenarios + "/e5_expendable_vs_bsp_mr.json",
                                    "--variant", "dark_corridor", "--plan", "Expendable-MR",
                                    "--runs", "1", "--duration", "25", "--replan", "10"};

// The in-memory closed loop into `dir` (ctest runs each case as its own
// process, possibly beside another: each case has its own).
fs::path in_memory_outputs(const fs::path& dir) {
  std::vector<std::string> argv{kTool, "sim"};
  argv.insert(argv.end(), kRun.begin(), kRun.end());
  argv.insert(argv.end(), {"--out", dir.string()});
  const ToolRun r = run_tool(argv);
  EXPECT_EQ(r.exit_code, 0) << r.stdout_text;
  return dir;
}

// The last "transport counters" line of the runner's stderr.
json transport_counters(const fs::path& log) {
  const std::string text = file_contents(log);
  const std::string marker = "transport counters";
  const std::size_t at = text.rfind(marker);
  if (at == std::string::npos) return nullptr;
  const std::size_t brace = text.find('{', at);
  const std::size_t end = text.find('\n', brace);
  return json::parse(text.substr(brace, end - brace), nullptr, false);
}

struct NetnsCase {
  std::string name;
  std::vector<std::string> script_options;
  std::string backend;
  int domain;
  bool units = false;  // services started alone, cobsp-sensors attached
};

// `cobsp run` through the script, or the services as units (each its own
// command with the same arguments, cobsp-sensors recording the run).
std::vector<std::string> team_command(const NetnsCase& c, const fs::path& out) {
  std::vector<std::string> argv{kScript, "--out-dir", (out / "net").string()};
  argv.insert(argv.end(), c.script_options.begin(), c.script_options.end());
  if (!c.units) {
    argv.insert(argv.end(), {"--", kTool, "run", "--backend", c.backend, "--domain",
                             std::to_string(c.domain)});
    argv.insert(argv.end(), kRun.begin(), kRun.end());
    argv.insert(argv.end(), {"--out", (out / "run").string()});
    return argv;
  }
  argv.insert(argv.end(), {"--attach", fs::path(kTool).parent_path().string(), "--place", "1=2",
                           "--place", "2=3", "--place", "planner=3", "--",
                           kScenarios + "/e5_expendable_vs_bsp_mr.json", "--variant",
                           "dark_corridor", "--run", "0", "--method", "Expendable-MR",
                           "--duration", "25", "--replan", "10", "--run-id", "netns_units",
                           "--domain", std::to_string(c.domain), "--backend", c.backend});
  return argv;
}

void PrintTo(const NetnsCase& c, std::ostream* os) { *os << c.name; }

class NetnsTeam : public ::testing::TestWithParam<NetnsCase> {};

TEST_P(NetnsTeam, EqualsTheClosedLoopInMemory) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create network namespaces";
  const NetnsCase& c = GetParam();
  const fs::path out = kOut + "/" + c.name;
  fs::remove_all(out);
  const fs::path expected = in_memory_outputs(out / "sim");
  const ToolRun r = run_tool(team_command(c, out), std::chrono::seconds(900));
  ASSERT_EQ(r.exit_code, 0) << r.stdout_text << file_contents(out / "net/run.log");
  if (c.units) {
    EXPECT_GE(expect_same_outputs(expected / "dark_corridor/Expendable-MR", out / "net/sensors"),
              8);
  } else {
    EXPECT_GE(expect_same_outputs(expected, out / "run"), 8);
  }

  const json report = json::parse(file_contents(out / "net/report.json"), nullptr, false);
  ASSERT_TRUE(report.is_object()) << file_contents(out / "net/report.json");
  EXPECT_EQ(report["rtps_datagrams_outside"], 0) << report;
  // Between every pair of hosts, both ways (discovery at least).
  for (const char* a : {"198.18.0.1", "198.18.0.2", "198.18.0.3"}) {
    for (const char* b : {"198.18.0.1", "198.18.0.2", "198.18.0.3"}) {
      if (std::string(a) == b) continue;
      const std::string pair = std::string(a) + ">" + b;
      EXPECT_GT(report["rtps_datagrams_between"].value(pair, 0), 0) << pair << " " << report;
    }
  }
  const json counters = transport_counters(out / "net/run.log");
  ASSERT_TRUE(counters.is_object()) << file_contents(out / "net/run.log");
  // One batch per record reached host 1 from hosts 2 and 3, none twice
  // (replays are refused before they are counted).
  EXPECT_GT(counters["records"].get<int>(), 0);
  EXPECT_EQ(counters["batches"], counters["records"]) << counters;
  EXPECT_EQ(counters["beliefs"], counters["records"]) << counters;
  // MTU-sized datagrams (NetworkOptions::max_message_bytes): UDP payload.
  EXPECT_GT(report["largest_rtps_datagram_bytes"].get<int>(), 0) << report;
  EXPECT_LE(report["largest_rtps_datagram_bytes"].get<int>(), 1400) << report;
  if (report["loss_percent"].get<int>() > 0) {
    EXPECT_GT(report["packets_dropped"].get<int>(), 100) << report;
  }
  // The captures: every batch (robot, seq) crossed a link as data (52
  // distinct samples of the measurements topic), every writer's topic is
  // known from its announcement.
  std::vector<std::string> wire{kTool, "wire"};
  for (int h = 1; h <= 3; ++h) wire.push_back((out / ("net/link_h" + std::to_string(h) + ".pcap")).string());
  const ToolRun w = run_tool(wire);
  ASSERT_EQ(w.exit_code, 0) << w.stdout_text;
  EXPECT_EQ(w.json["bytes"]["unattributed"], 0) << w.json;
  EXPECT_GT(w.json["bytes"]["data"].get<double>(), 0);
  int batches_seen = -1;
  for (const auto& [topic, v] : w.json["topics"].items()) {
    if (topic.find("/measurements/w") != std::string::npos) batches_seen = v["samples"];
  }
  EXPECT_EQ(batches_seen, counters["records"].get<int>()) << w.json;
  if (report["partition"].is_object()) {
    // The partition outlasted the participant leases (Fast DDS 20 s, Cyclone
    // 10 s): the writers matched the runner again and resent their durable
    // history, which the runner refused as replays.
    EXPECT_GT(counters["batches_replayed"].get<int>(), 0) << counters;
    EXPECT_EQ(report["partition"]["run_alive_at_end"], true) << report;
    EXPECT_GE(report["partition"]["end_s"].get<double>() -
                  report["partition"]["start_s"].get<double>(),
              30.0);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Hosts, NetnsTeam,
    ::testing::Values(NetnsCase{"spread", {}, "mixed", 41},
                      NetnsCase{"loss20", {"--loss", "20"}, "mixed", 42},
                      NetnsCase{"partition30s", {"--partition", "3@5:30"}, "mixed", 43},
                      NetnsCase{"units", {}, "fastdds", 44, true}),
    [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace cobsp::testing
