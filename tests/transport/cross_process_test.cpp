// Separate processes, every (writer, reader) backend pair: every message type
// including a 200 KB sample, and the durable history a late joiner receives.
#include <gtest/gtest.h>
#include <unistd.h>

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
