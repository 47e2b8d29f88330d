#include "team_status.hpp"

#include <map>
#include <thread>

#include "message_json.hpp"
#include "team_services.hpp"
#include "transport/topics.hpp"

namespace cobsp::services {

Status TeamStatusOptions::validate() const {
  if (auto t = team_topics(run_id); !t) return t.status();
  if (watch <= std::chrono::milliseconds(0)) {
    return invalid_argument("TeamStatusOptions.watch must be > 0");
  }
  return participant.validate();
}

namespace {

using Clock = std::chrono::steady_clock;

struct RobotSeen {
  long batches = 0, beliefs = 0;
  long long last_batch_keyframe = -1, last_belief_keyframe = -1;
  std::uint64_t last_seq = 0;
  std::uint32_t incarnation = 0;
  std::map<std::uint32_t, std::uint64_t> digests;  // keyframe -> belief digest
  long long keyframe_at_start = -1;                 // after the history burst
};

nlohmann::json refused(const transport::SubscriberStats& s) {
  return {{"received", s.received},
          {"malformed", s.rejected_malformed},
          {"replays", s.rejected_replay},
          {"queue_full", s.dropped_queue_full},
          {"last_error", s.last_error}};
}

std::string hex(std::uint64_t v) {
  char buf[19];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(v));
  return buf;
}

}  // namespace

namespace {
// An observer's own participant, named for what it does.
Result<std::unique_ptr<transport::Participant>> observer(transport::ParticipantOptions options,
                                                         const std::string& name) {
  options.name = name;
  return transport::Participant::create(options);
}
}  // namespace

Result<nlohmann::json> observe_team(const TeamStatusOptions& options) {
  if (Status s = options.validate(); !s) return s;
  auto topics = team_topics(options.run_id);
  const transport::ParticipantOptions& po = options.participant;
  auto participant = observer(po, "cobsp-status");
  if (!participant) return participant.status();
  transport::Participant& p = **participant;
  using transport::Topic;
  auto batches = p.create_subscriber<msg::MeasurementBatch>(
      topics->measurements(), Topic<msg::MeasurementBatch>::kProfile);
  if (!batches) return batches.status();
  auto beliefs = p.create_subscriber<msg::Belief>(topics->belief(), Topic<msg::Belief>::kProfile);
  if (!beliefs) return beliefs.status();
  auto decisions = p.create_subscriber<msg::TeamDecision>(topics->decisions(),
                                                          Topic<msg::TeamDecision>::kProfile);
  if (!decisions) return decisions.status();

  std::map<std::uint32_t, RobotSeen> robots;
  long n_decisions = 0, n_plans = 0;
  long long last_decision = -1;
  bool mission_over = false;
  const auto take_all = [&] {
    for (const msg::MeasurementBatch& b : batches->take()) {
      RobotSeen& r = robots[b.robot_id];
      ++r.batches;
      r.last_batch_keyframe = std::max<long long>(r.last_batch_keyframe, b.keyframe);
      r.last_seq = std::max(r.last_seq, b.seq);
      r.incarnation = std::max(r.incarnation, b.incarnation);
    }
    for (const msg::Belief& b : beliefs->take()) {
      RobotSeen& r = robots[b.robot_id];
      ++r.beliefs;
      r.last_belief_keyframe = std::max<long long>(r.last_belief_keyframe, b.keyframe);
      r.digests[b.keyframe] = b.digest;
    }
    for (const msg::TeamDecision& d : decisions->take()) {
      ++n_decisions;
      n_plans += d.has_plan;
      last_decision = std::max<long long>(last_decision, d.keyframe);
      mission_over |= d.mission_over;
    }
  };
  // The durable history arrives first, in a burst; what comes after it is
  // the team advancing.
  const auto start = Clock::now();
  const auto settled = start + std::min(options.watch / 2, std::chrono::milliseconds(500));
  bool marked = false;
  while (Clock::now() < start + options.watch) {
    batches->wait_for_samples(1, std::chrono::milliseconds(20));
    take_all();
    if (!marked && Clock::now() >= settled) {
      for (auto& [id, r] : robots) r.keyframe_at_start = r.last_batch_keyframe;
      marked = true;
    }
  }
  take_all();
  const double advancing_s =
      std::chrono::duration<double>(start + options.watch - settled).count();

  nlohmann::json out;
  out["run_id"] = options.run_id;
  out["domain"] = po.domain_id;
  out["backend"] = std::string(transport::to_string(po.backend));
  out["watched_s"] = std::chrono::duration<double>(options.watch).count();
  const transport::PeerStats peers = p.peer_stats();
  nlohmann::json members = nlohmann::json::array();
  for (const auto& m : peers.peers) members.push_back({{"name", m.name}, {"wire_version", m.wire_version}});
  out["participants"] = members;  // every cobsp participant of the domain
  out["participants_refused"] = peers.refused;
  if (peers.refused) out["participant_error"] = peers.last_error;
  nlohmann::json rows = nlohmann::json::array();
  // The newest keyframe every robot has a belief of, and whether the
  // replicas' digests agree there.
  long long common = -1;
  bool first = true;
  for (const auto& [id, r] : robots) {
    const long long newest = r.digests.empty() ? -1 : static_cast<long long>(r.digests.rbegin()->first);
    common = first ? newest : std::min(common, newest);
    first = false;
  }
  std::optional<std::uint64_t> agreed;
  bool digests_equal = common >= 0;
  for (const auto& [id, r] : robots) {
    nlohmann::json row{{"robot", id},
                       {"batches", r.batches},
                       {"last_batch_keyframe", r.last_batch_keyframe},
                       {"last_seq", r.last_seq},
                       {"incarnation", r.incarnation},
                       {"beliefs", r.beliefs},
                       {"last_belief_keyframe", r.last_belief_keyframe}};
    // The digest of its newest belief (of last_belief_keyframe).
    if (!r.digests.empty()) row["digest"] = hex(r.digests.rbegin()->second);
    const long long advanced =
        r.keyframe_at_start < 0 ? r.last_batch_keyframe + 1 : r.last_batch_keyframe - r.keyframe_at_start;
    row["keyframes_per_s"] = advancing_s > 0 ? static_cast<double>(advanced) / advancing_s : 0.0;
    if (common >= 0) {
      auto it = r.digests.find(static_cast<std::uint32_t>(common));
      if (it == r.digests.end()) {
        digests_equal = false;  // keep-last 1: its belief of `common` was replaced
      } else if (!agreed) {
        agreed = it->second;
      } else if (*agreed != it->second) {
        digests_equal = false;
      }
    }
    rows.push_back(std::move(row));
  }
  out["robots"] = rows;
  out["digests_compared_at_keyframe"] = common;
  out["digests_equal"] = digests_equal;
  out["planner"] = {{"decisions", n_decisions},
                    {"plans", n_plans},
                    {"last_keyframe", last_decision},
                    {"mission_over", mission_over}};
  out["refused_samples"] = {{"measurements", refused(batches->stats())},
                            {"belief", refused(beliefs->stats())},
                            {"decisions", refused(decisions->stats())}};
  return out;
}

