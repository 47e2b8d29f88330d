#include "rtps_capture.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>

namespace cobsp::tools {
namespace {

// RTPS 2.x submessage ids.
constexpr std::uint8_t kAckNack = 0x06, kHeartbeat = 0x07, kGap = 0x08, kInfoDst = 0x0e,
                       kInfoSrc = 0x0c, kNackFrag = 0x12, kHeartbeatFrag = 0x13, kData = 0x15,
                       kDataFrag = 0x16;
// SEDP publications writer (its samples name each user writer's topic).
constexpr std::uint8_t kSedpPublications[4] = {0x00, 0x00, 0x03, 0xc2};
constexpr std::uint16_t kPidTopicName = 0x0005, kPidEndpointGuid = 0x005a, kPidSentinel = 0x0001;

std::uint16_t u16(const std::uint8_t* p, bool little) {
  return little ? static_cast<std::uint16_t>(p[0] | p[1] << 8)
                : static_cast<std::uint16_t>(p[0] << 8 | p[1]);
}
std::uint32_t u32(const std::uint8_t* p, bool little) {
  return little ? std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
                      std::uint32_t(p[3]) << 24
                : std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 |
                      std::uint32_t(p[2]) << 8 | std::uint32_t(p[3]);
}
// Built-in endpoints have entity kinds 0xc_ (the id's last octet).
bool builtin(const std::uint8_t* entity_id) { return (entity_id[3] & 0xc0) == 0xc0; }

std::string key(const std::string& guid, std::uint64_t sn, std::uint32_t fragment) {
  std::string k = guid;
  k.append(reinterpret_cast<const char*>(&sn), sizeof sn);
  k.append(reinterpret_cast<const char*>(&fragment), sizeof fragment);
  return k;
}

}  // namespace

void CaptureAnalyzer::announce(const std::uint8_t* payload, std::size_t size) {
  // Serialized payload: encapsulation (PL_CDR_BE 0x0002, PL_CDR_LE 0x0003),
  // options, then the parameter list.
  if (size < 4 || payload[0] != 0 || (payload[1] != 2 && payload[1] != 3)) return;
  const bool little = payload[1] == 3;
  std::string topic;
  Guid guid;
  for (std::size_t at = 4; at + 4 <= size;) {
    const std::uint16_t pid = u16(payload + at, little) & 0x3fff;
    const std::uint16_t length = u16(payload + at + 2, little);
    at += 4;
    if (pid == kPidSentinel || at + length > size) break;
    if (pid == kPidTopicName && length >= 4) {
      const std::uint32_t n = u32(payload + at, little);
      if (n >= 1 && 4 + n <= length) topic.assign(reinterpret_cast<const char*>(payload + at + 4), n - 1);
    } else if (pid == kPidEndpointGuid && length >= 16) {
      guid.assign(reinterpret_cast<const char*>(payload + at), 16);
    }
    at += length;
  }
  if (!topic.empty() && guid.size() == 16) topic_of_[guid] = topic;
}

void CaptureAnalyzer::add_sedp_fragment(const Guid& writer, std::uint64_t sn, std::uint32_t first,
                                        std::uint32_t size_each, std::uint32_t sample_size,
                                        const std::uint8_t* payload, std::size_t size) {
  if (first == 0 || size_each == 0 || sample_size > (1u << 20)) return;
  Fragments& f = sedp_fragments_[key(writer, sn, 0)];
  if (f.sample.empty()) f.sample.assign(sample_size, 0);
  const std::size_t offset = std::size_t(first - 1) * size_each;
  if (offset >= f.sample.size()) return;
  const std::size_t n = std::min(size, f.sample.size() - offset);
  std::memcpy(f.sample.data() + offset, payload, n);
  f.received += n;
  if (f.received >= f.sample.size()) {
    announce(f.sample.data(), f.sample.size());
    sedp_fragments_.erase(key(writer, sn, 0));
  }
}

void CaptureAnalyzer::set_window(double start_s) { window_start_ = start_s; }

void CaptureAnalyzer::add_datagram(const std::uint8_t* m, std::size_t size,
                                   std::size_t wire_bytes, std::uint64_t destination,
                                   double time_s) {
  if (size < 20 || std::memcmp(m, "RTPS", 4) != 0) return;
  ++totals_.datagrams;
  WireBytes::Window* window = nullptr;
  if (window_start_ && time_s >= *window_start_) {
    window = &totals_.window;
    if (!window->set || time_s < window->first_s) window->first_s = time_s;
    if (!window->set || time_s > window->last_s) window->last_s = time_s;
    window->set = true;
    ++window->datagrams;
  }
  std::string src(reinterpret_cast<const char*>(m + 8), 12), dst;
  // The datagram's category and writer: of its first classified submessage.
  enum Kind { kNone, kDiscovery, kUserData, kUserReliability } first = kNone;
  Guid first_writer;
  bool first_repair = false;
  std::uint64_t classified = 0;
  const auto count = [&](Kind kind, const Guid& writer, std::size_t bytes, bool repair) {
    classified += bytes;
    if (first == kNone) first = kind, first_writer = writer, first_repair = repair;
    switch (kind) {
      case kDiscovery:
        totals_.discovery += bytes;
        if (window) window->discovery += bytes;
        break;
      case kUserData:
        totals_.data += bytes;
        data_of_[writer] += bytes;
        if (window) window->data += bytes;
        break;
      case kUserReliability:
        totals_.reliability += bytes;
        totals_.repairs += repair ? bytes : 0;
        reliability_of_[writer] += bytes;
        if (window) window->reliability += bytes, window->repairs += repair ? bytes : 0;
        break;
      case kNone:
        break;
    }
  };
  for (std::size_t at = 20; at + 4 <= size;) {
    const std::uint8_t id = m[at], flags = m[at + 1];
    const bool little = flags & 0x01;
    std::size_t length = u16(m + at + 2, little);
    const bool last = length == 0;
    if (last) length = size - at - 4;
    if (at + 4 + length > size) break;
    const std::uint8_t* body = m + at + 4;
    const std::size_t bytes = 4 + length;
    if (id == kInfoDst && length >= 12) {
      dst.assign(reinterpret_cast<const char*>(body), 12);
    } else if (id == kInfoSrc && length >= 20) {
      src.assign(reinterpret_cast<const char*>(body + 8), 12);
    } else if ((id == kData || id == kDataFrag) && length >= 20) {
      const std::uint8_t* writer_id = body + 8;
      const Guid writer = src + std::string(reinterpret_cast<const char*>(writer_id), 4);
      const std::uint64_t sn = std::uint64_t(u32(body + 12, little)) << 32 | u32(body + 16, little);
      // Inline QoS (or the payload) starts octetsToInlineQos after that field.
      std::size_t q = 4 + u16(body + 2, little);
      std::uint32_t fragment = 0, fragment_size = 0, sample_size = 0;
      if (id == kDataFrag && length >= 32) {
        fragment = u32(body + 20, little);
        fragment_size = u16(body + 26, little);
        sample_size = u32(body + 28, little);
      }
      if (flags & 0x02) {  // inline QoS: a parameter list up to its sentinel
        while (q + 4 <= length) {
          const std::uint16_t pid = u16(body + q, little), plen = u16(body + q + 2, little);
          q += 4 + plen;
          if (pid == kPidSentinel) break;
        }
      }
      const std::uint8_t* payload = body + std::min(q, length);
      const std::size_t payload_size = q < length ? length - q : 0;
      if (builtin(writer_id)) {
        count(kDiscovery, writer, bytes, false);
        if (std::memcmp(writer_id, kSedpPublications, 4) == 0) {
          if (id == kData) {
            announce(payload, payload_size);
          } else {
            add_sedp_fragment(writer, sn, fragment, fragment_size, sample_size, payload,
                              payload_size);
          }
        }
      } else {
        std::string sent = key(writer, sn, fragment);
        sent.append(reinterpret_cast<const char*>(&destination), sizeof destination);
        const bool repeat = !seen_.emplace(std::move(sent), true).second;
        if (!repeat && fragment <= 1) {  // DATA, or a sample's first fragment
          samples_of_[writer].insert(sn);
          ++copies_of_[writer];
        }
        count(repeat ? kUserReliability : kUserData, writer, bytes, repeat);
      }
    } else if (id == kHeartbeat || id == kGap || id == kHeartbeatFrag) {
      if (length >= 8) {
        const std::uint8_t* writer_id = body + 4;
        const Guid writer = src + std::string(reinterpret_cast<const char*>(writer_id), 4);
        count(builtin(writer_id) ? kDiscovery : kUserReliability, writer, bytes, false);
      }
    } else if (id == kAckNack || id == kNackFrag) {
      if (length >= 8) {
        // Sent by the reader to the writer's participant (INFO_DST).
        const std::uint8_t* writer_id = body + 4;
        const Guid writer = dst + std::string(reinterpret_cast<const char*>(writer_id), 4);
        count(builtin(writer_id) ? kDiscovery : kUserReliability, writer, bytes, false);
      }
    }
    if (last) break;
    at += bytes;
  }
  // Headers and INFO_* with the first classified submessage (discovery
  // when none was).
  const std::uint64_t rest = wire_bytes > classified ? wire_bytes - classified : 0;
  count(first == kNone ? kDiscovery : first, first_writer, rest, first_repair);
}

namespace {

// A pcap file read whole: its byte order and time unit from the magic.
struct Pcap {
  std::vector<std::uint8_t> file;
  bool little = true;
  double fraction_unit = 1e-6;  // 1e-9 for the nanosecond format
  double time(std::size_t record) const {
    return u32(file.data() + record, little) +
           fraction_unit * u32(file.data() + record + 4, little);
  }
};

// The file whole, or only its first `max_bytes`.
Result<Pcap> read_pcap(const std::string& path,
                       std::size_t max_bytes = std::numeric_limits<std::size_t>::max()) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return invalid_argument("capture '" + path + "' cannot be read");
  Pcap p;
  if (max_bytes == std::numeric_limits<std::size_t>::max()) {
    p.file.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  } else {
    p.file.resize(max_bytes);
    in.read(reinterpret_cast<char*>(p.file.data()), static_cast<std::streamsize>(max_bytes));
    p.file.resize(static_cast<std::size_t>(in.gcount()));
  }
  if (p.file.size() < 24) return invalid_argument("capture '" + path + "': no pcap header");
  const std::uint32_t magic = u32(p.file.data(), true);
  if (magic == 0xa1b2c3d4 || magic == 0xa1b23c4d) {
    p.little = true;
  } else if (magic == 0xd4c3b2a1 || magic == 0x4d3cb2a1) {
    p.little = false;
  } else {
    return invalid_argument("capture '" + path + "': not a pcap file (magic)");
  }
  if (magic == 0xa1b23c4d || magic == 0x4d3cb2a1) p.fraction_unit = 1e-9;
  const std::uint32_t link = u32(p.file.data() + 20, p.little);
  if (link != 1) {
    return invalid_argument("capture '" + path + "': link type " + std::to_string(link) +
                            ", expected Ethernet (1)");
  }
  return p;
}

}  // namespace

