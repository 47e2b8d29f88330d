// Fast DDS (C++ API) backend. Vendor return codes become our Status in
// exactly one function, from_fastdds().
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <array>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <map>
#include <mutex>
#include <shared_mutex>
#include <sstream>

#include "cobsp_messagesPubSubTypes.h"
#include "transport/backends.hpp"
#include "transport/fastdds/fastdds_config.hpp"
#include "transport/fastdds/fastdds_convert.hpp"

namespace cobsp::transport {
namespace {

namespace dds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastdds::rtps;
namespace rtps_legacy = eprosima::fastrtps::rtps;
using eprosima::fastrtps::types::ReturnCode_t;

Status from_fastdds(const ReturnCode_t& rc, const std::string& what) {
  if (rc == ReturnCode_t::RETCODE_OK) return Status::ok();
  const std::string where = "Fast DDS: " + what;
  switch (rc()) {
    case ReturnCode_t::RETCODE_TIMEOUT:
      return {StatusCode::kTimeout, where + " timed out"};
    case ReturnCode_t::RETCODE_BAD_PARAMETER:
      return invalid_argument(where + ": bad parameter");
    case ReturnCode_t::RETCODE_INCONSISTENT_POLICY:
      return invalid_argument(where + ": inconsistent QoS policy");
    case ReturnCode_t::RETCODE_OUT_OF_RESOURCES:
      return {StatusCode::kUnavailable, where + ": out of resources"};
    case ReturnCode_t::RETCODE_NOT_ENABLED:
      return {StatusCode::kUnavailable, where + ": entity not enabled"};
    case ReturnCode_t::RETCODE_PRECONDITION_NOT_MET:
      return {StatusCode::kUnavailable, where + ": precondition not met"};
    default:
      return {StatusCode::kUnavailable,
              where + " failed (return code " + std::to_string(rc()) + ")"};
  }
}

// Fast DDS creation calls return nullptr instead of a code.
Status created(const void* entity, const std::string& what) {
  return from_fastdds(entity != nullptr ? ReturnCode_t::RETCODE_OK : ReturnCode_t::RETCODE_ERROR,
                      what);
}

template <class T>
struct FastTypes;
template <>
struct FastTypes<msg::Belief> {
  using Idl = idl::Belief;
  using PubSub = idl::BeliefPubSubType;
};
template <>
struct FastTypes<msg::MeasurementBatch> {
  using Idl = idl::MeasurementBatch;
  using PubSub = idl::MeasurementBatchPubSubType;
};
template <>
struct FastTypes<msg::Plan> {
  using Idl = idl::Plan;
  using PubSub = idl::PlanPubSubType;
};
template <>
struct FastTypes<msg::TeamMember> {
  using Idl = idl::TeamMember;
  using PubSub = idl::TeamMemberPubSubType;
};
template <>
struct FastTypes<msg::KnownRegion> {
  using Idl = idl::KnownRegion;
  using PubSub = idl::KnownRegionPubSubType;
};
template <>
struct FastTypes<msg::ImuSamples> {
  using Idl = idl::ImuSamples;
  using PubSub = idl::ImuSamplesPubSubType;
};
template <>
struct FastTypes<msg::CameraFrame> {
  using Idl = idl::CameraFrame;
  using PubSub = idl::CameraFramePubSubType;
};
template <>
struct FastTypes<msg::SensorFrame> {
  using Idl = idl::SensorFrame;
  using PubSub = idl::SensorFramePubSubType;
};
template <>
struct FastTypes<msg::TeamDecision> {
  using Idl = idl::TeamDecision;
  using PubSub = idl::TeamDecisionPubSubType;
};
template <>
struct FastTypes<msg::GroundTruth> {
  using Idl = idl::GroundTruth;
  using PubSub = idl::GroundTruthPubSubType;
};
template <>
struct FastTypes<msg::RepairRequest> {
  using Idl = idl::RepairRequest;
  using PubSub = idl::RepairRequestPubSubType;
};

eprosima::fastrtps::Duration_t to_duration(std::chrono::nanoseconds ns) {
  const auto count = ns.count();
  return eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(count / 1000000000),
                                        static_cast<std::uint32_t>(count % 1000000000));
}

// Entities of one participant, shared by its ports so that a publisher or
// subscriber may outlive the Participant object.
// Reports every discovered participant to the PeerMonitor (Fast DDS calls
// it from its discovery thread, whatever the status mask).
class FastPeerListener final : public dds::DomainParticipantListener {
 public:
  explicit FastPeerListener(std::shared_ptr<detail::PeerMonitor> peers)
      : peers_(std::move(peers)) {}
  void on_participant_discovery(dds::DomainParticipant* /*participant*/,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
    if (info.status != Status::DISCOVERED_PARTICIPANT &&
        info.status != Status::CHANGED_QOS_PARTICIPANT) {
      return;
    }
    const auto& data = info.info.m_userData.data_vec();
    std::ostringstream id;
    id << info.info.m_guid;
    peers_->on_discovered(id.str(), info.info.m_participantName.to_string(),
                          std::string_view(reinterpret_cast<const char*>(data.data()), data.size()));
  }

