// The team's topics: one per message type, keyed by robot (or region) id,
// each with its QoS profile (see docs/dataflow in ../shared/design and
// docs/qos.md).
#pragma once

#include <string_view>

#include "transport/message_set.hpp"
#include "transport/qos.hpp"

namespace cobsp::transport {

template <Message T>
struct Topic;
template <>
struct Topic<msg::Belief> {
  static constexpr std::string_view kName = "cobsp/belief";
  static constexpr QosProfile kProfile = QosProfile::kBeliefState;
};
template <>
struct Topic<msg::MeasurementBatch> {
  static constexpr std::string_view kName = "cobsp/measurements";
  static constexpr QosProfile kProfile = QosProfile::kMeasurementLog;
};
template <>
struct Topic<msg::Plan> {
  static constexpr std::string_view kName = "cobsp/plan";
  static constexpr QosProfile kProfile = QosProfile::kPlanCommand;
};
template <>
struct Topic<msg::TeamMember> {
  static constexpr std::string_view kName = "cobsp/team";
  static constexpr QosProfile kProfile = QosProfile::kConfiguration;
};
template <>
struct Topic<msg::KnownRegion> {
  static constexpr std::string_view kName = "cobsp/known_regions";
  static constexpr QosProfile kProfile = QosProfile::kConfiguration;
};
template <>
struct Topic<msg::ImuSamples> {
  static constexpr std::string_view kName = "cobsp/imu";
  static constexpr QosProfile kProfile = QosProfile::kSensorStream;
};
template <>
struct Topic<msg::CameraFrame> {
  static constexpr std::string_view kName = "cobsp/camera";
  static constexpr QosProfile kProfile = QosProfile::kSensorStream;
};

template <>
struct Topic<msg::SensorFrame> {
  static constexpr std::string_view kName = "cobsp/sensors";
  static constexpr QosProfile kProfile = QosProfile::kSensorStream;
};
template <>
struct Topic<msg::TeamDecision> {
  static constexpr std::string_view kName = "cobsp/decisions";
  static constexpr QosProfile kProfile = QosProfile::kPlanCommand;
};
template <>
struct Topic<msg::GroundTruth> {
  static constexpr std::string_view kName = "cobsp/truth";
  static constexpr QosProfile kProfile = QosProfile::kGroundTruth;
};
template <>
struct Topic<msg::RepairRequest> {
  static constexpr std::string_view kName = "cobsp/repair";
  static constexpr QosProfile kProfile = QosProfile::kRepairRequest;
};

}  // namespace cobsp::transport
