// Cyclone DDS (C API) backend. Vendor return codes become our Status in
// exactly one function, from_cyclone().
#include <dds/dds.h>

#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>

#include "transport/backends.hpp"
#include "transport/cyclone/cyclone_config.hpp"
#include "transport/cyclone/cyclone_convert.hpp"

namespace cobsp::transport {
namespace {

Status from_cyclone(dds_return_t rc, const std::string& what) {
  if (rc >= 0) return Status::ok();  // entity handles are positive
  const std::string where = "Cyclone DDS: " + what + ": " + dds_strretcode(rc);
  switch (rc) {
    case DDS_RETCODE_TIMEOUT:
      return {StatusCode::kTimeout, where};
    case DDS_RETCODE_BAD_PARAMETER:
    case DDS_RETCODE_INCONSISTENT_POLICY:
      return invalid_argument(where);
    default:
      return {StatusCode::kUnavailable, where};
  }
}

template <class T>
struct CycloneTypes;
template <>
struct CycloneTypes<msg::Belief> {
  using Idl = cobsp_idl_Belief;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_Belief_desc; }
};
template <>
struct CycloneTypes<msg::MeasurementBatch> {
  using Idl = cobsp_idl_MeasurementBatch;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_MeasurementBatch_desc; }
};
template <>
struct CycloneTypes<msg::Plan> {
  using Idl = cobsp_idl_Plan;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_Plan_desc; }
};
template <>
struct CycloneTypes<msg::TeamMember> {
  using Idl = cobsp_idl_TeamMember;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_TeamMember_desc; }
};
template <>
struct CycloneTypes<msg::KnownRegion> {
  using Idl = cobsp_idl_KnownRegion;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_KnownRegion_desc; }
};
template <>
struct CycloneTypes<msg::ImuSamples> {
  using Idl = cobsp_idl_ImuSamples;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_ImuSamples_desc; }
};
template <>
struct CycloneTypes<msg::CameraFrame> {
  using Idl = cobsp_idl_CameraFrame;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_CameraFrame_desc; }
};
template <>
struct CycloneTypes<msg::SensorFrame> {
  using Idl = cobsp_idl_SensorFrame;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_SensorFrame_desc; }
};
template <>
struct CycloneTypes<msg::TeamDecision> {
  using Idl = cobsp_idl_TeamDecision;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_TeamDecision_desc; }
};
template <>
struct CycloneTypes<msg::GroundTruth> {
  using Idl = cobsp_idl_GroundTruth;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_GroundTruth_desc; }
};
template <>
struct CycloneTypes<msg::RepairRequest> {
  using Idl = cobsp_idl_RepairRequest;
  static const dds_topic_descriptor_t* desc() { return &cobsp_idl_RepairRequest_desc; }
};

// One Cyclone domain per (process, domain id), shared by its participants.
// Created explicitly with our configuration; deleted with its last user.
class DomainRegistry {
 public:
  static DomainRegistry& instance() {
    static DomainRegistry registry;
    return registry;
  }

  Status acquire(std::uint32_t domain_id, const std::string& config) {
    std::lock_guard lock(mutex_);
    auto it = domains_.find(domain_id);
    if (it != domains_.end()) {
      if (it->second.config != config) {
        return invalid_argument("Cyclone DDS domain " + std::to_string(domain_id) +
                                " is already in use in this process with a different network "
                                "configuration");
      }
      ++it->second.users;
      return Status::ok();
    }
    const dds_entity_t handle = dds_create_domain(domain_id, config.c_str());
    if (Status s = from_cyclone(handle, "create domain " + std::to_string(domain_id)); !s) {
      return s;
    }
    domains_.emplace(domain_id, Entry{handle, config, 1});
    return Status::ok();
  }

  void release(std::uint32_t domain_id) {
    std::lock_guard lock(mutex_);
    auto it = domains_.find(domain_id);
    if (it == domains_.end()) return;
    if (--it->second.users == 0) {
      (void)dds_delete(it->second.handle);
      domains_.erase(it);
    }
  }

 private:
  struct Entry {
    dds_entity_t handle;
    std::string config;
    int users;
  };
  std::mutex mutex_;
  std::map<std::uint32_t, Entry> domains_;
};

