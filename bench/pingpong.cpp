#include "pingpong.hpp"

#include <condition_variable>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <mutex>

#include "cobsp_messagesPubSubTypes.h"
#include "pingpong_detail.hpp"
#include "transport/fastdds/fastdds_config.hpp"
#include "transport/fastdds/fastdds_convert.hpp"
#include "transport/qos.hpp"

namespace cobsp::bench {
namespace {

namespace dds = eprosima::fastdds::dds;
using detail::kQos;
using detail::options;
using detail::SeqLatch;
using transport::QosProfile;

// ---- through cobsp's API -------------------------------------------------

class ApiPinger final : public Pinger {
 public:
  explicit ApiPinger(const PingPongConfig& c) {
    participant_ = transport::Participant::create(options(c)).value();
    pong_.emplace(
        participant_
            ->create_subscriber<msg::Belief>(c.prefix + "/pong", QosProfile::kBeliefState,
                                             [this](const msg::Belief& b) { latch_.set(b.seq); })
            .value());
    ping_.emplace(
        participant_->create_publisher<msg::Belief>(c.prefix + "/ping", QosProfile::kBeliefState)
            .value());
  }
  bool wait_ready(std::chrono::milliseconds timeout) override {
    return ping_->wait_for_subscribers(1, timeout) && pong_->wait_for_publishers(1, timeout);
  }
  bool round_trip(std::chrono::milliseconds timeout) override {
    belief_.seq = ++seq_;
    if (!ping_->write(belief_)) return false;
    return latch_.wait_for(seq_, timeout);
  }

 private:
  std::unique_ptr<transport::Participant> participant_;
  std::optional<transport::Subscriber<msg::Belief>> pong_;
  std::optional<transport::Publisher<msg::Belief>> ping_;
  SeqLatch latch_;
  msg::Belief belief_ = bench_belief(0);
  std::uint64_t seq_ = 0;
};

class ApiPonger final : public Ponger {
 public:
  explicit ApiPonger(const PingPongConfig& c) {
    participant_ = transport::Participant::create(options(c)).value();
    pong_.emplace(
        participant_->create_publisher<msg::Belief>(c.prefix + "/pong", QosProfile::kBeliefState)
            .value());
    ping_.emplace(participant_
                      ->create_subscriber<msg::Belief>(
                          c.prefix + "/ping", QosProfile::kBeliefState,
                          [this](const msg::Belief& b) { (void)pong_->write(b); })
                      .value());
  }

 private:
  std::unique_ptr<transport::Participant> participant_;
  std::optional<transport::Publisher<msg::Belief>> pong_;
  std::optional<transport::Subscriber<msg::Belief>> ping_;
};

// ---- raw Fast DDS ------------------------------------------------------------

class RawFast : public dds::DataReaderListener {
 public:
  RawFast(const PingPongConfig& c, const std::string& out_topic, const std::string& in_topic,
          bool echo)
      : echo_(echo) {
    transport::fastdds::configure_library_once();
    auto qos = transport::fastdds::participant_qos(options(c)).value();
    participant_ =
        dds::DomainParticipantFactory::get_instance()->create_participant(c.domain_id, qos);
    dds::TypeSupport type(new idl::BeliefPubSubType());
    (void)type.register_type(participant_);
    auto* out = participant_->create_topic(out_topic, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    auto* in = participant_->create_topic(in_topic, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    dds::DataWriterQos wq = dds::DATAWRITER_QOS_DEFAULT;
    transport::fastdds::apply_qos(kQos, wq);
    wq.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
    dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
    transport::fastdds::apply_qos(kQos, rq);
    writer_ =
        participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT)->create_datawriter(out, wq);
    reader_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT)
                  ->create_datareader(in, rq, this);
  }
  ~RawFast() override {
    (void)reader_->set_listener(nullptr);
    (void)participant_->delete_contained_entities();
    (void)dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  void on_data_available(dds::DataReader* r) override {
    dds::SampleInfo info;
    while (r->take_next_sample(&in_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (echo_) {
        writer_->write(&in_);
      } else {
        latch_.set(in_.seq());
      }
    }
  }
  bool matched(std::chrono::milliseconds timeout) {
    return transport::detail::wait_until(
        [&] {
          dds::PublicationMatchedStatus w;
          dds::SubscriptionMatchedStatus r;
          writer_->get_publication_matched_status(w);
          reader_->get_subscription_matched_status(r);
          return w.current_count > 0 && r.current_count > 0;
        },
        timeout);
  }
  bool write_and_wait(idl::Belief& b, std::chrono::milliseconds timeout) {
    writer_->write(&b);
    return latch_.wait_for(b.seq(), timeout);
  }

 private:
  using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
  const bool echo_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
  dds::DataReader* reader_ = nullptr;
  idl::Belief in_;
  SeqLatch latch_;
};

class RawFastPinger final : public Pinger {
 public:
  explicit RawFastPinger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/ping", c.prefix + "/pong", false) {
    transport::fastdds::to_idl(bench_belief(0), belief_);
  }
  bool wait_ready(std::chrono::milliseconds t) override { return dds_.matched(t); }
  bool round_trip(std::chrono::milliseconds t) override {
    belief_.seq(belief_.seq() + 1);
    return dds_.write_and_wait(belief_, t);
  }

 private:
  RawFast dds_;
  idl::Belief belief_;
};

class RawFastPonger final : public Ponger {
 public:
  explicit RawFastPonger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/pong", c.prefix + "/ping", true) {}

 private:
  RawFast dds_;
};

}  // namespace

msg::Belief bench_belief(std::uint64_t seq) {
  msg::Belief b;
  b.robot_id = 1;
  b.seq = seq;
  b.p_WB = {100.0, 20.0, 100.0};
  b.v_WB = {15.0, 0.0, 0.0};
  b.covariance = msg::Matrix15::Identity();
  return b;
}

std::unique_ptr<Pinger> make_pinger(const PingPongConfig& c) {
  if (c.impl == Impl::kApi) return std::make_unique<ApiPinger>(c);
  if (c.backend == transport::Backend::kFastDds) {
    return std::make_unique<RawFastPinger>(c);
  }
  return make_raw_cyclone_pinger(c);
}

std::unique_ptr<Ponger> make_ponger(const PingPongConfig& c) {
  if (c.impl == Impl::kApi) return std::make_unique<ApiPonger>(c);
  if (c.backend == transport::Backend::kFastDds) {
    return std::make_unique<RawFastPonger>(c);
  }
  return make_raw_cyclone_ponger(c);
}

}  // namespace cobsp::bench
