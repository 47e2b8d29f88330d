// `cobsp status`: what a running team looks like from one more participant
// on its domain — members (every cobsp participant discovered, with its
// wire version), per robot the batches and beliefs seen (the durable
// history included), last keyframe, sequence number, incarnation and
// digest, the keyframes it advanced while watched, whether the replicas'
// digests agree at the newest keyframe every robot has reported, the
// planner's decisions, and the samples the transport refused.
#pragma once

#include <chrono>
#include <nlohmann/json.hpp>
#include <string>

#include "transport/participant.hpp"

namespace cobsp::services {

struct TeamStatusOptions {
  std::string run_id;                  // the team's (topics cobsp/<run id>/...)
  transport::ParticipantOptions participant;  // domain, backend, network scope
  std::chrono::milliseconds watch{3000};      // how long to watch (> 0)
  Status validate() const;
};

// The status as JSON (team_status.cpp lists the fields). An error when the
// options are wrong or the participant cannot be created; a team nobody
// runs is a status with no robots.
Result<nlohmann::json> observe_team(const TeamStatusOptions& options);

}  // namespace cobsp::services