// Owns the participant; ports keep it alive through shared_ptr.
struct CycloneDomain {
  std::uint32_t domain_id = 0;
  dds_entity_t participant = 0;
  // For the DCPSParticipant reader's listener (deleted with the
  // participant, before these members go).
  std::shared_ptr<detail::PeerMonitor> peers;
  dds_guid_t own_guid{};
  ~CycloneDomain() {
    if (participant > 0) (void)dds_delete(participant);
    DomainRegistry::instance().release(domain_id);
  }
};

template <Message T>
class CycloneWriterPort final : public detail::WriterPort {
 public:
  CycloneWriterPort(std::shared_ptr<CycloneDomain> domain, dds_entity_t writer, std::string topic)
      : domain_(std::move(domain)), writer_(writer), topic_(std::move(topic)) {}
  ~CycloneWriterPort() override { (void)dds_delete(writer_); }

  Status write(MessageRef message) override {
    typename CycloneTypes<T>::Idl sample{};
    cyclone::Scratch scratch;
    cyclone::to_idl(*std::get<const T*>(message), sample, scratch);
    const dds_return_t rc = dds_write(writer_, &sample);
    if (rc >= 0) return Status::ok();
    return from_cyclone(rc, "write on '" + topic_ + "'");
  }

  int matched_readers() const override {
    dds_publication_matched_status_t status{};
    if (!from_cyclone(dds_get_publication_matched_status(writer_, &status), "matched status"))
      return 0;
    return static_cast<int>(status.current_count);
  }

 private:
  std::shared_ptr<CycloneDomain> domain_;
  dds_entity_t writer_;
  std::string topic_;
};

template <Message T>
class CycloneReaderPort final : public detail::ReaderPort {
 public:
  CycloneReaderPort(std::shared_ptr<CycloneDomain> domain, detail::SampleSink* sink)
      : domain_(std::move(domain)), sink_(sink) {}
  // dds_delete waits for a listener callback that is running.
  ~CycloneReaderPort() override {
    if (reader_ > 0) (void)dds_delete(reader_);
  }

  Status open(dds_entity_t topic, const QosSettings& q, const std::string& name) {
    dds_listener_t* listener = dds_create_listener(this);
    dds_lset_data_available(listener, &CycloneReaderPort::on_data_available);
    dds_lset_requested_deadline_missed(listener, &CycloneReaderPort::on_deadline_missed);
    cyclone::QosPtr qos = cyclone::endpoint_qos(q, /*writer=*/false);
    reader_ = dds_create_reader(domain_->participant, topic, qos.get(), listener);
    dds_delete_listener(listener);
    return from_cyclone(reader_, "create reader on '" + name + "'");
  }

  int matched_writers() const override {
    dds_subscription_matched_status_t status{};
    if (!from_cyclone(dds_get_subscription_matched_status(reader_, &status), "matched status"))
      return 0;
    return static_cast<int>(status.current_count);
  }

 private:
  static void on_data_available(dds_entity_t reader, void* arg) {
    auto* self = static_cast<CycloneReaderPort*>(arg);
    constexpr int kBatch = 16;
    void* samples[kBatch] = {nullptr};  // null: Cyclone lends the samples
    dds_sample_info_t infos[kBatch];
    for (;;) {
      const dds_return_t n = dds_take(reader, samples, infos, kBatch, kBatch);
      if (n <= 0) break;
      for (dds_return_t i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        auto converted =
            cyclone::from_idl(*static_cast<const typename CycloneTypes<T>::Idl*>(samples[i]));
        if (converted) {
          self->sink_->on_sample(AnyMessage(std::move(converted).value()));
        } else {
          self->sink_->on_sample(converted.status());
        }
      }
      (void)dds_return_loan(reader, samples, n);
    }
  }

  static void on_deadline_missed(dds_entity_t, dds_requested_deadline_missed_status_t status,
                                 void* arg) {
    static_cast<CycloneReaderPort*>(arg)->sink_->on_deadline_missed(status.total_count);
  }

  std::shared_ptr<CycloneDomain> domain_;
  detail::SampleSink* sink_;
  dds_entity_t reader_ = 0;
};

