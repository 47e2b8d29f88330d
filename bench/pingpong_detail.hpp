// Pieces shared by the ping-pong implementations of both vendors.
#pragma once

#include <condition_variable>
#include <mutex>
#include <type_traits>

#include "pingpong.hpp"
#include "transport/qos.hpp"

namespace cobsp::bench::detail {

template <class T>
inline constexpr transport::QosProfile kProfile = std::is_same_v<T, msg::Belief>
                                                      ? transport::QosProfile::kBeliefState
                                                      : transport::QosProfile::kMeasurementLog;
template <class T>
inline transport::QosSettings qos() {
  return transport::qos_settings(kProfile<T>);
}

template <class T>
T bench_sample(std::uint64_t seq) {
  if constexpr (std::is_same_v<T, msg::Belief>) {
    return bench_belief(seq);
  } else {
    return bench_batch(seq);
  }
}

inline transport::ParticipantOptions options(const PingPongConfig& c) {
  transport::ParticipantOptions o;
  o.backend = c.backend;
  o.domain_id = c.domain_id;
  o.name = "cobsp-bench";
  if (!c.team_hosts.empty()) o.network = transport::unicast_peers_scope(c.team_hosts).value();
  return o;
}

// Last sequence number seen, with a wait.
class SeqLatch {
 public:
  void set(std::uint64_t seq) {
    {
      std::lock_guard lock(mutex_);
      seq_ = seq;
    }
    cv_.notify_all();
  }
  bool wait_for(std::uint64_t seq, std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, timeout, [&] { return seq_ >= seq; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::uint64_t seq_ = 0;
};

}  // namespace cobsp::bench::detail
