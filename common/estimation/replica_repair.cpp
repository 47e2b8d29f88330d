#include "estimation/replica_repair.hpp"

#include <algorithm>
#include <random>

#include "msg/limits.hpp"

namespace cobsp::estimation {

Status RepairOptions::validate() const {
  if (grace.count() < 0 || retry.count() <= 0 || max_retry < retry) {
    return invalid_argument(
        "RepairOptions: grace must be >= 0 ms, retry > 0 ms and max_retry >= retry");
  }
  return Status::ok();
}

Result<ReplicaRepair> ReplicaRepair::create(std::uint32_t own_robot, std::uint32_t requester_id,
                                            std::string requester, RepairOptions options) {
  if (Status s = options.validate(); !s) return s.with_context("repair of " + requester);
  return ReplicaRepair(own_robot, requester_id, std::move(requester), options);
}

ReplicaRepair::ReplicaRepair(std::uint32_t own_robot, std::uint32_t requester_id,
                             std::string requester, RepairOptions options)
    : own_robot_(own_robot),
      requester_id_(requester_id),
      requester_(std::move(requester)),
      options_(options) {
  if (requester_.size() > msg::kMaxNameLength) requester_.resize(msg::kMaxNameLength);
}

std::vector<msg::RepairRequest> ReplicaRepair::due(const TeamReplica& replica,
                                                   Clock::time_point now) {
  std::vector<msg::RepairRequest> out;
  const int newest = replica.newest_keyframe_held();
  for (const RobotOptions& r : replica.options().robots) {
    // Everything below the keyframe due is fused, hence held: look above.
    int first = -1, last = -1;
    for (int k = replica.keyframe_due(); k < newest; ++k) {
      if (replica.held(r.robot, static_cast<std::uint32_t>(k)) != nullptr) continue;
      if (first < 0) first = k;
      last = k;
    }
    if (first < 0) {
      gaps_.erase(r.robot);
      continue;
    }
    last = std::min<int>(last, first + static_cast<int>(msg::kMaxRepairKeyframes) - 1);
    auto [it, fresh] = gaps_.try_emplace(r.robot);
    Gap& gap = it->second;
    if (fresh) gap.seen = now;
    gap.first = static_cast<std::uint32_t>(first);
    gap.last = static_cast<std::uint32_t>(last);
    if (now - gap.seen < options_.grace) continue;
    if (gap.sent && now - gap.sent_at < wait_after(gap.attempt)) continue;
    if (gap.sent) ++gap.attempt;
    msg::RepairRequest q;
    q.requester_id = requester_id_;
    q.seq = next_seq_++;
    q.robot_id = r.robot;
    q.first_keyframe = gap.first;
    q.last_keyframe = gap.last;
    q.attempt = gap.attempt;
    q.requester = requester_;
    out.push_back(std::move(q));
    gap.sent = true;
    gap.sent_at = now;
    ++counters_.requests;
  }
  return out;
}

std::chrono::milliseconds ReplicaRepair::wait_after(std::uint32_t attempt) const {
  // retry * 2^attempt, capped (the shift bounded so that it cannot overflow).
  const auto doubled = options_.retry.count() << std::min<std::uint32_t>(attempt, 20);
  return std::min(std::chrono::milliseconds(doubled), options_.max_retry);
}

std::vector<msg::MeasurementBatch> ReplicaRepair::answer(const TeamReplica& replica,
                                                         const msg::RepairRequest& request) {
  std::vector<msg::MeasurementBatch> out;
  if (request.requester_id == requester_id_) return out;
  if (request.attempt == 0 && request.robot_id != own_robot_) return out;
  for (std::uint64_t k = request.first_keyframe; k <= request.last_keyframe; ++k) {
    const msg::MeasurementBatch* b = replica.held(request.robot_id, static_cast<std::uint32_t>(k));
    if (b != nullptr) out.push_back(*b);
  }
  if (!out.empty()) {
    ++counters_.answered;
    counters_.batches_sent += static_cast<long>(out.size());
  }
  return out;
}

std::uint32_t random_requester_id() {
  std::random_device device;
  std::uniform_int_distribution<std::uint32_t> pick(1, UINT32_MAX);
  return pick(device);
}

}  // namespace cobsp::estimation