// Every participant the DCPSParticipant built-in topic announces (this
// one aside) goes to the PeerMonitor.
void on_participants(dds_entity_t reader, void* arg) {
  auto* domain = static_cast<CycloneDomain*>(arg);
  constexpr int kBatch = 16;
  for (;;) {
    void* samples[kBatch] = {nullptr};
    dds_sample_info_t infos[kBatch];
    const int n = dds_take(reader, samples, infos, kBatch, kBatch);
    if (n <= 0) return;
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* p = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
      if (std::memcmp(&p->key, &domain->own_guid, sizeof p->key) == 0) continue;
      std::string id, name = "(unnamed)";
      char hex[3];
      for (unsigned char byte : p->key.v) {
        std::snprintf(hex, sizeof hex, "%02x", byte);
        id += hex;
      }
      char* entity_name = nullptr;
      if (dds_qget_entity_name(p->qos, &entity_name) && entity_name) {
        name = entity_name;
        dds_free(entity_name);
      }
      void* data = nullptr;
      size_t size = 0;
      std::string user_data;
      if (dds_qget_userdata(p->qos, &data, &size) && data) {
        user_data.assign(static_cast<const char*>(data), size);
        dds_free(data);
      }
      domain->peers->on_discovered(id, name, user_data);
    }
    (void)dds_return_loan(reader, samples, n);
    if (n < kBatch) return;
  }
}

class CycloneParticipant final : public Participant {
 public:
  CycloneParticipant(const ParticipantOptions& options, std::shared_ptr<CycloneDomain> domain)
      : Participant(options), domain_(std::move(domain)) {}
  using Participant::peer_monitor;
  Backend backend() const override { return Backend::kCycloneDds; }

 protected:
  Result<std::unique_ptr<detail::WriterPort>> open_writer(std::size_t type_index,
                                                          const std::string& topic,
                                                          const QosSettings& q) override {
    return visit_message_type(
        type_index, [&]<class T>() -> Result<std::unique_ptr<detail::WriterPort>> {
          auto t = topic_for<T>(topic);
          if (!t) return t.status();
          cyclone::QosPtr qos = cyclone::endpoint_qos(q, /*writer=*/true);
          const dds_entity_t writer =
              dds_create_writer(domain_->participant, *t, qos.get(), nullptr);
          if (Status s = from_cyclone(writer, "create writer on '" + topic + "'"); !s) {
            return s;
          }
          return std::unique_ptr<detail::WriterPort>(
              new CycloneWriterPort<T>(domain_, writer, topic));
        });
  }

  Result<std::unique_ptr<detail::ReaderPort>> open_reader(std::size_t type_index,
                                                          const std::string& topic,
                                                          const QosSettings& q,
                                                          detail::SampleSink* sink) override {
    return visit_message_type(type_index,
                              [&]<class T>() -> Result<std::unique_ptr<detail::ReaderPort>> {
                                auto t = topic_for<T>(topic);
                                if (!t) return t.status();
                                auto port = std::make_unique<CycloneReaderPort<T>>(domain_, sink);
                                if (Status s = port->open(*t, q, topic); !s) return s;
                                return std::unique_ptr<detail::ReaderPort>(std::move(port));
                              });
  }

 private:
  template <Message T>
  Result<dds_entity_t> topic_for(const std::string& name) {
    const dds_entity_t topic = dds_create_topic(domain_->participant, CycloneTypes<T>::desc(),
                                                name.c_str(), nullptr, nullptr);
    if (Status s = from_cyclone(topic, "create topic '" + name + "'"); !s) {
      return s;
    }
    return topic;
  }

  std::shared_ptr<CycloneDomain> domain_;
};

