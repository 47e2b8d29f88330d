// Raw Cyclone DDS (C API) ping-pong: the baseline for the Cyclone backend.
#include <dds/dds.h>

#include "cobsp_messages.h"
#include "pingpong.hpp"
#include "pingpong_detail.hpp"
#include "transport/cyclone/cyclone_config.hpp"

namespace cobsp::bench {
namespace {

using detail::kQos;
using detail::options;
using detail::SeqLatch;

class RawCyclone {
 public:
  RawCyclone(const PingPongConfig& c, const std::string& out_topic, const std::string& in_topic,
             bool echo)
      : echo_(echo) {
    const std::string config = transport::cyclone::domain_config(options(c));
    domain_ = dds_create_domain(c.domain_id, config.c_str());
    participant_ = dds_create_participant(c.domain_id, nullptr, nullptr);
    const dds_entity_t out =
        dds_create_topic(participant_, &cobsp_idl_Belief_desc, out_topic.c_str(), nullptr, nullptr);
    const dds_entity_t in =
        dds_create_topic(participant_, &cobsp_idl_Belief_desc, in_topic.c_str(), nullptr, nullptr);
    auto wq = transport::cyclone::endpoint_qos(kQos, true);
    auto rq = transport::cyclone::endpoint_qos(kQos, false);
    writer_ = dds_create_writer(participant_, out, wq.get(), nullptr);
    dds_listener_t* l = dds_create_listener(this);
    dds_lset_data_available(l, &RawCyclone::on_data);
    reader_ = dds_create_reader(participant_, in, rq.get(), l);
    dds_delete_listener(l);
  }
  ~RawCyclone() {
    dds_delete(participant_);
    if (domain_ > 0) dds_delete(domain_);
  }
  static void on_data(dds_entity_t reader, void* arg) {
    auto* self = static_cast<RawCyclone*>(arg);
    void* samples[1] = {nullptr};
    dds_sample_info_t info[1];
    while (dds_take(reader, samples, info, 1, 1) > 0) {
      const auto* b = static_cast<const cobsp_idl_Belief*>(samples[0]);
      if (info[0].valid_data) {
        if (self->echo_) {
          dds_write(self->writer_, b);
        } else {
          self->latch_.set(b->seq);
        }
      }
      dds_return_loan(reader, samples, 1);
    }
  }
  bool matched(std::chrono::milliseconds timeout) {
    return transport::detail::wait_until(
        [&] {
          dds_publication_matched_status_t w{};
          dds_subscription_matched_status_t r{};
          dds_get_publication_matched_status(writer_, &w);
          dds_get_subscription_matched_status(reader_, &r);
          return w.current_count > 0 && r.current_count > 0;
        },
        timeout);
  }
  bool write_and_wait(const cobsp_idl_Belief& b, std::chrono::milliseconds timeout) {
    dds_write(writer_, &b);
    return latch_.wait_for(b.seq, timeout);
  }

 private:
  const bool echo_;
  dds_entity_t domain_ = 0, participant_ = 0, writer_ = 0, reader_ = 0;
  SeqLatch latch_;
};

class RawCyclonePinger final : public Pinger {
 public:
  explicit RawCyclonePinger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/ping", c.prefix + "/pong", false), belief_(bench_belief(0)) {
    sample_ = {};
    sample_.robot_id = belief_.robot_id;
    sample_.q_WB[0] = 1.0;
    sample_.covariance._maximum = sample_.covariance._length = 225;
    sample_.covariance._buffer = belief_.covariance.data();
    sample_.covariance._release = false;
  }
  bool wait_ready(std::chrono::milliseconds t) override { return dds_.matched(t); }
  bool round_trip(std::chrono::milliseconds t) override {
    ++sample_.seq;
    return dds_.write_and_wait(sample_, t);
  }

 private:
  RawCyclone dds_;
  msg::Belief belief_;
  cobsp_idl_Belief sample_;
};

class RawCyclonePonger final : public Ponger {
 public:
  explicit RawCyclonePonger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/pong", c.prefix + "/ping", true) {}

 private:
  RawCyclone dds_;
};

}  // namespace

std::unique_ptr<Pinger> make_raw_cyclone_pinger(const PingPongConfig& c) {
  return std::make_unique<RawCyclonePinger>(c);
}
std::unique_ptr<Ponger> make_raw_cyclone_ponger(const PingPongConfig& c) {
  return std::make_unique<RawCyclonePonger>(c);
}

}  // namespace cobsp::bench