Status EchoOptions::validate() const {
  if (auto t = team_topics(run_id); !t) return t.status();
  if (topic != "sensors" && topic != "measurements" && topic != "belief" && topic != "decisions" &&
      topic != "repair" && topic != "truth") {
    return invalid_argument("topic '" + topic +
                            "': one of sensors, measurements, belief, decisions, repair, truth");
  }
  if (count < 0 || watch < std::chrono::milliseconds(0)) {
    return invalid_argument("EchoOptions: count and watch must be >= 0");
  }
  return participant.validate();
}

namespace {

template <class T>
Result<long> echo(transport::Participant& p, const std::string& name, const EchoOptions& o,
                  const std::function<void(const nlohmann::json&)>& sink,
                  const std::atomic<bool>* stop) {
  auto sub = p.create_subscriber<T>(name, transport::Topic<T>::kProfile);
  if (!sub) return sub.status();
  const auto end = Clock::now() + o.watch;
  long echoed = 0;
  const auto robot_of = [](const T& m) {
    if constexpr (std::is_same_v<T, msg::TeamDecision>) {
      return 0u;  // the team's
    } else if constexpr (std::is_same_v<T, msg::RepairRequest>) {
      return m.robot_id;  // whose batches are asked for
    } else {
      return m.robot_id;
    }
  };
  while ((o.watch.count() == 0 || Clock::now() < end) && !(stop && *stop)) {
    sub->wait_for_samples(1, std::chrono::milliseconds(20));
    for (const T& m : sub->take()) {
      if (o.robot != 0 && robot_of(m) != 0 && robot_of(m) != o.robot) continue;
      sink(to_json(m));
      if (++echoed == o.count) return echoed;
    }
  }
  return echoed;
}

}  // namespace

Result<long> echo_topic(const EchoOptions& o,
                        const std::function<void(const nlohmann::json&)>& sink,
                        const std::atomic<bool>* stop) {
  if (Status s = o.validate(); !s) return s;
  auto topics = team_topics(o.run_id);
  auto participant = observer(o.participant, "cobsp-echo");
  if (!participant) return participant.status();
  if (o.topic == "sensors") return echo<msg::SensorFrame>(**participant, topics->sensors(), o, sink, stop);
  if (o.topic == "measurements") {
    return echo<msg::MeasurementBatch>(**participant, topics->measurements(), o, sink, stop);
  }
  if (o.topic == "belief") return echo<msg::Belief>(**participant, topics->belief(), o, sink, stop);
  if (o.topic == "truth") return echo<msg::GroundTruth>(**participant, topics->truth(), o, sink, stop);
  if (o.topic == "repair") {
    return echo<msg::RepairRequest>(**participant, topics->repair(), o, sink, stop);
  }
  return echo<msg::TeamDecision>(**participant, topics->decisions(), o, sink, stop);
}

}  // namespace cobsp::services