 private:
  std::shared_ptr<detail::PeerMonitor> peers_;
};

struct FastDomain {
  // Declared first, destroyed last: after the participant (the destructor's
  // body) that calls it.
  std::unique_ptr<FastPeerListener> listener;
  dds::DomainParticipant* participant = nullptr;
  dds::Publisher* publisher = nullptr;
  dds::Subscriber* subscriber = nullptr;
  std::mutex topics_mutex;
  std::map<std::string, dds::Topic*> topics;

  ~FastDomain() {
    if (participant == nullptr) return;
    (void)participant->delete_contained_entities();
    (void)dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  }

  template <class T>
  Result<dds::Topic*> topic(const std::string& name) {
    using PubSub = typename FastTypes<T>::PubSub;
    std::lock_guard lock(topics_mutex);
    if (auto it = topics.find(name); it != topics.end()) {
      if (it->second->get_type_name() != PubSub().getName()) {
        return invalid_argument("topic '" + name + "' already carries " +
                                it->second->get_type_name());
      }
      return it->second;
    }
    dds::TypeSupport type(new PubSub());
    if (Status s =
            from_fastdds(type.register_type(participant), "register type " + type.get_type_name());
        !s) {
      return s;
    }
    dds::Topic* t = participant->create_topic(name, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    if (Status s = created(t, "create topic '" + name + "'"); !s) return s;
    topics.emplace(name, t);
    return t;
  }
};

template <Message T>
class FastWriterPort final : public detail::WriterPort {
 public:
  FastWriterPort(std::shared_ptr<FastDomain> domain, dds::DataWriter* writer, std::string topic)
      : domain_(std::move(domain)), writer_(writer), topic_(std::move(topic)) {}
  ~FastWriterPort() override { (void)domain_->publisher->delete_datawriter(writer_); }

  Status write(MessageRef message) override {
    // The IDL sample is kept between writes so its sequences keep their
    // capacity; the mutex makes concurrent writers safe.
    std::lock_guard lock(mutex_);
    fastdds::to_idl(*std::get<const T*>(message), sample_);
    const ReturnCode_t rc = writer_->write(&sample_, rtps_legacy::c_InstanceHandle_Unknown);
    if (rc == ReturnCode_t::RETCODE_OK) return Status::ok();
    return from_fastdds(rc, "write on '" + topic_ + "'");
  }

  int matched_readers() const override {
    dds::PublicationMatchedStatus status;
    if (!from_fastdds(writer_->get_publication_matched_status(status), "matched status")) return 0;
    return status.current_count;
  }

