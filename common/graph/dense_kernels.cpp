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

// Where a module may be: beside the build tree's library, or installed
// under <prefix>/lib/cobsp next to <prefix>/bin.
std::vector<std::string> module_paths(const char* built, const char* file) {
  std::vector<std::string> paths = {built};
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) paths.push_back((exe.parent_path().parent_path() / "lib" / "cobsp" / file).string());
  return paths;
}

}  // namespace

const CobspDenseKernels* load_kernel_module(const std::string& path, const std::string& isa,
                                            std::string* why) {
  // Kept loaded for the process (never closed).
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* error = dlerror();
    if (why != nullptr) *why = error != nullptr ? error : path + " does not load";
    return nullptr;
  }
  using Entry = const CobspDenseKernels* (*)();
  const std::string entry_name = "cobsp_dense_kernels_" + isa + "_v5";  // dense_kernels.hpp
  auto entry = reinterpret_cast<Entry>(dlsym(handle, entry_name.c_str()));
  if (entry == nullptr) {
    dlclose(handle);
    if (why != nullptr) *why = path + " has no " + entry_name + " (built for another kernel table)";
    return nullptr;
  }
  return entry();
}

namespace {

struct Loaded {
  const CobspDenseKernels* kernels = nullptr;
  std::string why;
};

bool cpu_has_avx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

bool cpu_has_avx512() {
  return cpu_has_avx2() && __builtin_cpu_supports("avx512f") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
}

// The module for `isa` where the CPU has its instructions (`has`; else
// `missing` says which it lacks).
Loaded load(const std::string& isa, bool has, const char* missing,
            const std::vector<std::string>& paths) {
  Loaded out;
  if (!has) {
    out.why = std::string("this CPU has no ") + missing;
    return out;
  }
  for (const std::string& path : paths) {
    std::string why;
    out.kernels = load_kernel_module(path, isa, &why);
    if (out.kernels != nullptr) {
      out.why.clear();
      return out;
    }
    out.why += (out.why.empty() ? "" : "; ") + why;
  }
  return out;
}

const Loaded& avx2() {
  static const Loaded loaded =
      load("avx2", cpu_has_avx2(), "AVX2 + FMA",
           module_paths(COBSP_DENSE_AVX2_MODULE, "libcobsp_dense_avx2.so"));
  return loaded;
}

const Loaded& avx512() {
  static const Loaded loaded =
      load("avx512", cpu_has_avx512(), "AVX-512 (F, DQ, VL) with AVX2 + FMA",
           module_paths(COBSP_DENSE_AVX512_MODULE, "libcobsp_dense_avx512.so"));
  return loaded;
}

std::atomic<const CobspDenseKernels*> chosen{nullptr};

}  // namespace

const CobspDenseKernels& baseline_dense_kernels() {
  static const CobspDenseKernels table = kernel_table("baseline", 0);
  return table;
}

const CobspDenseKernels* avx2_dense_kernels(std::string* why) {
  if (why != nullptr) *why = avx2().why;
  return avx2().kernels;
}

const CobspDenseKernels* avx512_dense_kernels(std::string* why) {
  if (why != nullptr) *why = avx512().why;
  return avx512().kernels;
}

std::vector<const CobspDenseKernels*> available_dense_kernels() {
  std::vector<const CobspDenseKernels*> out = {&baseline_dense_kernels()};
  if (const CobspDenseKernels* fast = avx2_dense_kernels()) out.push_back(fast);
  if (const CobspDenseKernels* wide = avx512_dense_kernels()) out.push_back(wide);
  if (const CobspDenseKernels* openblas = openblas_dense_kernels()) out.push_back(openblas);
  return out;
}

namespace {

// The widest of the dispatched modules that loads, or nullptr.
const CobspDenseKernels* fastest_module() {
  if (const CobspDenseKernels* wide = avx512_dense_kernels()) return wide;
  return avx2_dense_kernels();
}

}  // namespace

const CobspDenseKernels& default_dense_kernels() {
  // COBSP_DENSE_KERNELS=baseline keeps the baseline (to compare, or on a
  // machine where a module misbehaves); avx2 keeps the narrower module.
  const char* forced = std::getenv("COBSP_DENSE_KERNELS");
  const std::string force = forced != nullptr ? forced : "";
  if (force == "baseline") return baseline_dense_kernels();
  if (force == "openblas") {
    if (const CobspDenseKernels* openblas = openblas_dense_kernels()) return *openblas;
  }
  if (force == "avx2") {
    if (const CobspDenseKernels* fast = avx2_dense_kernels()) return *fast;
  }
  const CobspDenseKernels* fast = fastest_module();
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
  const std::string force = forced != nullptr ? forced : "";
  std::string why_not;
  if (force == "openblas" && openblas_dense_kernels(&why_not) == nullptr) {
    return std::string(k.name) + " (COBSP_DENSE_KERNELS=openblas: " + why_not + ")";
  }
  if (force == "avx2" && avx2_dense_kernels(&why_not) == nullptr) {
    return std::string(k.name) + " (COBSP_DENSE_KERNELS=avx2: " + why_not + ")";
  }
  std::string why_not_wide;
  if (&k == avx2_dense_kernels() && force != "avx2" && cpu_has_avx512() &&
      avx512_dense_kernels(&why_not_wide) == nullptr) {
    // The wider module should have run: say why it did not.
    return std::string(k.name) + " (avx512: " + why_not_wide + ")";
  }
  if (&k != &baseline_dense_kernels()) return k.name;
  if (force == "baseline") return "baseline: COBSP_DENSE_KERNELS=baseline";
  if (fastest_module() != nullptr) return "baseline: chosen by set_dense_kernels";
  std::string why;
  (void)avx2_dense_kernels(&why);
  return "baseline: " + why;
}

imu::PreintegratedImu preintegrated(const CobspDenseKernels& kernels, const imu::ImuNoise& noise,
                                    const geometry::ImuCalibration& bias_hat,
                                    const std::vector<Eigen::Matrix<double, 7, 1>>& samples) {
  static_assert(sizeof(Eigen::Matrix<double, 7, 1>) == 7 * sizeof(double),
                "samples lie 7 doubles apart");
  double parameters[11];  // dense_kernels.hpp: preintegrate
  Eigen::Map<Eigen::Matrix<double, 6, 1>>{parameters} = bias_hat.vector();
  parameters[6] = noise.accel_cov;
  parameters[7] = noise.gyro_cov;
  parameters[8] = noise.integration_cov;
  parameters[9] = noise.accel_bias_rw_cov;
  parameters[10] = noise.gyro_drift_rw_cov;
  imu::Vector9 delta;
  imu::Matrix9x6 bias_jacobian;
  imu::Matrix15 covariance;
  double delta_t = 0;
  kernels.preintegrate(static_cast<int>(samples.size()), samples.data()->data(), parameters,
                       delta.data(), bias_jacobian.data(), covariance.data(), &delta_t);
  return imu::PreintegratedImu::from_combined_measurement(noise, bias_hat, delta_t, delta,
                                                          bias_jacobian, covariance);
}

}  // namespace cobsp::graph
