// Middleware-neutral publish/subscribe over the domain message types.
//
//   auto p = Participant::create({.backend = Backend::kCycloneDds});
//   auto pub = p.value()->create_publisher<msg::Belief>("cobsp/belief",
//                                                      QosProfile::kBeliefState);
//   Status s = pub->write(belief);
//
// The backend (Fast DDS or Cyclone DDS) is chosen at run time; both speak the
// same IDL types on the wire and interoperate. Every sample is validated
// before it is written and after it is received: a malformed sample is
// refused with a message and counted, and the subscriber keeps receiving.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/status.hpp"
#include "msg/validate.hpp"
#include "transport/message_set.hpp"
#include "transport/qos.hpp"

namespace cobsp::transport {

enum class Backend : std::uint8_t { kFastDds, kCycloneDds };
std::string_view to_string(Backend backend);
// "fastdds" or "cyclonedds".
Result<Backend> parse_backend(std::string_view name);

// Where DDS traffic may go. The default keeps everything on this host.
struct NetworkOptions {
  enum class Scope : std::uint8_t {
    kLocalhost,      // loopback (and Fast DDS shared memory) only
    kUnicastPeers,   // one interface, discovery by unicast to listed peers
    kVendorProfile,  // a vendor XML file from deploy/dds (explicit cross-host)
  };
  Scope scope = Scope::kLocalhost;
  std::string interface_address;   // kUnicastPeers: IPv4 of the interface
  std::vector<std::string> peers;  // kUnicastPeers: IPv4 of peer hosts
  std::string vendor_profile;      // kVendorProfile: path to the XML file
  // kUnicastPeers: the largest RTPS datagram (bytes). Below a 1500-byte
  // Ethernet MTU, so that a datagram is one IP packet and a lost packet
  // costs one fragment of a sample (resent alone), not the whole datagram
  // (a 64 KB datagram is ~45 IP fragments: at 20% loss almost none arrive).
  std::uint32_t max_message_bytes = 1400;
  // kUnicastPeers: participant slots probed on every peer host, i.e. at most
  // this many cobsp participants per host are discovered. Each participant
  // announces itself to every slot's port of every host, periodically and
  // for as long as it lives (most slots empty), so this multiplies the
  // steady-state discovery traffic: 32 slots made discovery 30% of a live
  // 2-robot team's data in steady state, 8 (a host runs a robot's
  // estimator, the planner, the sensors and a monitor or two) 9%
  // (docs/performance.md, "Bytes on the wire"). Localhost: 32.
  std::uint32_t participants_per_host = 8;
  Status validate() const;
};

// Participant slots on this host in the localhost scope (tests and
// benchmarks run dozens of participants; loopback traffic costs no link).
inline constexpr std::uint32_t kLocalhostParticipantSlots = 32;
// Participant slots probed per peer host in the scope of these options.
inline std::uint32_t participant_slots(const NetworkOptions& n) {
  return n.scope == NetworkOptions::Scope::kLocalhost ? kLocalhostParticipantSlots
                                                      : n.participants_per_host;
}

// The unicast-peer scope from the team's host list (every host, this one
// included, as the same list on every host): the interface is the one
// address of the list that belongs to this host. An error names the list
// when none or more than one does.
Result<NetworkOptions> unicast_peers_scope(const std::vector<std::string>& team_hosts);
// "A,B,C" -> {"A","B","C"}; empty entries are an error.
Result<std::vector<std::string>> parse_address_list(std::string_view list);

// The version of the message set on the wire (docs/qos.md, "Wire
// versions"): raised with every change to an IDL type.
inline constexpr std::uint32_t kWireVersion = 3;

struct ParticipantOptions {
  Backend backend = Backend::kFastDds;
  std::uint32_t domain_id = 0;  // DDS domain, 0..232 (RTPS port mapping)
  std::string name = "cobsp";
  NetworkOptions network;
  // Announced to every peer in the participant's USER_DATA ("cobsp-wire=N")
  // and part of every topic's name on the wire ("<topic>/wN"): participants
  // of two versions never exchange a sample (a @final type cannot be read
  // as another), and each names the other in peer_error(). Only tests set
  // another than kWireVersion, to play an old peer.
  std::uint32_t wire_version = kWireVersion;
  Status validate() const;
};

// A topic's name on the wire: "<topic>/w<wire version>" (for tools and
// tests that speak a vendor's API directly).
inline std::string wire_topic_name(const std::string& topic,
                                   std::uint32_t wire_version = kWireVersion) {
  return topic + "/w" + std::to_string(wire_version);
}

struct PeerStats {
  std::uint64_t discovered = 0;  // other cobsp participants seen
  std::uint64_t refused = 0;     // of those, speaking another wire version
  std::string last_error;        // naming the last one refused
  struct Peer {
    std::string name;
    std::uint32_t wire_version = 0;  // 0: unreadable
  };
  std::vector<Peer> peers;  // every one discovered, in order (ever: leaving is not tracked)
};

// What a subscriber does with a sample whose seq is not after its key's
// last one: refuse it as a replay (the default), or deliver it to a
// receiver that refuses duplicates itself by (key, seq): the team's
// replicas, to which repairs and restarted writers' journals come out of
// order.
enum class Replays : std::uint8_t { kRefuse, kDeliver };

struct SubscriberStats {
  std::uint64_t received = 0;            // samples the middleware handed over
  std::uint64_t delivered = 0;           // passed every check
  std::uint64_t rejected_malformed = 0;  // conversion or validation failed
  std::uint64_t rejected_replay = 0;     // seq not after the key's last one
  std::uint64_t dropped_queue_full = 0;  // take() not called often enough
  std::uint64_t deadline_missed = 0;     // QoS deadline missed (wall clock)
  std::string last_error;                // message of the last rejection
};

namespace detail {

// What the backends report discovered participants to (from their
// discovery threads); counts the cobsp ones and refuses other versions.
class PeerMonitor {
 public:
  PeerMonitor(std::string name, std::uint32_t wire_version)
      : name_(std::move(name)), wire_version_(wire_version) {}
  // USER_DATA of a participant of this wire version.
  static std::string user_data(std::uint32_t wire_version);
  // A remote participant (`id`: its GUID, any stable text) and its
  // USER_DATA; participants without cobsp's are not counted.
  void on_discovered(const std::string& id, const std::string& remote_name,
                     std::string_view user_data);
  PeerStats stats() const;

