// Domain <-> Cyclone DDS generated C types (idlc). The one place that knows
// both. Outgoing samples borrow the domain message's memory (and a Scratch
// for nested sequences), so both must outlive the dds_write call.
#pragma once

#include <vector>

#include "cobsp_messages.h"
#include "core/status.hpp"
#include "msg/messages.hpp"

namespace cobsp::transport::cyclone {

struct Scratch {
  std::vector<cobsp_idl_CrossCovariance> cross;
  std::vector<cobsp_idl_LandmarkObservation> observations;
  std::vector<cobsp_idl_RelativePose> relative_poses;
  std::vector<cobsp_idl_ImuIncrement> raw_imu;
  std::vector<cobsp_idl_MutualObservation> mutual;
  std::vector<cobsp_idl_RouteCommand> routes;
  std::vector<std::vector<cobsp_idl_Point2>> route_waypoints;
  std::vector<cobsp_idl_Waypoint> waypoints;
  std::vector<cobsp_idl_KnownLandmark> landmarks;
  std::vector<cobsp_idl_ImuSample> imu_samples;
};

void to_idl(const msg::Belief& in, cobsp_idl_Belief& out, Scratch& scratch);
void to_idl(const msg::MeasurementBatch& in, cobsp_idl_MeasurementBatch& out, Scratch& scratch);
void to_idl(const msg::Plan& in, cobsp_idl_Plan& out, Scratch& scratch);
void to_idl(const msg::TeamMember& in, cobsp_idl_TeamMember& out, Scratch&);
void to_idl(const msg::KnownRegion& in, cobsp_idl_KnownRegion& out, Scratch& scratch);
void to_idl(const msg::ImuSamples& in, cobsp_idl_ImuSamples& out, Scratch& scratch);
void to_idl(const msg::CameraFrame& in, cobsp_idl_CameraFrame& out, Scratch& scratch);
void to_idl(const msg::SensorFrame& in, cobsp_idl_SensorFrame& out, Scratch& scratch);
void to_idl(const msg::TeamDecision& in, cobsp_idl_TeamDecision& out, Scratch& scratch);
void to_idl(const msg::RepairRequest& in, cobsp_idl_RepairRequest& out, Scratch&);
void to_idl(const msg::GroundTruth& in, cobsp_idl_GroundTruth& out, Scratch&);

Result<msg::Belief> from_idl(const cobsp_idl_Belief& in);
Result<msg::MeasurementBatch> from_idl(const cobsp_idl_MeasurementBatch& in);
Result<msg::Plan> from_idl(const cobsp_idl_Plan& in);
Result<msg::TeamMember> from_idl(const cobsp_idl_TeamMember& in);
Result<msg::KnownRegion> from_idl(const cobsp_idl_KnownRegion& in);
Result<msg::ImuSamples> from_idl(const cobsp_idl_ImuSamples& in);
Result<msg::CameraFrame> from_idl(const cobsp_idl_CameraFrame& in);
Result<msg::SensorFrame> from_idl(const cobsp_idl_SensorFrame& in);
Result<msg::TeamDecision> from_idl(const cobsp_idl_TeamDecision& in);
Result<msg::RepairRequest> from_idl(const cobsp_idl_RepairRequest& in);
Result<msg::GroundTruth> from_idl(const cobsp_idl_GroundTruth& in);

}  // namespace cobsp::transport::cyclone
