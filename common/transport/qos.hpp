// Named QoS profiles, one per topic class. This table is the one definition;
// both backends translate it, and docs/qos.md explains each choice.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string_view>

namespace cobsp::transport {

enum class QosProfile : std::uint8_t {
  kSensorStream,    // raw IMU / camera of one robot, same host
  kMeasurementLog,  // factors every estimator adds once; rebuild on late join
  kMeasurementLive, // the same topic without its history: a replica rebuilt by repair
  kBeliefState,     // latest belief per robot
  kPlanCommand,     // latest plan per robot
  kConfiguration,   // team members, known regions
  kGroundTruth,     // simulation only, for evaluation
  kRepairRequest,   // a replica asking for batches it misses
};

enum class Reliability : std::uint8_t { kBestEffort, kReliable };
enum class Durability : std::uint8_t { kVolatile, kTransientLocal };

struct QosSettings {
  Reliability reliability = Reliability::kReliable;
  Durability durability = Durability::kVolatile;
  // Keep-last history depth per instance (robot id). With transient-local
  // durability it is also what a late-joining reader receives.
  std::int32_t depth = 1;
  // Upper bound on instances (keys) one writer or reader keeps.
  std::int32_t max_instances = 64;
  // Period in which every instance must be updated; nullopt: none.
  std::optional<std::chrono::nanoseconds> deadline;
  // Automatic liveliness lease; nullopt: infinite.
  std::optional<std::chrono::nanoseconds> liveliness_lease;
};

QosSettings qos_settings(QosProfile profile);
std::string_view to_string(QosProfile profile);

}  // namespace cobsp::transport
