#include "transport/message_set.hpp"

#include <array>

namespace cobsp::transport {

std::string_view message_name(std::size_t type_index) {
  static constexpr std::array<std::string_view, kMessageTypeCount> kNames = {
      "Belief",     "MeasurementBatch", "Plan",        "TeamMember",  "KnownRegion",
      "ImuSamples", "CameraFrame",      "SensorFrame", "TeamDecision", "RepairRequest",
      "GroundTruth"};
  return type_index < kNames.size() ? kNames[type_index] : "unknown";
}

std::uint32_t key_of(const AnyMessage& m) {
  return std::visit(
      [](const auto& v) -> std::uint32_t {
        if constexpr (std::is_same_v<std::decay_t<decltype(v)>, msg::KnownRegion>) {
          return v.region_id;
        } else if constexpr (std::is_same_v<std::decay_t<decltype(v)>, msg::TeamDecision>) {
          return v.planner_id;
        } else if constexpr (std::is_same_v<std::decay_t<decltype(v)>, msg::RepairRequest>) {
          return v.requester_id;
        } else {
          return v.robot_id;
        }
      },
      m);
}

std::optional<std::uint64_t> seq_of(const AnyMessage& m) {
  return std::visit(
      [](const auto& v) -> std::optional<std::uint64_t> {
        if constexpr (requires { v.seq; }) {
          return v.seq;
        } else {
          return std::nullopt;
        }
      },
      m);
}

}  // namespace cobsp::transport
