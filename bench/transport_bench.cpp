// Round-trip latency of a ~2 KB Belief and of a keyframe's MeasurementBatch
// (half of it: the transport hop of a batch, write to remote delivery):
// cobsp's transport API against the raw vendor API on the same generated
// types, measured in the same run, on each backend, in one process and
// across processes (loopback / shared memory). docs/performance.md holds the
// results and bench/report.py turns the JSON into ratios.
//
// --pong-via CMD --team-hosts A,B: the cross-process rows only, the pong
// process started as `CMD cobsp_bench_pong ...` (a command that runs it on
// another network namespace: deploy/netns-team.sh --exec), both sides in
// the unicast-peer scope over A,B; named .../veth/... (bench/run_all.sh
// transport_veth).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "core/child_process.hpp"
#include "pingpong.hpp"

namespace cobsp::bench {
namespace {

using namespace std::chrono_literals;
using transport::Backend;

constexpr std::uint32_t kDomain = 31;

enum class Where { kInProcess, kCrossProcess };

// From --pong-via and --team-hosts (empty: loopback).
struct Link {
  std::string pong_via;
  std::vector<std::string> team_hosts;
  std::string team_hosts_arg;  // as given, for the pong process
};
Link g_link;

void round_trip(benchmark::State& state, Impl impl, Backend backend, Where where,
                Payload payload) {
  static int run = 0;
  PingPongConfig c;
  c.payload = payload;
  c.impl = impl;
  c.backend = backend;
  c.domain_id = kDomain;
  c.prefix = "cobsp_bench_" + std::to_string(getpid()) + "_" + std::to_string(++run);
  c.team_hosts = g_link.team_hosts;

  std::unique_ptr<Ponger> ponger;
  std::unique_ptr<ChildProcess> pong_process;
  if (where == Where::kInProcess) {
    ponger = make_ponger(c);
  } else {
    std::vector<std::string> argv{COBSP_BENCH_PONG,
                                  impl == Impl::kApi ? "api" : "raw",
                                  std::string(to_string(backend)),
                                  std::to_string(kDomain),
                                  c.prefix,
                                  payload == Payload::kBatch ? "batch" : "belief"};
    if (!g_link.pong_via.empty()) {
      argv.insert(argv.begin(), g_link.pong_via);
      argv.push_back(g_link.team_hosts_arg);
    }
    pong_process = std::make_unique<ChildProcess>(argv);
    if (!pong_process->wait_for_line("READY", 20s)) {
      state.SkipWithError("pong process did not start");
      return;
    }
  }
  auto pinger = make_pinger(c);
  if (!pinger->wait_ready(20s)) {
    state.SkipWithError("ping and pong did not match");
    return;
  }
  for (int i = 0; i < 200; ++i) pinger->round_trip(2s);  // warm up
  for (auto _ : state) {
    if (!pinger->round_trip(2s)) {
      state.SkipWithError("a round trip timed out");
      break;
    }
  }
}

void register_all() {
  for (Payload payload : {Payload::kBelief, Payload::kBatch}) {
  for (Where where : {Where::kInProcess, Where::kCrossProcess}) {
    if (!g_link.pong_via.empty() && where == Where::kInProcess) continue;
    const std::string where_name = where == Where::kInProcess ? "in_process/"
                                   : g_link.pong_via.empty()  ? "cross_process/"
                                                              : "veth/";
    for (Backend backend : {Backend::kFastDds, Backend::kCycloneDds}) {
      for (Impl impl : {Impl::kRaw, Impl::kApi}) {
        const std::string name = std::string(payload == Payload::kBelief ? "RoundTrip2KB/"
                                                                         : "RoundTripBatch/") +
                                 where_name +
                                 std::string(to_string(backend)) +
                                 (impl == Impl::kApi ? "/cobsp_api" : "/raw_vendor");
        benchmark::RegisterBenchmark(name.c_str(), round_trip, impl, backend, where, payload)
            ->Unit(benchmark::kMicrosecond)
            ->UseRealTime()
            ->Iterations(3000)
            ->Repetitions(5)
            ->ReportAggregatesOnly(true)
            ->ComputeStatistics("p95", [](const std::vector<double>& v) {
              std::vector<double> s = v;
              std::sort(s.begin(), s.end());
              return s[static_cast<std::size_t>(0.95 * (s.size() - 1))];
            });
      }
    }
  }
  }
}

}  // namespace
}  // namespace cobsp::bench

// Takes --pong-via and --team-hosts out of argv (the rest is Google
// Benchmark's); false with a message on a bad value.
bool parse_link(int& argc, char** argv) {
  using cobsp::bench::g_link;
  int kept = 1;
  std::string hosts;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--pong-via" || a == "--team-hosts") && i + 1 < argc) {
      (a == "--pong-via" ? g_link.pong_via : hosts) = argv[++i];
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  if (g_link.pong_via.empty() != hosts.empty()) {
    std::fprintf(stderr, "cobsp_transport_bench: --pong-via and --team-hosts go together\n");
    return false;
  }
  if (hosts.empty()) return true;
  auto list = cobsp::bench::parse_team_hosts(hosts);
  if (!list) {
    std::fprintf(stderr, "cobsp_transport_bench: --team-hosts: %s\n",
                 list.status().to_string().c_str());
    return false;
  }
  g_link.team_hosts = *list;
  g_link.team_hosts_arg = hosts;
  return true;
}

int main(int argc, char** argv) {
  if (!parse_link(argc, argv)) return 2;
  benchmark::Initialize(&argc, argv);
  cobsp::bench::register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