Result<std::string> read_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) return invalid_argument("cannot read '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

namespace cyclone {

QosPtr endpoint_qos(const QosSettings& q, bool writer) {
  QosPtr qos(dds_create_qos());
  dds_qset_reliability(qos.get(),
                       q.reliability == Reliability::kReliable ? DDS_RELIABILITY_RELIABLE
                                                               : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(100));
  dds_qset_durability(qos.get(), q.durability == Durability::kTransientLocal
                                     ? DDS_DURABILITY_TRANSIENT_LOCAL
                                     : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, q.depth);
  if (writer && q.durability == Durability::kTransientLocal) {
    // Cyclone keeps transient-local history per durability_service, not
    // per history; its default (keep-last 1) would lose all but one.
    dds_qset_durability_service(qos.get(), 0, DDS_HISTORY_KEEP_LAST, q.depth, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  }
  if (q.deadline) dds_qset_deadline(qos.get(), q.deadline->count());
  if (q.liveliness_lease) {
    dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, q.liveliness_lease->count());
  }
  // Fast DDS 2.9 understands XCDR1 only.
  const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
  dds_qset_data_representation(qos.get(), 1, &xcdr1);
  return qos;
}

// Localhost or unicast-peer scope: one interface, no multicast, discovery
// by unicast to the peers with fixed participant indices (as Fast DDS).
std::string domain_config(const ParticipantOptions& o) {
  const bool localhost = o.network.scope == NetworkOptions::Scope::kLocalhost;
  std::ostringstream xml;
  xml << "<CycloneDDS><Domain Id=\"any\"><General><Interfaces>"
      << "<NetworkInterface address=\"" << (localhost ? "127.0.0.1" : o.network.interface_address)
      << "\"/>"
      << "</Interfaces><AllowMulticast>false</AllowMulticast>";
  if (!localhost) {
    // One IP packet per datagram (see NetworkOptions::max_message_bytes);
    // the fragments of a large sample stay below it too.
    const std::uint32_t max = o.network.max_message_bytes;
    xml << "<MaxMessageSize>" << max << "B</MaxMessageSize><MaxRexmitMessageSize>" << max
        << "B</MaxRexmitMessageSize><FragmentSize>" << (max - 120) << "B</FragmentSize>";
  }
  xml << "</General>"
      << "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
      // Participant indices probed on each peer (as Fast DDS's
      // maxInitialPeersRange in fastdds_participant.cpp).
      << "<MaxAutoParticipantIndex>" << (participant_slots(o.network) - 1)
      << "</MaxAutoParticipantIndex><Peers>";
  if (localhost) {
    xml << "<Peer address=\"127.0.0.1\"/>";
  } else {
    for (const std::string& peer : o.network.peers) {
      xml << "<Peer address=\"" << peer << "\"/>";
    }
  }
  xml << "</Peers></Discovery></Domain></CycloneDDS>";
  return xml.str();
}

}  // namespace cyclone

Result<std::unique_ptr<Participant>> make_cyclone_participant(const ParticipantOptions& options) {
  std::string config;
  if (options.network.scope == NetworkOptions::Scope::kVendorProfile) {
    auto text = read_file(options.network.vendor_profile);
    if (!text) return text.status();
    config = std::move(text).value();
  } else {
    config = cyclone::domain_config(options);
  }
  if (Status s = DomainRegistry::instance().acquire(options.domain_id, config); !s) {
    return s;
  }
  auto domain = std::make_shared<CycloneDomain>();
  domain->domain_id = options.domain_id;
  std::unique_ptr<CycloneParticipant> out(new CycloneParticipant(options, domain));
  domain->peers = out->peer_monitor();
  dds_qos_t* qos = dds_create_qos();
  dds_qset_entity_name(qos, options.name.c_str());
  const std::string user_data = detail::PeerMonitor::user_data(options.wire_version);
  dds_qset_userdata(qos, user_data.data(), user_data.size());
  domain->participant = dds_create_participant(options.domain_id, qos, nullptr);
  dds_delete_qos(qos);
  if (Status s = from_cyclone(domain->participant,
                              "create participant on domain " + std::to_string(options.domain_id));
      !s) {
    return s;
  }
  if (Status s = from_cyclone(dds_get_guid(domain->participant, &domain->own_guid),
                              "participant GUID");
      !s) {
    return s;
  }
  dds_listener_t* listener = dds_create_listener(domain.get());
  dds_lset_data_available(listener, on_participants);
  const dds_entity_t peers =
      dds_create_reader(domain->participant, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, listener);
  dds_delete_listener(listener);
  if (Status s = from_cyclone(peers, "reader of DCPSParticipant"); !s) return s;
  // Participants discovered before the listener was set.
  on_participants(peers, domain.get());
  return std::unique_ptr<Participant>(std::move(out));
}

}  // namespace cobsp::transport
