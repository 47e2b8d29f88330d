// The capture analyzer against datagrams built here byte by byte, whose
// categories and sizes are known exactly: an SEDP announcement names a
// writer's topic, its DATA to two participants is two copies of one
// sample, the same DATA again to one of them is a repair, a HEARTBEAT is
// reliability, and each datagram's headers count with its first submessage.
#include "rtps_capture.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace cobsp::tools {
namespace {

using Bytes = std::vector<std::uint8_t>;

const Bytes kPrefix = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
const Bytes kUserWriter = {0, 0, 1, 0x02};       // user writer, with key
const Bytes kSedpWriter = {0, 0, 3, 0xc2};       // SEDP publications

// push_back, not insert: GCC 12 warns falsely (-Warray-bounds) on inserting
// small ranges.
void put16(Bytes& b, std::uint16_t v) {
  b.push_back(std::uint8_t(v));
  b.push_back(std::uint8_t(v >> 8));
}
void put32(Bytes& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(std::uint8_t(v >> (8 * i)));
}
void append(Bytes& b, const Bytes& more) {
  for (std::uint8_t x : more) b.push_back(x);
}

Bytes header() {
  Bytes m = {'R', 'T', 'P', 'S', 2, 3, 1, 15};
  append(m, kPrefix);
  return m;
}

// A DATA submessage (little endian) carrying `payload`.
Bytes data(const Bytes& writer, std::uint32_t sn, const Bytes& payload) {
  Bytes body;
  put16(body, 0);   // extra flags
  put16(body, 16);  // octets to inline QoS
  append(body, {0, 0, 0, 0});  // reader: unknown
  append(body, writer);
  put32(body, 0);
  put32(body, sn);
  append(body, payload);
  Bytes sub = {0x15, 0x05};  // DATA, little endian, data present
  put16(sub, static_cast<std::uint16_t>(body.size()));
  append(sub, body);
  return sub;
}

Bytes heartbeat(const Bytes& writer) {
  Bytes body = {0, 0, 0, 0};
  append(body, writer);
  put32(body, 0), put32(body, 1), put32(body, 0), put32(body, 1), put32(body, 7);
  Bytes sub = {0x07, 0x01};
  put16(sub, static_cast<std::uint16_t>(body.size()));
  append(sub, body);
  return sub;
}

Bytes announcement(const std::string& topic) {
  Bytes p = {0x00, 0x03, 0, 0};  // PL_CDR_LE
  put16(p, 0x0005);
  const std::uint32_t n = static_cast<std::uint32_t>(topic.size() + 1);
  const std::uint32_t padded = (4 + n + 3) / 4 * 4;
  put16(p, static_cast<std::uint16_t>(padded));
  put32(p, n);
  for (char c : topic) p.push_back(static_cast<std::uint8_t>(c));
  p.push_back(0);
  while (p.size() % 4) p.push_back(0);
  put16(p, 0x005a);
  put16(p, 16);
  append(p, kPrefix);
  append(p, kUserWriter);
  put16(p, 0x0001);
  put16(p, 0);
  return p;
}

TEST(CaptureAnalyzer, SplitsDiscoveryDataAndReliabilityExactly) {
  CaptureAnalyzer a;
  const Bytes sedp = [&] { Bytes m = header(); append(m, data(kSedpWriter, 1, announcement("cobsp/x/measurements/w2"))); return m; }();
  const Bytes sample = [&] { Bytes m = header(); append(m, data(kUserWriter, 1, Bytes(100, 0xab))); return m; }();
  const Bytes beat = [&] { Bytes m = header(); append(m, heartbeat(kUserWriter)); return m; }();
  const std::size_t overhead = 42;  // Ethernet, IP, UDP
  a.add_datagram(sedp.data(), sedp.size(), sedp.size() + overhead, 1);
  a.add_datagram(sample.data(), sample.size(), sample.size() + overhead, 1);   // copy 1
  a.add_datagram(sample.data(), sample.size(), sample.size() + overhead, 2);   // copy 2
  a.add_datagram(sample.data(), sample.size(), sample.size() + overhead, 1);   // repair
  a.add_datagram(beat.data(), beat.size(), beat.size() + overhead, 1);
  const Bytes junk = {'N', 'O', 'P', 'E'};
  a.add_datagram(junk.data(), junk.size(), 100, 1);  // not RTPS: not counted
  const WireBytes b = a.bytes();
  EXPECT_EQ(b.datagrams, 5u);
  EXPECT_EQ(b.discovery, sedp.size() + overhead);
  EXPECT_EQ(b.data, 2 * (sample.size() + overhead));
  EXPECT_EQ(b.repairs, sample.size() + overhead);
  EXPECT_EQ(b.reliability, sample.size() + overhead + beat.size() + overhead);
  EXPECT_EQ(b.unattributed, 0u);
  const std::string topic = "cobsp/x/measurements/w2";
  EXPECT_EQ(b.data_by_topic.at(topic), 2 * (sample.size() + overhead));
  EXPECT_EQ(b.reliability_by_topic.at(topic), sample.size() + beat.size() + 2 * overhead);
  EXPECT_EQ(b.samples_by_topic.at(topic), 1u);
  EXPECT_EQ(b.copies_by_topic.at(topic), 2u);
}

// The steady-state window counts exactly what was sent from its start on
// (start-up's announcements and first samples left out); the totals stay
// whole.
TEST(CaptureAnalyzer, WindowCountsOnlyWhatWasSentFromItsStart) {
  CaptureAnalyzer a;
  a.set_window(100.0);
  const Bytes sedp = [&] { Bytes m = header(); append(m, data(kSedpWriter, 1, announcement("cobsp/x/measurements/w2"))); return m; }();
  const Bytes first = [&] { Bytes m = header(); append(m, data(kUserWriter, 1, Bytes(100, 0xab))); return m; }();
  const Bytes second = [&] { Bytes m = header(); append(m, data(kUserWriter, 2, Bytes(60, 0xcd))); return m; }();
  const Bytes beat = [&] { Bytes m = header(); append(m, heartbeat(kUserWriter)); return m; }();
  a.add_datagram(sedp.data(), sedp.size(), sedp.size(), 1, 98.0);
  a.add_datagram(first.data(), first.size(), first.size(), 1, 99.5);
  a.add_datagram(second.data(), second.size(), second.size(), 1, 100.0);  // the start: in
  a.add_datagram(first.data(), first.size(), first.size(), 1, 101.0);     // a repair
  a.add_datagram(beat.data(), beat.size(), beat.size(), 1, 104.0);
  const WireBytes b = a.bytes();
  EXPECT_EQ(b.datagrams, 5u);
  EXPECT_EQ(b.data, first.size() + second.size());
  ASSERT_TRUE(b.window.set);
  EXPECT_EQ(b.window.datagrams, 3u);
  EXPECT_EQ(b.window.first_s, 100.0);
  EXPECT_EQ(b.window.last_s, 104.0);
  EXPECT_EQ(b.window.discovery, 0u);
  EXPECT_EQ(b.window.data, second.size());
  EXPECT_EQ(b.window.repairs, first.size());
  EXPECT_EQ(b.window.reliability, first.size() + beat.size());
}

TEST(CaptureAnalyzer, WritersNeverAnnouncedAreUnattributedAndBadFilesRefused) {
  CaptureAnalyzer a;
  const Bytes sample = [&] { Bytes m = header(); append(m, data(kUserWriter, 1, Bytes(10, 1))); return m; }();
  a.add_datagram(sample.data(), sample.size(), sample.size(), 1);
  EXPECT_EQ(a.bytes().unattributed, sample.size());
  EXPECT_TRUE(a.bytes().data_by_topic.empty());
  const std::string path = ::testing::TempDir() + "/not_a_capture.pcap";
  std::ofstream(path) << "this is not a pcap file, but long enough";
  const Status s = a.add_file(path);
  ASSERT_FALSE(s);
  EXPECT_NE(s.message().find("not_a_capture.pcap': not a pcap file"), std::string::npos) << s.message();
  EXPECT_FALSE(a.add_file(::testing::TempDir() + "/missing.pcap"));
}

}  // namespace
}  // namespace cobsp::tools
