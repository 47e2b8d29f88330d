// Bytes on the wire from packet captures (pcap files of Ethernet frames, as
// tcpdump writes them), split by what the RTPS traffic is for:
//
//   discovery    submessages to or from built-in endpoints (SPDP, SEDP,
//                liveliness; entity kind 0xc_)
//   data         DATA / DATA_FRAG of user writers, first transmission of
//                each (writer, sequence number, fragment)
//   reliability  HEARTBEAT, ACKNACK, GAP, NACK_FRAG, HEARTBEAT_FRAG of user
//                endpoints, and DATA / DATA_FRAG sent again (repairs)
//
// A datagram's own headers (Ethernet, IP, UDP, RTPS, INFO_*) count with its
// first classified submessage. User bytes are split per topic: the topic of
// each writer comes from its SEDP announcement in the same capture.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace cobsp::tools {

struct WireBytes {
  std::uint64_t datagrams = 0;
  std::uint64_t discovery = 0, data = 0, reliability = 0;  // bytes, headers included
  std::uint64_t repairs = 0;  // of reliability: DATA / DATA_FRAG sent again
  std::map<std::string, std::uint64_t> data_by_topic;         // first transmissions
  std::map<std::string, std::uint64_t> reliability_by_topic;  // heartbeats, acknacks, repairs
  std::uint64_t unattributed = 0;  // user bytes of writers never announced in the capture
  // Per topic: distinct samples (writer, sequence number) and their copies
  // (first transmissions to each participant): data / copies is what one
  // sample costs to deliver once.
  std::map<std::string, std::uint64_t> samples_by_topic, copies_by_topic;
  // The same split of the datagrams sent at or after the window's start
  // (CaptureAnalyzer::set_window): the steady state, start-up left out.
  struct Window {
    bool set = false;
    double first_s = 0, last_s = 0;  // capture times of its first and last datagram
    std::uint64_t datagrams = 0, discovery = 0, data = 0, reliability = 0, repairs = 0;
  } window;
};

// Reads captures (several: one per link or direction) and attributes at
// the end, when every SEDP announcement is known.
class CaptureAnalyzer {
 public:
  // One capture file; an error names the file and the offset of what
  // cannot be read (a torn last record is dropped, as tcpdump leaves one).
  Status add_file(const std::string& path);
  // One RTPS datagram (the UDP payload) of `wire_bytes` on the wire, sent to
  // `destination` (IPv4 address and UDP port, i.e. a participant: a sample
  // sent to each of two participants is two first transmissions, one sent
  // twice to a participant is a repair).
  // `time_s`: when it was captured (pcap time, seconds).
  void add_datagram(const std::uint8_t* rtps, std::size_t size, std::size_t wire_bytes,
                    std::uint64_t destination, double time_s = 0);
  // Datagrams captured at or after `start_s` (pcap time) are also counted
  // in WireBytes::window. Set before adding files.
  void set_window(double start_s);
  WireBytes bytes() const;
  // The capture time of a file's first record; an error names the file.
  static Result<double> first_time(const std::string& path);

 private:
  using Guid = std::string;  // 16 bytes: prefix and entity id
  struct Fragments {
    std::vector<std::uint8_t> sample;
    std::uint64_t received = 0;
  };
  void announce(const std::uint8_t* payload, std::size_t size);
  void add_sedp_fragment(const Guid& writer, std::uint64_t sn, std::uint32_t first,
                         std::uint32_t size_each, std::uint32_t sample_size,
                         const std::uint8_t* payload, std::size_t size);

  WireBytes totals_;
  std::optional<double> window_start_;
  std::map<Guid, std::string> topic_of_;              // user writer -> topic
  std::map<Guid, std::uint64_t> data_of_, reliability_of_;  // per user writer
  std::map<Guid, std::set<std::uint64_t>> samples_of_;       // sequence numbers
  std::map<Guid, std::uint64_t> copies_of_;
  std::map<std::string, bool> seen_;                  // (writer, sn, fragment) sent before
  std::map<std::string, Fragments> sedp_fragments_;
};

}  // namespace cobsp::tools