 private:
  std::shared_ptr<FastDomain> domain_;
  dds::DataWriter* writer_;
  std::string topic_;
  std::mutex mutex_;
  typename FastTypes<T>::Idl sample_;
};

template <Message T>
class FastReaderPort final : public detail::ReaderPort, public dds::DataReaderListener {
 public:
  FastReaderPort(std::shared_ptr<FastDomain> domain, detail::SampleSink* sink)
      : domain_(std::move(domain)), sink_(sink) {}

  ~FastReaderPort() override {
    {
      // Waits for a running callback; later ones see closing_ and return.
      std::unique_lock lock(callback_mutex_);
      closing_ = true;
    }
    if (reader_ != nullptr) {
      (void)reader_->set_listener(nullptr);
      (void)domain_->subscriber->delete_datareader(reader_);
    }
  }

  void attach(dds::DataReader* reader) { reader_ = reader; }

  void on_data_available(dds::DataReader* reader) override {
    std::shared_lock lock(callback_mutex_);
    if (closing_) return;
    std::lock_guard take_lock(take_mutex_);
    dds::SampleInfo info;
    while (reader->take_next_sample(&sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      auto converted = fastdds::from_idl(sample_);
      if (converted) {
        sink_->on_sample(AnyMessage(std::move(converted).value()));
      } else {
        sink_->on_sample(converted.status());
      }
    }
  }

  void on_requested_deadline_missed(dds::DataReader*,
                                    const dds::RequestedDeadlineMissedStatus& s) override {
    std::shared_lock lock(callback_mutex_);
    if (!closing_) sink_->on_deadline_missed(s.total_count);
  }

  int matched_writers() const override {
    dds::SubscriptionMatchedStatus status;
    if (!from_fastdds(reader_->get_subscription_matched_status(status), "matched status")) return 0;
    return status.current_count;
  }

 private:
  std::shared_ptr<FastDomain> domain_;
  detail::SampleSink* sink_;
  dds::DataReader* reader_ = nullptr;
  std::shared_mutex callback_mutex_;
  bool closing_ = false;
  std::mutex take_mutex_;
  typename FastTypes<T>::Idl sample_;  // reused: keeps sequence capacity
};

class FastDdsParticipant final : public Participant {
 public:
  FastDdsParticipant(const ParticipantOptions& options, std::shared_ptr<FastDomain> domain)
      : Participant(options), domain_(std::move(domain)) {}
  using Participant::peer_monitor;
  Backend backend() const override { return Backend::kFastDds; }

 protected:
  Result<std::unique_ptr<detail::WriterPort>> open_writer(std::size_t type_index,
                                                          const std::string& topic,
                                                          const QosSettings& qos) override {
    return visit_message_type(type_index, [&]<class T>() { return make_writer<T>(topic, qos); });
  }

  Result<std::unique_ptr<detail::ReaderPort>> open_reader(std::size_t type_index,
                                                          const std::string& topic,
                                                          const QosSettings& qos,
                                                          detail::SampleSink* sink) override {
    return visit_message_type(type_index,
                              [&]<class T>() { return make_reader<T>(topic, qos, sink); });
  }

 private:
  template <Message T>
  Result<std::unique_ptr<detail::WriterPort>> make_writer(const std::string& topic,
                                                          const QosSettings& q) {
    auto t = domain_->topic<T>(topic);
    if (!t) return t.status();
    dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
    fastdds::apply_qos(q, qos);
    qos.publish_mode().kind = dds::SYNCHRONOUS_PUBLISH_MODE;
    // A Cyclone reader that missed the first heartbeat waits for the next
    // one before it asks for data; Fast DDS's default period is 3 s.
    qos.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
    dds::DataWriter* writer = domain_->publisher->create_datawriter(*t, qos);
    if (Status s = created(writer, "create writer on '" + topic + "'"); !s) {
      return s;
    }
    return std::unique_ptr<detail::WriterPort>(new FastWriterPort<T>(domain_, writer, topic));
  }

