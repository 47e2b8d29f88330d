// Pieces shared by the ping-pong implementations of both vendors.
#pragma once

#include <condition_variable>
#include <mutex>

#include "pingpong.hpp"
#include "transport/qos.hpp"

namespace cobsp::bench::detail {

inline const transport::QosSettings kQos =
    transport::qos_settings(transport::QosProfile::kBeliefState);

inline transport::ParticipantOptions options(const PingPongConfig& c) {
  transport::ParticipantOptions o;
  o.backend = c.backend;
  o.domain_id = c.domain_id;
  o.name = "cobsp-bench";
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