 private:
  const std::string name_;
  const std::uint32_t wire_version_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, std::uint32_t> seen_;  // id -> its version
  PeerStats stats_;
};

class WriterPort {
 public:
  virtual ~WriterPort() = default;
  virtual Status write(MessageRef message) = 0;
  virtual int matched_readers() const = 0;
};

class ReaderPort {
 public:
  virtual ~ReaderPort() = default;
  virtual int matched_writers() const = 0;
};

// What a backend hands every received sample to: the converted message or
// the reason it could not be converted.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void on_sample(Result<AnyMessage> sample) = 0;
  virtual void on_deadline_missed(std::uint64_t total_count) = 0;
};

// Validation, replay refusal, counters, and delivery (callback or queue):
// the part of a subscriber that is the same for every backend and type.
class ReaderCore final : public SampleSink {
 public:
  using Callback = std::function<void(const AnyMessage&)>;
  ReaderCore(std::size_t type_index, std::string topic, Callback callback,
             Replays replays = Replays::kRefuse);

  void on_sample(Result<AnyMessage> sample) override;
  void on_deadline_missed(std::uint64_t total_count) override;

  std::vector<AnyMessage> take();
  bool wait_for_queued(std::size_t count, std::chrono::milliseconds timeout);
  SubscriberStats stats() const;

  static constexpr std::size_t kMaxQueued = 1 << 16;

 private:
  void reject(std::uint64_t SubscriberStats::*counter, const Status& why);

  const std::size_t type_index_;
  const std::string topic_;
  const Callback callback_;
  const Replays replays_;
  mutable std::mutex mutex_;
  std::condition_variable queued_cv_;
  std::mutex callback_mutex_;  // callbacks of one subscriber never overlap
  std::deque<AnyMessage> queue_;
  std::unordered_map<std::uint32_t, std::uint64_t> last_seq_;
  SubscriberStats stats_;
};

bool wait_until(const std::function<bool()>& condition, std::chrono::milliseconds timeout);

}  // namespace detail

template <Message T>
class Publisher {
 public:
  // Validates, converts and writes. An invalid message is not sent.
  Status write(const T& message) {
    if (Status s = msg::validate(message); !s) {
      return s.with_context("not published on '" + topic_ + "'");
    }
    return port_->write(MessageRef(&message));
  }
  int matched_subscribers() const { return port_->matched_readers(); }
  bool wait_for_subscribers(int count, std::chrono::milliseconds timeout) const {
    return detail::wait_until([&] { return port_->matched_readers() >= count; }, timeout);
  }
  const std::string& topic() const { return topic_; }

