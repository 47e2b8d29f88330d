// Repair of a replica's missing batches (plain data; the services carry
// the requests and answers over DDS). Durable DDS history dies with its
// writer, so a replica does not rely on it beyond short gaps: it finds what
// it misses from what it holds and asks the team; any replica holding the
// batches answers by publishing them again (same robot, incarnation, seq),
// and receivers refuse the copies they already hold by (robot, seq).
//
// A gap: robot r's keyframe j, not held, below the newest keyframe any held
// batch is of. In lockstep no robot's batch of keyframe j+1 exists before
// every robot's batch of j was published, so such a batch is lost, not late
// (a late joiner's first batch makes everything before it a gap). Wall
// clock decides only when to ask, never what is fused.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "estimation/team_replica.hpp"

namespace cobsp::estimation {

struct RepairOptions {
  // A gap is asked for once it is this old: the batch may be in flight
  // from a writer farther away than the one that revealed the gap.
  std::chrono::milliseconds grace{300};
  // Asked again (the next attempt: every holder answers) after this, then
  // after twice as long at each attempt, never more than max_retry apart: a
  // robot gone for good is asked after less and less often, not every
  // second for ever.
  std::chrono::milliseconds retry{1000};
  std::chrono::milliseconds max_retry{8000};
  Status validate() const;
};

struct RepairCounters {
  long requests = 0;      // sent
  long answered = 0;      // requests this replica answered
  long batches_sent = 0;  // batches it sent in answers
};

class ReplicaRepair {
 public:
  using Clock = std::chrono::steady_clock;
  // `own_robot`: the robot whose estimator holds this replica (0: none,
  // e.g. the planner); `requester_id` identifies its requests (random per
  // start), `requester` names it in logs. Options that do not validate are
  // an error.
  static Result<ReplicaRepair> create(std::uint32_t own_robot, std::uint32_t requester_id,
                                      std::string requester, RepairOptions options = {});

  // The requests due at `now` for what `replica` misses: per robot one
  // range, from the first keyframe missing to the last (batches held
  // inside it come again as counted duplicates).
  std::vector<msg::RepairRequest> due(const TeamReplica& replica, Clock::time_point now);
  // The held batches that answer `request`, in keyframe order: none for
  // its own requests; at attempt 0 only the robot's own estimator answers
  // (the others would only send copies), from attempt 1 every holder.
  std::vector<msg::MeasurementBatch> answer(const TeamReplica& replica,
                                            const msg::RepairRequest& request);
  const RepairCounters& counters() const { return counters_; }
  std::uint32_t requester_id() const { return requester_id_; }

 private:
  ReplicaRepair(std::uint32_t own_robot, std::uint32_t requester_id, std::string requester,
                RepairOptions options);
  struct Gap {
    std::uint32_t first = 0, last = 0;
    Clock::time_point seen;
    std::uint32_t attempt = 0;
    bool sent = false;
    Clock::time_point sent_at;
  };
  // How long after attempt `attempt` was sent the next one is due.
  std::chrono::milliseconds wait_after(std::uint32_t attempt) const;
  std::uint32_t own_robot_;
  std::uint32_t requester_id_;
  std::string requester_;
  RepairOptions options_;
  std::uint64_t next_seq_ = 0;
  std::map<std::uint32_t, Gap> gaps_;  // by robot
  RepairCounters counters_;
};

// A random requester id (never 0).
std::uint32_t random_requester_id();

}  // namespace cobsp::estimation
