// cobsp_bench_pong IMPL BACKEND DOMAIN PREFIX [belief|batch [TEAM-HOSTS]]:
// echoes pings until SIGTERM. TEAM-HOSTS (A,B,...): the unicast-peer scope
// instead of localhost (the veth rows of bench/transport_bench.cpp).
#include <csignal>
#include <cstdio>
#include <string>
#include <thread>

#include "pingpong.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  if (argc < 5 || argc > 7) {
    std::fprintf(stderr,
                 "usage: cobsp_bench_pong api|raw fastdds|cyclonedds DOMAIN PREFIX "
                 "[belief|batch [TEAM-HOSTS]]\n");
    return 2;
  }
  cobsp::bench::PingPongConfig c;
  c.impl = std::string(argv[1]) == "api" ? cobsp::bench::Impl::kApi : cobsp::bench::Impl::kRaw;
  auto backend = cobsp::transport::parse_backend(argv[2]);
  if (!backend) {
    std::fprintf(stderr, "%s\n", backend.status().to_string().c_str());
    return 2;
  }
  c.backend = *backend;
  c.domain_id = static_cast<std::uint32_t>(std::stoul(argv[3]));
  c.prefix = argv[4];
  if (argc >= 6) {
    c.payload = std::string(argv[5]) == "batch" ? cobsp::bench::Payload::kBatch
                                                : cobsp::bench::Payload::kBelief;
  }
  if (argc == 7) {
    auto hosts = cobsp::bench::parse_team_hosts(argv[6]);
    if (!hosts) {
      std::fprintf(stderr, "cobsp_bench_pong: %s\n", hosts.status().to_string().c_str());
      return 2;
    }
    c.team_hosts = *hosts;
  }
  std::signal(SIGTERM, on_signal);
  auto ponger = cobsp::bench::make_ponger(c);
  std::printf("READY\n");
  std::fflush(stdout);
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return 0;
}
