// Raw Cyclone DDS (C API) ping-pong: the baseline for the Cyclone backend.
// The sample is converted once, before timing, by the backend's own
// conversion (what the raw baseline writes is the same CDR as the API's).
#include <dds/dds.h>

#include "cobsp_messages.h"
#include "pingpong.hpp"
#include "pingpong_detail.hpp"
#include "transport/cyclone/cyclone_config.hpp"
#include "transport/cyclone/cyclone_convert.hpp"

namespace cobsp::bench {
namespace {

using detail::bench_sample;
using detail::options;
using detail::SeqLatch;

template <class T>
struct CycloneWire;
template <>
struct CycloneWire<msg::Belief> {
  using Idl = cobsp_idl_Belief;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_Belief_desc; }
};
template <>
struct CycloneWire<msg::MeasurementBatch> {
  using Idl = cobsp_idl_MeasurementBatch;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_MeasurementBatch_desc; }
};

template <class T>
class RawCyclone {
 public:
  using Idl = typename CycloneWire<T>::Idl;
  RawCyclone(const PingPongConfig& c, const std::string& out_topic, const std::string& in_topic,
             bool echo)
      : echo_(echo) {
    const std::string config = transport::cyclone::domain_config(options(c));
    domain_ = dds_create_domain(c.domain_id, config.c_str());
    participant_ = dds_create_participant(c.domain_id, nullptr, nullptr);
    const dds_entity_t out = dds_create_topic(participant_, CycloneWire<T>::desc(),
                                              out_topic.c_str(), nullptr, nullptr);
    const dds_entity_t in = dds_create_topic(participant_, CycloneWire<T>::desc(),
                                             in_topic.c_str(), nullptr, nullptr);
    auto wq = transport::cyclone::endpoint_qos(detail::qos<T>(), true);
    auto rq = transport::cyclone::endpoint_qos(detail::qos<T>(), false);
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
      const auto* m = static_cast<const Idl*>(samples[0]);
      if (info[0].valid_data) {
        if (self->echo_) {
          dds_write(self->writer_, m);
        } else {
          self->latch_.set(m->seq);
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
  bool write_and_wait(const Idl& m, std::chrono::milliseconds timeout) {
    dds_write(writer_, &m);
    return latch_.wait_for(m.seq, timeout);
  }

 private:
  const bool echo_;
  dds_entity_t domain_ = 0, participant_ = 0, writer_ = 0, reader_ = 0;
  SeqLatch latch_;
};

template <class T>
class RawCyclonePinger final : public Pinger {
 public:
  explicit RawCyclonePinger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/ping", c.prefix + "/pong", false), message_(bench_sample<T>(0)) {
    sample_ = {};
    transport::cyclone::to_idl(message_, sample_, scratch_);  // borrows message_'s buffers
  }
  bool wait_ready(std::chrono::milliseconds t) override { return dds_.matched(t); }
  bool round_trip(std::chrono::milliseconds t) override {
    ++sample_.seq;
    return dds_.write_and_wait(sample_, t);
  }

 private:
  RawCyclone<T> dds_;
  T message_;
  transport::cyclone::Scratch scratch_;
  typename CycloneWire<T>::Idl sample_;
};

template <class T>
class RawCyclonePonger final : public Ponger {
 public:
  explicit RawCyclonePonger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/pong", c.prefix + "/ping", true) {}

 private:
  RawCyclone<T> dds_;
};

}  // namespace

std::unique_ptr<Pinger> make_raw_cyclone_pinger(const PingPongConfig& c) {
  if (c.payload == Payload::kBelief) return std::make_unique<RawCyclonePinger<msg::Belief>>(c);
  return std::make_unique<RawCyclonePinger<msg::MeasurementBatch>>(c);
}
std::unique_ptr<Ponger> make_raw_cyclone_ponger(const PingPongConfig& c) {
  if (c.payload == Payload::kBelief) return std::make_unique<RawCyclonePonger<msg::Belief>>(c);
  return std::make_unique<RawCyclonePonger<msg::MeasurementBatch>>(c);
}

}  // namespace cobsp::bench
