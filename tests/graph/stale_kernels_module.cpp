// A kernel module as an older build made it: the entry point of the
// table's previous layout (unversioned), which a loader must not call.
// dense_kernels_test loads it by path.
#include "graph/dense_kernels.hpp"

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx2() {
  return nullptr;
}