 private:
  friend class Participant;
  Publisher(std::string topic, std::unique_ptr<detail::WriterPort> port)
      : topic_(std::move(topic)), port_(std::move(port)) {}
  std::string topic_;
  std::unique_ptr<detail::WriterPort> port_;
};

template <Message T>
class Subscriber {
 public:
  // Called on a middleware thread, never concurrently for one subscriber.
  // It may publish, but should not block for long.
  using Callback = std::function<void(const T&)>;

  // Samples received since the last take (subscribers without a callback).
  std::vector<T> take() {
    std::vector<T> out;
    for (AnyMessage& m : core_->take()) out.push_back(std::get<T>(std::move(m)));
    return out;
  }
  // Waits until at least `count` samples are queued for take().
  bool wait_for_samples(std::size_t count, std::chrono::milliseconds timeout) {
    return core_->wait_for_queued(count, timeout);
  }
  SubscriberStats stats() const { return core_->stats(); }
  int matched_publishers() const { return port_->matched_writers(); }
  bool wait_for_publishers(int count, std::chrono::milliseconds timeout) const {
    return detail::wait_until([&] { return port_->matched_writers() >= count; }, timeout);
  }

 private:
  friend class Participant;
  Subscriber(std::unique_ptr<detail::ReaderCore> core) : core_(std::move(core)) {}
  // Declared in this order so the port (and its callbacks) goes first.
  std::unique_ptr<detail::ReaderCore> core_;
  std::unique_ptr<detail::ReaderPort> port_;
};

class Participant {
 public:
  static Result<std::unique_ptr<Participant>> create(const ParticipantOptions& options);
  virtual ~Participant() = default;
  virtual Backend backend() const = 0;

  // The cobsp participants discovered, and those refused for speaking
  // another wire version.
  PeerStats peer_stats() const { return peers_->stats(); }
  // Ok, or an error naming a peer of another wire version: a team with it
  // cannot run (the two exchange nothing).
  Status peer_error() const;

  template <Message T>
  Result<Publisher<T>> create_publisher(const std::string& topic, QosProfile profile) {
    auto port = open_writer(kMessageIndex<T>, wire_topic(topic), qos_settings(profile));
    if (!port) return port.status();
    return Publisher<T>(topic, std::move(port).value());
  }

  template <Message T>
  Result<Subscriber<T>> create_subscriber(const std::string& topic, QosProfile profile,
                                          typename Subscriber<T>::Callback callback = {}) {
    return create_subscriber<T>(topic, profile, Replays::kRefuse, std::move(callback));
  }
  template <Message T>
  Result<Subscriber<T>> create_subscriber(const std::string& topic, QosProfile profile,
                                          Replays replays,
                                          typename Subscriber<T>::Callback callback = {}) {
    detail::ReaderCore::Callback erased;
    if (callback) {
      erased = [cb = std::move(callback)](const AnyMessage& m) { cb(std::get<T>(m)); };
    }
    auto core = std::make_unique<detail::ReaderCore>(kMessageIndex<T>, topic, std::move(erased),
                                                     replays);
    auto port = open_reader(kMessageIndex<T>, wire_topic(topic), qos_settings(profile), core.get());
    if (!port) return port.status();
    Subscriber<T> sub(std::move(core));
    sub.port_ = std::move(port).value();
    return sub;
  }

 protected:
  explicit Participant(const ParticipantOptions& options)
      : wire_version_(options.wire_version),
        peers_(std::make_shared<detail::PeerMonitor>(options.name, options.wire_version)) {}
  // For the backend's discovery listener (which may outlive a call).
  const std::shared_ptr<detail::PeerMonitor>& peer_monitor() const { return peers_; }

  virtual Result<std::unique_ptr<detail::WriterPort>> open_writer(std::size_t type_index,
                                                                  const std::string& topic,
                                                                  const QosSettings& qos) = 0;
  virtual Result<std::unique_ptr<detail::ReaderPort>> open_reader(std::size_t type_index,
                                                                  const std::string& topic,
                                                                  const QosSettings& qos,
                                                                  detail::SampleSink* sink) = 0;

 private:
  std::string wire_topic(const std::string& topic) const {
    return wire_topic_name(topic, wire_version_);
  }
  std::uint32_t wire_version_;
  std::shared_ptr<detail::PeerMonitor> peers_;
};

}  // namespace cobsp::transport
