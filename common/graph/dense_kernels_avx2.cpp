// The AVX2 + FMA build of the dense kernels: a module compiled with those
// instruction sets and hidden visibility (its Eigen code stays its own),
// loaded by graph::avx2_dense_kernels only on a CPU that has them.
#include "graph/dense_kernels_impl.hpp"

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx2_v5() {
  static const CobspDenseKernels table = cobsp::graph::kernel_table("avx2-fma", 4);
  return &table;
}
