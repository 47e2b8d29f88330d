// The AVX-512 build of the dense kernels (F, DQ and VL, with AVX2 + FMA):
// a module compiled with those instruction sets and hidden visibility (its
// Eigen code stays its own), loaded by graph::avx512_dense_kernels only on
// a CPU that has them.
#include "graph/dense_kernels_impl.hpp"

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx512_v5() {
  static const CobspDenseKernels table = cobsp::graph::kernel_table("avx512", 8);
  return &table;
}