  template <Message T>
  Result<std::unique_ptr<detail::ReaderPort>> make_reader(const std::string& topic,
                                                          const QosSettings& q,
                                                          detail::SampleSink* sink) {
    auto t = domain_->topic<T>(topic);
    if (!t) return t.status();
    dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
    fastdds::apply_qos(q, qos);
    auto port = std::make_unique<FastReaderPort<T>>(domain_, sink);
    dds::DataReader* reader =
        domain_->subscriber->create_datareader(*t, qos, port.get(), dds::StatusMask::all());
    if (Status s = created(reader, "create reader on '" + topic + "'"); !s) {
      return s;
    }
    port->attach(reader);
    return std::unique_ptr<detail::ReaderPort>(std::move(port));
  }

  std::shared_ptr<FastDomain> domain_;
};

}  // namespace

namespace fastdds {
namespace {
template <class Qos>
void apply_endpoint_qos(const QosSettings& q, Qos& qos) {
  qos.reliability().kind = q.reliability == Reliability::kReliable
                               ? dds::RELIABLE_RELIABILITY_QOS
                               : dds::BEST_EFFORT_RELIABILITY_QOS;
  qos.durability().kind = q.durability == Durability::kTransientLocal
                              ? dds::TRANSIENT_LOCAL_DURABILITY_QOS
                              : dds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = q.depth;
  // Payloads sized to each sample and reused, not preallocated at the
  // type's bound: with the default policy every write until the history was
  // full took a fresh bound-sized buffer and zero-filled it (a batch's
  // round trip 509 µs with the measurement log's 4096-deep history, 103 µs
  // with 64; docs/performance.md).
  qos.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_REUSABLE_MEMORY_MODE;
  qos.resource_limits().max_instances = q.max_instances;
  qos.resource_limits().max_samples_per_instance = q.depth;
  qos.resource_limits().max_samples = q.depth * q.max_instances;
  if (q.deadline) qos.deadline().period = to_duration(*q.deadline);
  if (q.liveliness_lease) {
    qos.liveliness().kind = dds::AUTOMATIC_LIVELINESS_QOS;
    qos.liveliness().lease_duration = to_duration(*q.liveliness_lease);
    qos.liveliness().announcement_period = to_duration(*q.liveliness_lease / 3);
  }
}

Result<rtps_legacy::Locator_t> ipv4_locator(const std::string& address, std::uint32_t port) {
  rtps_legacy::Locator_t locator;
  locator.kind = LOCATOR_KIND_UDPv4;
  if (!eprosima::fastrtps::rtps::IPLocator::setIPv4(locator, address)) {
    return invalid_argument("'" + address + "' is not an IPv4 address");
  }
  locator.port = port;
  return locator;
}
}  // namespace

void apply_qos(const QosSettings& q, dds::DataWriterQos& qos) { apply_endpoint_qos(q, qos); }
void apply_qos(const QosSettings& q, dds::DataReaderQos& qos) { apply_endpoint_qos(q, qos); }

// Localhost or unicast-peer scope: only the named interface, no multicast,
// discovery by unicast to the peers (participant ids 0..31 on each).
Result<dds::DomainParticipantQos> participant_qos(const ParticipantOptions& o) {
  dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
  qos.name(o.name);
  const bool localhost = o.network.scope == NetworkOptions::Scope::kLocalhost;
  const std::string interface = localhost ? "127.0.0.1" : o.network.interface_address;
  const std::vector<std::string> peers =
      localhost ? std::vector<std::string>{"127.0.0.1"} : o.network.peers;

  auto& transport = qos.transport();
  transport.use_builtin_transports = false;
  auto udp = std::make_shared<rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList = {interface};
  // Participant slots probed on each initial peer (as Cyclone's
  // MaxAutoParticipantIndex in cyclone_participant.cpp).
  udp->maxInitialPeersRange = participant_slots(o.network);
  if (!localhost) udp->maxMessageSize = o.network.max_message_bytes;
  if (localhost) {
    // Shared memory between processes of this host. Not in the peer scope,
    // where every byte is to cross the named interface.
    transport.user_transports.push_back(std::make_shared<rtps::SharedMemTransportDescriptor>());
  }
  transport.user_transports.push_back(udp);

  auto& builtin = qos.wire_protocol().builtin;
  builtin.avoid_builtin_multicast = true;
  builtin.metatrafficMulticastLocatorList.clear();
  // Discovery listens on the lowest participant slot's port that is free on
  // this host (Fast DDS moves a busy port up by one slot), not on the port
  // of the participant's id: the id grows with every participant a process
  // ever created, and peers only probe the ports of the first
  // participant_slots(), so a process that had created 32 participants
  // (a runner starting team after team) made ones nobody discovered.
  auto meta = ipv4_locator(interface, qos.wire_protocol().port.getUnicastPort(o.domain_id, 0));
  if (!meta) return meta.status();
  builtin.metatrafficUnicastLocatorList.push_back(*meta);
  for (const std::string& peer : peers) {
    auto loc = ipv4_locator(peer, 0);
    if (!loc) return loc.status();
    builtin.initialPeersList.push_back(*loc);
  }
  // Data likewise on the lowest free slot's port (within the ports
  // docs/deploy.md opens), not on the one of the growing id.
  const auto& ports = qos.wire_protocol().port;
  auto data = ipv4_locator(interface, ports.portBase + ports.domainIDGain * o.domain_id +
                                          ports.offsetd3);
  if (!data) return data.status();
  qos.wire_protocol().default_unicast_locator_list.push_back(*data);
  return qos;
}

// Set once per process, before the first participant: in-process samples
// go through the transports instead of being delivered synchronously from
// write(), so a callback may publish to a reader of the same process
// without deadlocking.
void configure_library_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    eprosima::fastrtps::LibrarySettingsAttributes settings;
    settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
  });
}

}  // namespace fastdds

