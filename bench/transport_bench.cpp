// Round-trip latency of a ~2 KB Belief and of a keyframe's MeasurementBatch
// (half of it: the transport hop of a batch, write to remote delivery):
// cobsp's transport API against the raw vendor API on the same generated
// types, measured in the same run, on each backend, in one process and
// across processes (loopback / shared memory). docs/performance.md holds the
// results and bench/report.py turns the JSON into ratios.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <memory>

#include "core/child_process.hpp"
#include "pingpong.hpp"

namespace cobsp::bench {
namespace {

using namespace std::chrono_literals;
using transport::Backend;

constexpr std::uint32_t kDomain = 31;

enum class Where { kInProcess, kCrossProcess };

void round_trip(benchmark::State& state, Impl impl, Backend backend, Where where,
                Payload payload) {
  static int run = 0;
  PingPongConfig c;
  c.payload = payload;
  c.impl = impl;
  c.backend = backend;
  c.domain_id = kDomain;
  c.prefix = "cobsp_bench_" + std::to_string(getpid()) + "_" + std::to_string(++run);

  std::unique_ptr<Ponger> ponger;
  std::unique_ptr<ChildProcess> pong_process;
  if (where == Where::kInProcess) {
    ponger = make_ponger(c);
  } else {
    pong_process = std::make_unique<ChildProcess>(std::vector<std::string>{
        COBSP_BENCH_PONG, impl == Impl::kApi ? "api" : "raw", std::string(to_string(backend)),
        std::to_string(kDomain), c.prefix, payload == Payload::kBatch ? "batch" : "belief"});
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
    for (Backend backend : {Backend::kFastDds, Backend::kCycloneDds}) {
      for (Impl impl : {Impl::kRaw, Impl::kApi}) {
        const std::string name = std::string(payload == Payload::kBelief ? "RoundTrip2KB/"
                                                                         : "RoundTripBatch/") +
                                 (where == Where::kInProcess ? "in_process/" : "cross_process/") +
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

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  cobsp::bench::register_all();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
