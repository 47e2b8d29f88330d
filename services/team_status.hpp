// `cobsp status`: what a running team looks like from one more participant
// on its domain — members (every cobsp participant discovered, with its
// wire version), per robot the batches and beliefs seen (the durable
// history included), last keyframe, sequence number, incarnation and
// digest, the keyframes it advanced while watched, whether the replicas'
// digests agree at the newest keyframe every robot has reported, the
// planner's decisions, and the samples the transport refused.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "transport/participant.hpp"

namespace cobsp::services {

struct TeamStatusOptions {
  std::string run_id;                  // the team's (topics cobsp/<run id>/...)
  transport::ParticipantOptions participant;  // domain, backend, network scope
  // How long to watch (> 0). Members appear as they are discovered: a
  // participant whose first announcements were missed is announced again
  // within Fast DDS's 3 s period, so watch longer than that.
  std::chrono::milliseconds watch{5000};
  Status validate() const;
};

// The status as JSON (team_status.cpp lists the fields). An error when the
// options are wrong or the participant cannot be created; a team nobody
// runs is a status with no robots.
Result<nlohmann::json> observe_team(const TeamStatusOptions& options);

// `cobsp echo TOPIC`: every sample of one of the team's topics ("sensors",
// "measurements", "belief", "decisions"), the durable history first, as
// JSON (services/message_json.hpp), optionally of one robot only.
struct EchoOptions {
  std::string run_id, topic;
  std::uint32_t robot = 0;                     // 0: every robot
  transport::ParticipantOptions participant;
  long count = 0;                              // stop after this many; 0: no limit
  std::chrono::milliseconds watch{0};          // stop after this long; 0: no limit
  Status validate() const;
};
// Calls `sink` per sample until `count`, `watch` or `*stop`; returns how
// many were echoed.
Result<long> echo_topic(const EchoOptions& options,
                        const std::function<void(const nlohmann::json&)>& sink,
                        const std::atomic<bool>* stop = nullptr);

}  // namespace cobsp::services
