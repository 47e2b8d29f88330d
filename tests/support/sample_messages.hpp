// Deterministic, valid sample messages of every type, for transport tests,
// the cross-process peer and the benchmarks. Same arguments, same bits.
#pragma once

#include <cstdint>

#include "msg/messages.hpp"

namespace cobsp::testing {

// kEmpty: every sequence empty; kTypical: realistic sizes; kMaximal: every
// sequence at its IDL bound (KnownRegion: 2 MB).
enum class SampleSize : std::uint8_t { kEmpty, kTypical, kMaximal };

msg::Belief make_belief(std::uint32_t robot, std::uint64_t seq, SampleSize size);
msg::MeasurementBatch make_batch(std::uint32_t robot, std::uint64_t seq, SampleSize size);
msg::Plan make_plan(std::uint32_t robot, std::uint64_t seq, SampleSize size);
msg::TeamMember make_team_member(std::uint32_t robot, SampleSize size);
msg::KnownRegion make_known_region(std::uint32_t region, SampleSize size);
// A known region of about `bytes` on the wire (32 bytes a landmark).
msg::KnownRegion make_known_region_of_bytes(std::uint32_t region, std::size_t bytes);
msg::ImuSamples make_imu_samples(std::uint32_t robot, std::uint64_t seq, SampleSize size);
msg::CameraFrame make_camera_frame(std::uint32_t robot, std::uint64_t seq, SampleSize size);
// kEmpty: keyframe 0 (the initial state, no IMU).
msg::SensorFrame make_sensor_frame(std::uint32_t robot, std::uint64_t seq, SampleSize size);
// kMaximal: every sequence at its bound, a 1 MiB plan record.
msg::TeamDecision make_team_decision(std::uint32_t planner, std::uint64_t seq, SampleSize size);
msg::GroundTruth make_ground_truth(std::uint32_t robot, std::uint64_t seq, SampleSize size);
// kMaximal: the widest range and a 64-character requester.
msg::RepairRequest make_repair_request(std::uint32_t requester, std::uint64_t seq,
                                       SampleSize size);

// The one of the above for T; `key` is the robot (or region) id.
template <class T>
T make_sample(std::uint32_t key, std::uint64_t seq, SampleSize size);

}  // namespace cobsp::testing
