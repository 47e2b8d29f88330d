#include "graph/dense_kernels.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "graph/dense_kernels_impl.hpp"

namespace cobsp::graph {
namespace {

// Where the module may be: beside the build tree's library, or installed
// under <prefix>/lib/cobsp next to <prefix>/bin.
std::vector<std::string> module_paths() {
  std::vector<std::string> paths = {COBSP_DENSE_AVX2_MODULE};
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    paths.push_back(
        (exe.parent_path().parent_path() / "lib" / "cobsp" / "libcobsp_dense_avx2.so").string());
  }
  return paths;
}

}  // namespace

const CobspDenseKernels* load_avx2_module(const std::string& path, std::string* why) {
  // Kept loaded for the process (never closed).
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* error = dlerror();
    if (why != nullptr) *why = error != nullptr ? error : path + " does not load";
    return nullptr;
  }
  using Entry = const CobspDenseKernels* (*)();
  constexpr const char* kEntry = "cobsp_dense_kernels_avx2_v4";  // dense_kernels.hpp
  auto entry = reinterpret_cast<Entry>(dlsym(handle, kEntry));
  if (entry == nullptr) {
    dlclose(handle);
    if (why != nullptr) *why = path + " has no " + kEntry + " (built for another kernel table)";
    return nullptr;
  }
  return entry();
}

namespace {

struct Loaded {
  const CobspDenseKernels* kernels = nullptr;
  std::string why;
};

Loaded load_avx2() {
  Loaded out;
  __builtin_cpu_init();
  if (!__builtin_cpu_supports("avx2") || !__builtin_cpu_supports("fma")) {
    out.why = "this CPU has no AVX2 + FMA";
    return out;
  }
  for (const std::string& path : module_paths()) {
    std::string why;
    out.kernels = load_avx2_module(path, &why);
    if (out.kernels != nullptr) {
      out.why.clear();
      return out;
    }
    out.why += (out.why.empty() ? "" : "; ") + why;
  }
  return out;
}

const Loaded& avx2() {
  static const Loaded loaded = load_avx2();
  return loaded;
}

std::atomic<const CobspDenseKernels*> chosen{nullptr};

}  // namespace

const CobspDenseKernels& baseline_dense_kernels() {
  static const CobspDenseKernels table = kernel_table("baseline", false);
  return table;
}

const CobspDenseKernels* avx2_dense_kernels(std::string* why) {
  if (why != nullptr) *why = avx2().why;
  return avx2().kernels;
}

std::vector<const CobspDenseKernels*> available_dense_kernels() {
  std::vector<const CobspDenseKernels*> out = {&baseline_dense_kernels()};
  if (const CobspDenseKernels* fast = avx2_dense_kernels()) out.push_back(fast);
  if (const CobspDenseKernels* openblas = openblas_dense_kernels()) out.push_back(openblas);
  return out;
}

const CobspDenseKernels& default_dense_kernels() {
  // COBSP_DENSE_KERNELS=baseline keeps the baseline (to compare, or on a
  // machine where the module misbehaves).
  const char* forced = std::getenv("COBSP_DENSE_KERNELS");
  if (forced != nullptr && std::string(forced) == "baseline") return baseline_dense_kernels();
  if (forced != nullptr && std::string(forced) == "openblas") {
    if (const CobspDenseKernels* openblas = openblas_dense_kernels()) return *openblas;
  }
  const CobspDenseKernels* fast = avx2_dense_kernels();
  return fast != nullptr ? *fast : baseline_dense_kernels();
}

const CobspDenseKernels& dense_kernels() {
  if (const CobspDenseKernels* k = chosen.load(std::memory_order_acquire)) return *k;
  const CobspDenseKernels* expected = nullptr;
  chosen.compare_exchange_strong(expected, &default_dense_kernels(), std::memory_order_acq_rel);
  return *chosen.load(std::memory_order_acquire);
}

void set_dense_kernels(const CobspDenseKernels& kernels) {
  chosen.store(&kernels, std::memory_order_release);
}

std::string dense_kernels_description() {
  const CobspDenseKernels& k = dense_kernels();
  const char* forced = std::getenv("COBSP_DENSE_KERNELS");
  std::string why_not_openblas;
  if (forced != nullptr && std::string(forced) == "openblas" &&
      openblas_dense_kernels(&why_not_openblas) == nullptr) {
    return std::string(k.name) + " (COBSP_DENSE_KERNELS=openblas: " + why_not_openblas + ")";
  }
  if (&k != &baseline_dense_kernels()) return k.name;
  if (forced != nullptr && std::string(forced) == "baseline") {
    return "baseline: COBSP_DENSE_KERNELS=baseline";
  }
  std::string why;
  if (avx2_dense_kernels(&why) != nullptr) return "baseline: chosen by set_dense_kernels";
  return "baseline: " + why;
}

}  // namespace cobsp::graph
