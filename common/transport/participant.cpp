#include "transport/participant.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <netinet/in.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "transport/backends.hpp"

namespace cobsp::transport {

std::string_view to_string(Backend backend) {
  switch (backend) {
    case Backend::kFastDds:
      return "fastdds";
    case Backend::kCycloneDds:
      return "cyclonedds";
  }
  return "unknown";
}

Result<Backend> parse_backend(std::string_view name) {
  if (name == "fastdds") return Backend::kFastDds;
  if (name == "cyclonedds") return Backend::kCycloneDds;
  return invalid_argument("unknown DDS backend '" + std::string(name) +
                          "' (expected 'fastdds' or 'cyclonedds')");
}

namespace {
bool is_ipv4(const std::string& address) {
  in_addr parsed{};
  return inet_pton(AF_INET, address.c_str(), &parsed) == 1;
}
}  // namespace

Status NetworkOptions::validate() const {
  switch (scope) {
    case Scope::kLocalhost:
      return Status::ok();
    case Scope::kUnicastPeers:
      if (!is_ipv4(interface_address)) {
        return invalid_argument("network.interface_address '" + interface_address +
                                "' is not an IPv4 address");
      }
      if (peers.empty()) {
        return invalid_argument(
            "network.peers is empty: unicast discovery "
            "needs at least one peer address");
      }
      for (const std::string& peer : peers) {
        if (!is_ipv4(peer)) {
          return invalid_argument("network.peers entry '" + peer + "' is not an IPv4 address");
        }
      }
      // RTPS header and submessage headers need room; 64 KB is UDP's limit.
      if (max_message_bytes < 576 || max_message_bytes > 65500) {
        return invalid_argument("network.max_message_bytes " + std::to_string(max_message_bytes) +
                                " is outside 576..65500");
      }
      if (participants_per_host < 1 || participants_per_host > kLocalhostParticipantSlots) {
        return invalid_argument("network.participants_per_host " +
                                std::to_string(participants_per_host) + " is outside 1..32");
      }
      return Status::ok();
    case Scope::kVendorProfile:
      if (vendor_profile.empty()) {
        return invalid_argument("network.vendor_profile is empty");
      }
      if (std::FILE* f = std::fopen(vendor_profile.c_str(), "r")) {
        std::fclose(f);
        return Status::ok();
      }
      return invalid_argument("network.vendor_profile '" + vendor_profile + "' cannot be read");
  }
  return invalid_argument("network.scope has an unknown value");
}

Result<std::vector<std::string>> parse_address_list(std::string_view list) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    std::string item(list.substr(start, comma - start));
    if (!is_ipv4(item)) {
      return invalid_argument("address list '" + std::string(list) + "': entry '" + item +
                              "' is not an IPv4 address");
    }
    out.push_back(std::move(item));
    start = comma + 1;
  }
  return out;
}

Result<NetworkOptions> unicast_peers_scope(const std::vector<std::string>& team_hosts) {
  std::string listed;
  for (std::size_t i = 0; i < team_hosts.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (team_hosts[i] == team_hosts[j]) {
        return invalid_argument("team hosts: " + team_hosts[i] + " is listed twice");
      }
    }
    listed += (listed.empty() ? "" : ",") + team_hosts[i];
  }
  ifaddrs* addresses = nullptr;
  if (getifaddrs(&addresses) != 0) {
    return Status(StatusCode::kUnavailable, "cannot list this host's addresses (getifaddrs)");
  }
  std::vector<std::string> own;
  for (const ifaddrs* a = addresses; a; a = a->ifa_next) {
    if (!a->ifa_addr || a->ifa_addr->sa_family != AF_INET) continue;
    char text[INET_ADDRSTRLEN];
    const auto* in = reinterpret_cast<const sockaddr_in*>(a->ifa_addr);
    if (!inet_ntop(AF_INET, &in->sin_addr, text, sizeof text)) continue;
    for (const std::string& h : team_hosts) {
      if (h == text) own.push_back(h);
    }
  }
  freeifaddrs(addresses);
  if (own.size() != 1) {
    return invalid_argument(
        "peers " + listed + ": " +
        (own.empty() ? std::string("none is an address of this host")
                     : own[0] + " and " + own[1] + " are both addresses of this host") +
        " (list every host of the team once, this one included)");
  }
  NetworkOptions n;
  n.scope = NetworkOptions::Scope::kUnicastPeers;
  n.interface_address = own[0];
  n.peers = team_hosts;
  if (Status s = n.validate(); !s) return s;
  return n;
}

Status ParticipantOptions::validate() const {
  // RTPS maps domain d to ports 7400 + 250 d + ...; 232 keeps them < 65536.
  if (domain_id > 232) {
    return invalid_argument("domain_id " + std::to_string(domain_id) +
                            " is above 232, the largest the RTPS port "
                            "mapping allows");
  }
  if (name.empty()) return invalid_argument("participant name is empty");
  return network.validate();
}

Status Participant::peer_error() const {
  const PeerStats s = peers_->stats();
  if (s.refused == 0) return Status::ok();
  return Status(StatusCode::kUnavailable, s.last_error);
}

