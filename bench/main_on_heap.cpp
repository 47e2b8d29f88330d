// main() of the estimation and planning benchmarks: the executables'
// allocator settings (core/allocator.hpp), for the measured path and its
// baseline alike, then Google Benchmark's usual main.
#include <benchmark/benchmark.h>

#include <cstdio>

#include "core/allocator.hpp"

int main(int argc, char** argv) {
  if (cobsp::Status s = cobsp::keep_large_allocations_on_heap(); !s) {
    std::fprintf(stderr, "warning: %s\n", s.message().c_str());
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
