// Ping-pong over one DDS domain: a pinger writes a Belief (or a keyframe's
// MeasurementBatch) on <prefix>/ping and waits for its echo on
// <prefix>/pong; a ponger echoes every ping. Half a round trip is one
// transport hop (write to remote delivery).
// Two implementations per vendor: through cobsp's transport API (with
// conversion and validation), and raw vendor API on the generated types
// (the baseline the API is measured against, in the same run).
#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "transport/participant.hpp"

namespace cobsp::bench {

enum class Impl { kApi, kRaw };
// What travels: a ~2 KB Belief on the belief topic's QoS, or a robot's
// keyframe batch on the measurement log's.
enum class Payload { kBelief, kBatch };

struct PingPongConfig {
  Impl impl = Impl::kApi;
  Payload payload = Payload::kBelief;
  transport::Backend backend = transport::Backend::kFastDds;
  std::uint32_t domain_id = 0;
  std::string prefix = "cobsp_bench";
  // Empty: localhost only. Else the unicast-peer scope over these hosts
  // (the pinger's and the ponger's, e.g. two network namespaces on a veth
  // link: bench/run_all.sh transport_veth).
  std::vector<std::string> team_hosts;
};

class Pinger {
 public:
  virtual ~Pinger() = default;
  // Waits until the ponger is matched both ways.
  virtual bool wait_ready(std::chrono::milliseconds timeout) = 0;
  // One round trip; false on timeout.
  virtual bool round_trip(std::chrono::milliseconds timeout) = 0;
};

class Ponger {
 public:
  virtual ~Ponger() = default;
};

std::unique_ptr<Pinger> make_pinger(const PingPongConfig& config);
std::unique_ptr<Ponger> make_ponger(const PingPongConfig& config);

// "A,B,..." as PingPongConfig::team_hosts: an address list with exactly
// one address of this host (transport::unicast_peers_scope's check).
Result<std::vector<std::string>> parse_team_hosts(std::string_view list);

// Raw Cyclone implementations (pingpong_cyclone.cpp).
std::unique_ptr<Pinger> make_raw_cyclone_pinger(const PingPongConfig& config);
std::unique_ptr<Ponger> make_raw_cyclone_ponger(const PingPongConfig& config);

// The ~2 KB belief that travels (15x15 covariance, no cross-covariances).
msg::Belief bench_belief(std::uint64_t seq);
// A keyframe's batch as an E5 robot sends it: the pre-integrated IMU with
// its 15x15 covariance and bias Jacobian, 45 landmark observations, one
// relative pose (~3.8 KB of CDR).
msg::MeasurementBatch bench_batch(std::uint64_t seq);

}  // namespace cobsp::bench
