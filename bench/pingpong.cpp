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
using detail::bench_sample;
using detail::kProfile;
using detail::options;
using detail::SeqLatch;
using transport::QosProfile;

// ---- through cobsp's API -------------------------------------------------

template <class T>
class ApiPinger final : public Pinger {
 public:
  explicit ApiPinger(const PingPongConfig& c) {
    participant_ = transport::Participant::create(options(c)).value();
    pong_.emplace(participant_
                      ->create_subscriber<T>(c.prefix + "/pong", kProfile<T>,
                                             [this](const T& m) { latch_.set(m.seq); })
                      .value());
    ping_.emplace(participant_->create_publisher<T>(c.prefix + "/ping", kProfile<T>).value());
  }
  bool wait_ready(std::chrono::milliseconds timeout) override {
    return ping_->wait_for_subscribers(1, timeout) && pong_->wait_for_publishers(1, timeout);
  }
  bool round_trip(std::chrono::milliseconds timeout) override {
    sample_.seq = ++seq_;
    if (!ping_->write(sample_)) return false;
    return latch_.wait_for(seq_, timeout);
  }

 private:
  std::unique_ptr<transport::Participant> participant_;
  std::optional<transport::Subscriber<T>> pong_;
  std::optional<transport::Publisher<T>> ping_;
  SeqLatch latch_;
  T sample_ = bench_sample<T>(0);
  std::uint64_t seq_ = 0;
};

template <class T>
class ApiPonger final : public Ponger {
 public:
  explicit ApiPonger(const PingPongConfig& c) {
    participant_ = transport::Participant::create(options(c)).value();
    pong_.emplace(participant_->create_publisher<T>(c.prefix + "/pong", kProfile<T>).value());
    ping_.emplace(participant_
                      ->create_subscriber<T>(c.prefix + "/ping", kProfile<T>,
                                             [this](const T& m) { (void)pong_->write(m); })
                      .value());
  }

 private:
  std::unique_ptr<transport::Participant> participant_;
  std::optional<transport::Publisher<T>> pong_;
  std::optional<transport::Subscriber<T>> ping_;
};

// ---- raw Fast DDS ------------------------------------------------------------

template <class T>
struct FastWire;
template <>
struct FastWire<msg::Belief> {
  using Idl = idl::Belief;
  using PubSub = idl::BeliefPubSubType;
};
template <>
struct FastWire<msg::MeasurementBatch> {
  using Idl = idl::MeasurementBatch;
  using PubSub = idl::MeasurementBatchPubSubType;
};

template <class T>
class RawFast : public dds::DataReaderListener {
 public:
  using Idl = typename FastWire<T>::Idl;
  RawFast(const PingPongConfig& c, const std::string& out_topic, const std::string& in_topic,
          bool echo)
      : echo_(echo) {
    transport::fastdds::configure_library_once();
    auto qos = transport::fastdds::participant_qos(options(c)).value();
    participant_ =
        dds::DomainParticipantFactory::get_instance()->create_participant(c.domain_id, qos);
    dds::TypeSupport type(new typename FastWire<T>::PubSub());
    (void)type.register_type(participant_);
    auto* out = participant_->create_topic(out_topic, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    auto* in = participant_->create_topic(in_topic, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    dds::DataWriterQos wq = dds::DATAWRITER_QOS_DEFAULT;
    transport::fastdds::apply_qos(detail::qos<T>(), wq);
    wq.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
    dds::DataReaderQos rq = dds::DATAREADER_QOS_DEFAULT;
    transport::fastdds::apply_qos(detail::qos<T>(), rq);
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
  bool write_and_wait(Idl& m, std::chrono::milliseconds timeout) {
    writer_->write(&m);
    return latch_.wait_for(m.seq(), timeout);
  }

 private:
  using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;
  const bool echo_;
  dds::DomainParticipant* participant_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
  dds::DataReader* reader_ = nullptr;
  Idl in_;
  SeqLatch latch_;
};

template <class T>
class RawFastPinger final : public Pinger {
 public:
  explicit RawFastPinger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/ping", c.prefix + "/pong", false) {
    transport::fastdds::to_idl(bench_sample<T>(0), sample_);
  }
  bool wait_ready(std::chrono::milliseconds t) override { return dds_.matched(t); }
  bool round_trip(std::chrono::milliseconds t) override {
    sample_.seq(sample_.seq() + 1);
    return dds_.write_and_wait(sample_, t);
  }

 private:
  RawFast<T> dds_;
  typename FastWire<T>::Idl sample_;
};

template <class T>
class RawFastPonger final : public Ponger {
 public:
  explicit RawFastPonger(const PingPongConfig& c)
      : dds_(c, c.prefix + "/pong", c.prefix + "/ping", true) {}

 private:
  RawFast<T> dds_;
};

template <class T>
std::unique_ptr<Pinger> pinger_of(const PingPongConfig& c) {
  if (c.impl == Impl::kApi) return std::make_unique<ApiPinger<T>>(c);
  if (c.backend == transport::Backend::kFastDds) return std::make_unique<RawFastPinger<T>>(c);
  return make_raw_cyclone_pinger(c);
}

template <class T>
std::unique_ptr<Ponger> ponger_of(const PingPongConfig& c) {
  if (c.impl == Impl::kApi) return std::make_unique<ApiPonger<T>>(c);
  if (c.backend == transport::Backend::kFastDds) return std::make_unique<RawFastPonger<T>>(c);
  return make_raw_cyclone_ponger(c);
}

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

msg::MeasurementBatch bench_batch(std::uint64_t seq) {
  msg::MeasurementBatch b;
  b.robot_id = 1;
  b.seq = seq;
  b.keyframe = 12;
  b.stamp = 12.0;
  b.has_imu = true;
  b.imu.delta_t = 1.0;
  b.imu.delta_p = {15.0, 0.1, -0.2};
  b.imu.delta_v = {0.01, 0.02, 0.0};
  b.imu.covariance = 1e-6 * msg::Matrix15::Identity();
  b.imu.bias_jacobian.setConstant(1e-3);
  for (std::uint32_t i = 0; i < 45; ++i) {
    b.observations.push_back({1000 + i, {320.0 + i, 240.0 - i}});
  }
  msg::RelativePose r;
  r.other_robot_id = 2;
  r.other_keyframe = 12;
  r.p_AB = {0.0, -60.0, 0.0};
  r.covariance = Eigen::Matrix<double, 6, 1>(1e-6, 1e-6, 1e-6, 1e-2, 1e-2, 1e-2).asDiagonal();
  b.relative_poses.push_back(r);
  return b;
}

Result<std::vector<std::string>> parse_team_hosts(std::string_view list) {
  auto hosts = transport::parse_address_list(list);
  if (!hosts) return hosts.status();
  if (auto scope = transport::unicast_peers_scope(*hosts); !scope) return scope.status();
  return hosts;
}

std::unique_ptr<Pinger> make_pinger(const PingPongConfig& c) {
  return c.payload == Payload::kBelief ? pinger_of<msg::Belief>(c)
                                       : pinger_of<msg::MeasurementBatch>(c);
}

std::unique_ptr<Ponger> make_ponger(const PingPongConfig& c) {
  return c.payload == Payload::kBelief ? ponger_of<msg::Belief>(c)
                                       : ponger_of<msg::MeasurementBatch>(c);
}

}  // namespace cobsp::bench