Result<double> CaptureAnalyzer::first_time(const std::string& path) {
  auto p = read_pcap(path, 24 + 16);  // the file header and the first record's
  if (!p) return p.status();
  if (p->file.size() < 24 + 16) return invalid_argument("capture '" + path + "': no records");
  return p->time(24);
}

Status CaptureAnalyzer::add_file(const std::string& path) {
  auto pcap = read_pcap(path);
  if (!pcap) return pcap.status();
  const std::vector<std::uint8_t>& file = pcap->file;
  const bool little = pcap->little;
  for (std::size_t at = 24; at + 16 <= file.size();) {
    const double time_s = pcap->time(at);
    const std::uint32_t captured = u32(file.data() + at + 8, little);
    const std::uint32_t on_wire = u32(file.data() + at + 12, little);
    if (at + 16 + captured > file.size()) break;  // torn last record
    const std::uint8_t* frame = file.data() + at + 16;
    at += 16 + captured;
    // Ethernet II, IPv4, UDP; IP fragments other than the first are not RTPS.
    if (captured < 14 + 20 + 8 || frame[12] != 0x08 || frame[13] != 0x00) continue;
    const std::uint8_t* ip = frame + 14;
    const std::size_t ihl = std::size_t(ip[0] & 0x0f) * 4;
    const bool later_fragment = (u16(ip + 6, false) & 0x1fff) != 0;
    if ((ip[0] >> 4) != 4 || ip[9] != 17 || later_fragment || 14 + ihl + 8 > captured) continue;
    const std::uint8_t* udp = ip + ihl;
    const std::size_t udp_length = u16(udp + 4, false);
    if (udp_length < 8 || 14 + ihl + udp_length > captured) continue;
    add_datagram(udp + 8, udp_length - 8, on_wire,
                 std::uint64_t(u32(ip + 16, false)) << 16 | u16(udp + 2, false), time_s);
  }
  return Status::ok();
}

WireBytes CaptureAnalyzer::bytes() const {
  WireBytes out = totals_;
  for (const auto& [writer, bytes] : data_of_) {
    auto it = topic_of_.find(writer);
    if (it == topic_of_.end()) {
      out.unattributed += bytes;
    } else {
      out.data_by_topic[it->second] += bytes;
    }
  }
  for (const auto& [writer, sns] : samples_of_) {
    if (auto it = topic_of_.find(writer); it != topic_of_.end()) {
      out.samples_by_topic[it->second] += sns.size();
      out.copies_by_topic[it->second] += copies_of_.at(writer);
    }
  }
  for (const auto& [writer, bytes] : reliability_of_) {
    auto it = topic_of_.find(writer);
    if (it == topic_of_.end()) {
      out.unattributed += bytes;
    } else {
      out.reliability_by_topic[it->second] += bytes;
    }
  }
  return out;
}

}  // namespace cobsp::tools
