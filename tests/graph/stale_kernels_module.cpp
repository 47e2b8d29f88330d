// A kernel module as older builds made it: the entry points of the table's
// previous layouts (unversioned; v2, before schur_complement; v3, before
// spd_inverse; v4, before preintegrate), which a
// loader must not call. dense_kernels_test loads it by path.
#include "graph/dense_kernels.hpp"

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx2() {
  return nullptr;
}

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx2_v2() {
  return nullptr;
}

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx2_v3() {
  return nullptr;
}

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx512() {
  return nullptr;
}

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx2_v4() {
  return nullptr;
}

extern "C" __attribute__((visibility("default"))) const CobspDenseKernels*
cobsp_dense_kernels_avx512_v4() {
  return nullptr;
}