Result<std::unique_ptr<Participant>> make_fastdds_participant(const ParticipantOptions& options) {
  fastdds::configure_library_once();
  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos;
  if (options.network.scope == NetworkOptions::Scope::kVendorProfile) {
    if (Status s = from_fastdds(factory->load_XML_profiles_file(options.network.vendor_profile),
                                "load XML profiles '" + options.network.vendor_profile + "'");
        !s) {
      return s;
    }
    if (Status s =
            from_fastdds(factory->get_participant_qos_from_profile("cobsp", qos),
                         "participant profile 'cobsp' in '" + options.network.vendor_profile + "'");
        !s) {
      return s;
    }
    qos.name(options.name);
  } else {
    auto built = fastdds::participant_qos(options);
    if (!built) return built.status();
    qos = std::move(built).value();
  }
  const std::string user_data = detail::PeerMonitor::user_data(options.wire_version);
  qos.user_data().data_vec(std::vector<eprosima::fastrtps::rtps::octet>(user_data.begin(),
                                                                        user_data.end()));
  auto domain = std::make_shared<FastDomain>();
  // The participant object first (it owns the PeerMonitor), the DDS
  // participant after, so that no discovery is missed.
  std::unique_ptr<FastDdsParticipant> out(new FastDdsParticipant(options, domain));
  domain->listener = std::make_unique<FastPeerListener>(out->peer_monitor());
  domain->participant =
      factory->create_participant(static_cast<dds::DomainId_t>(options.domain_id), qos,
                                  domain->listener.get(), dds::StatusMask::none());
  if (Status s = created(domain->participant,
                         "create participant on domain " + std::to_string(options.domain_id));
      !s) {
    return s;
  }
  domain->publisher = domain->participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  if (Status s = created(domain->publisher, "create publisher"); !s) return s;
  domain->subscriber = domain->participant->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (Status s = created(domain->subscriber, "create subscriber"); !s) return s;
  return std::unique_ptr<Participant>(std::move(out));
}

}  // namespace cobsp::transport
