// Separate processes, every (writer, reader) backend pair: every message type
// including a 200 KB sample, and the durable history a late joiner receives.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <thread>

#include "core/child_process.hpp"
#include "transport/participant.hpp"
#include "transport_fixture.hpp"

namespace cobsp::transport {
namespace {

using cobsp::ChildProcess;
using namespace std::chrono_literals;

struct Pair {
  Backend writer, reader;
};
void PrintTo(const Pair& p, std::ostream* os) {
  *os << to_string(p.writer) << " -> " << to_string(p.reader);
}

std::string name(const ::testing::TestParamInfo<Pair>& info) {
  return std::string(to_string(info.param.writer)) + "_to_" +
         std::string(to_string(info.param.reader));
}

class CrossProcess : public ::testing::TestWithParam<Pair> {
 protected:
  std::vector<std::string> peer(const std::string& role, const std::string& mode, Backend backend,
                                const std::string& prefix) {
    return {COBSP_TRANSPORT_PEER,
            "--role",
            role,
            "--mode",
            mode,
            "--backend",
            std::string(to_string(backend)),
            "--domain",
            "23",
            "--prefix",
            prefix};
  }
  std::string prefix(const std::string& what) {
    return "cobsp_xproc_" + std::to_string(getpid()) + "_" + what + "_" +
           std::string(to_string(GetParam().writer)) + "_" +
           std::string(to_string(GetParam().reader));
  }
};

TEST_P(CrossProcess, EveryMessageTypeArrivesEqual) {
  const std::string p = prefix("exchange");
  ChildProcess writer(peer("writer", "exchange", GetParam().writer, p));
  ChildProcess reader(peer("reader", "exchange", GetParam().reader, p));
  ASSERT_TRUE(writer.started() && reader.started());
  const auto code = reader.wait_exit(90s);
  ASSERT_TRUE(code.has_value()) << "reader did not finish";
  EXPECT_EQ(*code, 0) << reader.output();
  EXPECT_NE(reader.output().find("OK KnownRegion: 4 of 4"), std::string::npos) << reader.output();
}

TEST_P(CrossProcess, LateJoinerReceivesTheDurableHistory) {
  const std::string p = prefix("durable");
  ChildProcess writer(peer("writer", "durable", GetParam().writer, p));
  ASSERT_TRUE(writer.wait_for_line("READY", 30s)) << writer.output();
  ChildProcess reader(peer("reader", "durable", GetParam().reader, p));
  const auto code = reader.wait_exit(90s);
  ASSERT_TRUE(code.has_value()) << "reader did not finish";
  EXPECT_EQ(*code, 0) << reader.output();
}

INSTANTIATE_TEST_SUITE_P(BackendPairs, CrossProcess,
                         ::testing::Values(Pair{Backend::kFastDds, Backend::kFastDds},
                                           Pair{Backend::kFastDds, Backend::kCycloneDds},
                                           Pair{Backend::kCycloneDds, Backend::kFastDds},
                                           Pair{Backend::kCycloneDds, Backend::kCycloneDds}),
                         name);

}  // namespace
}  // namespace cobsp::transport

namespace cobsp::transport {
namespace {

// Ten processes started at the same instant (five on each vendor, all on
// one domain, localhost), twenty times: each one's writer and reader match
// all nine others' both ways within kSwarmBound of the start. The bound is
// stated from measurements on this 2-core machine (docs/qos.md,
// "Discovery": the slowest of 200 starts 1.3 s, the mean 0.46 s), with
// room for CI running other tests beside it. Fails when a participant
// cannot find the others (checked with Fast DDS's initial peers cut to
// participant ids 0..3: "peer 4 never matched all others").
TEST(Discovery, TenProcessesStartedAtOnceAllMatchWithinTheBound) {
  constexpr int kPeers = 10, kRounds = 20;
  constexpr double kSwarmBound = 10'000;  // ms
  const std::string dir = ::testing::TempDir() + "/swarm_" + std::to_string(getpid());
  std::filesystem::create_directories(dir);
  double slowest = 0, total = 0;
  for (int round = 0; round < kRounds; ++round) {
    const std::string prefix =
        "cobsp_swarm_" + std::to_string(getpid()) + "_" + std::to_string(round);
    const auto since = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::system_clock::now().time_since_epoch())
                           .count();
    std::vector<std::unique_ptr<ChildProcess>> peers;
    for (int i = 0; i < kPeers; ++i) {
      const std::string report = dir + "/" + std::to_string(round) + "_" + std::to_string(i);
      std::filesystem::remove(report);
      peers.push_back(std::make_unique<ChildProcess>(std::vector<std::string>{
          COBSP_TRANSPORT_PEER, "--mode", "swarm", "--backend",
          i % 2 ? "cyclonedds" : "fastdds", "--domain", "24", "--prefix", prefix, "--expect",
          std::to_string(kPeers), "--since", std::to_string(since), "--report", report}));
      ASSERT_TRUE(peers.back()->started());
    }
    const auto all_reported = [&] {
      for (int i = 0; i < kPeers; ++i) {
        if (!std::filesystem::exists(dir + "/" + std::to_string(round) + "_" + std::to_string(i))) {
          return false;
        }
      }
      return true;
    };
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (!all_reported() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(10ms);
    }
    for (auto& p : peers) p->terminate();
    for (int i = 0; i < kPeers; ++i) {
      const std::string report = dir + "/" + std::to_string(round) + "_" + std::to_string(i);
      std::ifstream in(report);
      double ms = -1;
      in >> ms;
      ASSERT_GE(ms, 0) << "round " << round << " peer " << i << " never matched all others";
      EXPECT_LE(ms, kSwarmBound) << "round " << round << " peer " << i;
      slowest = std::max(slowest, ms);
      total += ms;
    }
  }
  std::filesystem::remove_all(dir);
  std::printf("10 peers x %d rounds: slowest %.0f ms, mean %.0f ms to match all\n", kRounds,
              slowest, total / (kPeers * kRounds));
}

}  // namespace
}  // namespace cobsp::transport
