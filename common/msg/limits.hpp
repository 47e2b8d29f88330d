// Natural bounds of the wire messages (idl/cobsp_messages.idl). The transport
// converters static_assert that the generated types agree with these.
#pragma once

#include <cstddef>

namespace cobsp::msg {

inline constexpr std::size_t kStateDim = 15;           // robot state tangent
inline constexpr std::size_t kMaxOtherRobots = 63;     // cross-covariances
inline constexpr std::size_t kMaxObservations = 1024;  // per keyframe batch
inline constexpr std::size_t kMaxRelativePoses = 63;
inline constexpr std::size_t kMaxWaypoints = 4096;
inline constexpr std::size_t kMaxNameLength = 64;
inline constexpr std::size_t kMaxKnownLandmarks = 65536;
inline constexpr std::size_t kMaxImuSamples = 4096;
inline constexpr std::size_t kMaxFeatures = 4096;
inline constexpr std::size_t kMaxTeamSize = 63;             // arrivals, routes per decision
inline constexpr std::size_t kMaxRouteWaypoints = 256;
inline constexpr std::size_t kMaxPlanRecord = 4u << 20;     // bytes of a decision's JSON
inline constexpr std::size_t kMaxRepairKeyframes = 1u << 16;  // keyframes one request names

}  // namespace cobsp::msg