namespace detail {

namespace {
constexpr std::string_view kWireTag = "cobsp-wire=";
}  // namespace

std::string PeerMonitor::user_data(std::uint32_t wire_version) {
  return std::string(kWireTag) + std::to_string(wire_version);
}

void PeerMonitor::on_discovered(const std::string& id, const std::string& remote_name,
                                std::string_view user_data) {
  if (user_data.substr(0, kWireTag.size()) != kWireTag) return;  // not cobsp
  const std::string digits(user_data.substr(kWireTag.size()));
  char* end = nullptr;
  const unsigned long version = std::strtoul(digits.c_str(), &end, 10);
  const bool readable = !digits.empty() && end && *end == '\0';
  std::lock_guard lock(mutex_);
  auto [it, inserted] = seen_.emplace(id, static_cast<std::uint32_t>(version));
  if (!inserted) return;  // a QoS change of one already counted
  ++stats_.discovered;
  stats_.peers.push_back({remote_name, readable ? static_cast<std::uint32_t>(version) : 0u});
  if (readable && version == wire_version_) return;
  ++stats_.refused;
  stats_.last_error = "participant '" + remote_name + "' speaks cobsp wire version " +
                      (readable ? std::to_string(version) : "'" + digits + "'") +
                      ", participant '" + name_ + "' version " + std::to_string(wire_version_) +
                      ": they exchange nothing (every node of a team needs the same wire "
                      "version; docs/qos.md, \"Wire versions\")";
  if (stats_.refused <= 10) std::fprintf(stderr, "cobsp transport: %s\n", stats_.last_error.c_str());
}

PeerStats PeerMonitor::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace detail

Result<std::unique_ptr<Participant>> Participant::create(const ParticipantOptions& options) {
  if (Status s = options.validate(); !s) {
    return s.with_context("participant options");
  }
  switch (options.backend) {
    case Backend::kFastDds:
      return make_fastdds_participant(options);
    case Backend::kCycloneDds:
      return make_cyclone_participant(options);
  }
  return invalid_argument("unknown backend");
}

namespace detail {

bool wait_until(const std::function<bool()>& condition, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

ReaderCore::ReaderCore(std::size_t type_index, std::string topic, Callback callback,
                       Replays replays)
    : type_index_(type_index),
      topic_(std::move(topic)),
      callback_(std::move(callback)),
      replays_(replays) {}

void ReaderCore::reject(std::uint64_t SubscriberStats::*counter, const Status& why) {
  std::uint64_t count = 0;
  {
    std::lock_guard lock(mutex_);
    count = ++(stats_.*counter);
    stats_.last_error = why.message();
  }
  // Say it, but do not let a hostile flood fill the log.
  if (count <= 10 || count % 1000 == 0) {
    std::fprintf(stderr, "cobsp: refused %s sample on '%s' (#%llu): %s\n",
                 std::string(message_name(type_index_)).c_str(), topic_.c_str(),
                 static_cast<unsigned long long>(count), why.to_string().c_str());
  }
}

void ReaderCore::on_sample(Result<AnyMessage> sample) {
  {
    std::lock_guard lock(mutex_);
    ++stats_.received;
  }
  if (!sample) {
    reject(&SubscriberStats::rejected_malformed, sample.status());
    return;
  }
  AnyMessage& message = sample.value();
  const Status valid = std::visit([](const auto& m) { return msg::validate(m); }, message);
  if (!valid) {
    reject(&SubscriberStats::rejected_malformed, valid);
    return;
  }
  if (const auto seq = seq_of(message); seq && replays_ == Replays::kRefuse) {
    const std::uint32_t key = key_of(message);
    std::optional<std::uint64_t> replayed_after;
    {
      std::lock_guard lock(mutex_);
      auto [it, first] = last_seq_.try_emplace(key, *seq);
      if (!first && *seq <= it->second) {
        replayed_after = it->second;
      } else {
        it->second = *seq;
      }
    }
    if (replayed_after) {
      reject(&SubscriberStats::rejected_replay,
             invalid_argument("key " + std::to_string(key) + " seq " + std::to_string(*seq) +
                              " is not after the last accepted seq " +
                              std::to_string(*replayed_after) + " (replay)"));
      return;
    }
  }
  if (callback_) {
    std::lock_guard callback_lock(callback_mutex_);
    callback_(message);
    std::lock_guard lock(mutex_);
    ++stats_.delivered;
    return;
  }
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= kMaxQueued) {
      ++stats_.dropped_queue_full;
      stats_.last_error =
          "queue full (" + std::to_string(kMaxQueued) + " samples): call take() more often";
      return;
    }
    queue_.push_back(std::move(message));
    ++stats_.delivered;
  }
  queued_cv_.notify_all();
}

void ReaderCore::on_deadline_missed(std::uint64_t total_count) {
  std::lock_guard lock(mutex_);
  stats_.deadline_missed = total_count;
}

std::vector<AnyMessage> ReaderCore::take() {
  std::lock_guard lock(mutex_);
  std::vector<AnyMessage> out(std::make_move_iterator(queue_.begin()),
                              std::make_move_iterator(queue_.end()));
  queue_.clear();
  return out;
}

bool ReaderCore::wait_for_queued(std::size_t count, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  return queued_cv_.wait_for(lock, timeout, [&] { return queue_.size() >= count; });
}

SubscriberStats ReaderCore::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace detail
}  // namespace cobsp::transport
