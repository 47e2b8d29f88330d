// Domain <-> Fast DDS generated types (fastddsgen). The one place that knows
// both; from_idl refuses what does not fit the domain type.
#pragma once

#include "cobsp_messages.h"
#include "core/status.hpp"
#include "msg/messages.hpp"

namespace cobsp::transport::fastdds {

void to_idl(const msg::Belief& in, idl::Belief& out);
void to_idl(const msg::MeasurementBatch& in, idl::MeasurementBatch& out);
void to_idl(const msg::Plan& in, idl::Plan& out);
void to_idl(const msg::TeamMember& in, idl::TeamMember& out);
void to_idl(const msg::KnownRegion& in, idl::KnownRegion& out);
void to_idl(const msg::ImuSamples& in, idl::ImuSamples& out);
void to_idl(const msg::CameraFrame& in, idl::CameraFrame& out);
void to_idl(const msg::SensorFrame& in, idl::SensorFrame& out);
void to_idl(const msg::TeamDecision& in, idl::TeamDecision& out);
void to_idl(const msg::RepairRequest& in, idl::RepairRequest& out);
void to_idl(const msg::GroundTruth& in, idl::GroundTruth& out);

Result<msg::Belief> from_idl(const idl::Belief& in);
Result<msg::MeasurementBatch> from_idl(const idl::MeasurementBatch& in);
Result<msg::Plan> from_idl(const idl::Plan& in);
Result<msg::TeamMember> from_idl(const idl::TeamMember& in);
Result<msg::KnownRegion> from_idl(const idl::KnownRegion& in);
Result<msg::ImuSamples> from_idl(const idl::ImuSamples& in);
Result<msg::CameraFrame> from_idl(const idl::CameraFrame& in);
Result<msg::SensorFrame> from_idl(const idl::SensorFrame& in);
Result<msg::TeamDecision> from_idl(const idl::TeamDecision& in);
Result<msg::RepairRequest> from_idl(const idl::RepairRequest& in);
Result<msg::GroundTruth> from_idl(const idl::GroundTruth& in);

}  // namespace cobsp::transport::fastdds
