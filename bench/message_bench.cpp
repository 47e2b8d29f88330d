// What the transport API adds per sample: validation and conversion of a
// ~2 KB Belief (the in-process Cyclone round trip is dominated by these).
#include <benchmark/benchmark.h>

#include "msg/validate.hpp"
#include "pingpong.hpp"
#include "transport/fastdds/fastdds_convert.hpp"

namespace cobsp::bench {
namespace {

void BM_ValidateBelief(benchmark::State& state) {
  const msg::Belief b = bench_belief(1);
  for (auto _ : state) benchmark::DoNotOptimize(msg::validate(b));
}
BENCHMARK(BM_ValidateBelief);

void BM_FastDdsBeliefToIdlAndBack(benchmark::State& state) {
  const msg::Belief b = bench_belief(1);
  idl::Belief wire;
  for (auto _ : state) {
    transport::fastdds::to_idl(b, wire);
    benchmark::DoNotOptimize(transport::fastdds::from_idl(wire));
  }
}
BENCHMARK(BM_FastDdsBeliefToIdlAndBack);

}  // namespace
}  // namespace cobsp::bench

BENCHMARK_MAIN();
