// Seeded random streams: every draw of a run comes from a stream derived
// from (run seed, purpose, robot), so that the same seed gives the same
// numbers bit for bit (with the same standard library), and adding a robot
// or a sensor does not shift the others' numbers.
#pragma once

#include <cstdint>
#include <random>

namespace cobsp::sim {

// SplitMix64: decorrelates nearby seeds.
constexpr std::uint64_t mix_seed(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

enum class Stream : std::uint64_t {
  kWorld = 1,
  kImuCalibration,
  kImuNoise,
  kCamera,
  kRelativePose,
  kLandmarkInit,
  kPrior,
};

class Rng {
 public:
  Rng(std::uint64_t seed, Stream stream, std::uint64_t index = 0)
      : engine_(mix_seed(mix_seed(seed) ^
                         mix_seed(static_cast<std::uint64_t>(stream) << 32 | index))) {}
  double normal() { return normal_(engine_); }
  double uniform(double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(engine_);
  }

 private:
  std::mt19937_64 engine_;
  std::normal_distribution<double> normal_;
};

}  // namespace cobsp::sim
