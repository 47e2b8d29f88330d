// Contract test: every message type, every (writer, reader) backend pair,
// in one process. Samples arrive equal field by field, for empty, typical
// and maximal sequences.
#include <gtest/gtest.h>

#include <algorithm>
#include <thread>

#include "sample_messages.hpp"
#include "transport/participant.hpp"
#include "transport/topics.hpp"
#include "transport_fixture.hpp"

namespace cobsp::transport {
namespace {

using testing::SampleSize;

constexpr std::uint32_t kDomain = 21;
constexpr auto kMatchTimeout = std::chrono::seconds(15);
constexpr auto kReceiveTimeout = std::chrono::seconds(30);

template <class T>
class RoundTrip : public ::testing::Test {};

using MessageTypes =
    ::testing::Types<msg::Belief, msg::MeasurementBatch, msg::Plan, msg::TeamMember,
                     msg::KnownRegion, msg::ImuSamples, msg::CameraFrame, msg::SensorFrame,
                     msg::TeamDecision, msg::RepairRequest, msg::GroundTruth>;
TYPED_TEST_SUITE(RoundTrip, MessageTypes);

std::uint32_t key_of_sample(const auto& m) { return key_of(AnyMessage(m)); }

TYPED_TEST(RoundTrip, EveryBackendPairDeliversEqualSamples) {
  using T = TypeParam;
  // One key per size: the belief, plan and configuration profiles keep
  // only the last sample of each key.
  const std::vector<T> sent = {testing::make_sample<T>(1, 1, SampleSize::kEmpty),
                               testing::make_sample<T>(2, 1, SampleSize::kTypical),
                               testing::make_sample<T>(3, 1, SampleSize::kMaximal)};
  for (Backend writer_backend : testing::kBackends) {
    for (Backend reader_backend : testing::kBackends) {
      SCOPED_TRACE(std::string(to_string(writer_backend)) + " -> " +
                   std::string(to_string(reader_backend)));
      auto writer_side = Participant::create(testing::local_options(writer_backend, kDomain));
      ASSERT_TRUE(writer_side) << writer_side.status().to_string();
      auto reader_side = Participant::create(testing::local_options(reader_backend, kDomain));
      ASSERT_TRUE(reader_side) << reader_side.status().to_string();

      const std::string topic = testing::unique_topic(
          std::string(Topic<T>::kName) + "/" + std::string(to_string(writer_backend)) + "_to_" +
          std::string(to_string(reader_backend)));
      auto sub = reader_side.value()->template create_subscriber<T>(topic, Topic<T>::kProfile);
      ASSERT_TRUE(sub) << sub.status().to_string();
      auto pub = writer_side.value()->template create_publisher<T>(topic, Topic<T>::kProfile);
      ASSERT_TRUE(pub) << pub.status().to_string();
      ASSERT_TRUE(pub->wait_for_subscribers(1, kMatchTimeout));
      ASSERT_TRUE(sub->wait_for_publishers(1, kMatchTimeout));

      for (const T& m : sent) {
        Status s = pub->write(m);
        ASSERT_TRUE(s) << s.to_string();
      }
      ASSERT_TRUE(sub->wait_for_samples(sent.size(), kReceiveTimeout))
          << "received " << sub->stats().delivered << " of " << sent.size();
      std::vector<T> got = sub->take();
      ASSERT_EQ(got.size(), sent.size());
      std::sort(got.begin(), got.end(),
                [](const T& a, const T& b) { return key_of_sample(a) < key_of_sample(b); });
      for (std::size_t i = 0; i < sent.size(); ++i) {
        EXPECT_TRUE(got[i] == sent[i]) << "sample " << i << " differs";
      }
      const SubscriberStats stats = sub->stats();
      EXPECT_EQ(stats.rejected_malformed, 0u) << stats.last_error;
      EXPECT_EQ(stats.rejected_replay, 0u) << stats.last_error;
    }
  }
}

TEST(Publisher, RefusesAnInvalidMessageWithoutSending) {
  for (Backend backend : testing::kBackends) {
    SCOPED_TRACE(std::string(to_string(backend)));
    auto p = Participant::create(testing::local_options(backend, kDomain));
    ASSERT_TRUE(p) << p.status().to_string();
    const std::string topic = testing::unique_topic("refuse");
    auto sub = p.value()->create_subscriber<msg::Belief>(topic, QosProfile::kBeliefState);
    auto pub = p.value()->create_publisher<msg::Belief>(topic, QosProfile::kBeliefState);
    ASSERT_TRUE(sub && pub);
    ASSERT_TRUE(pub->wait_for_subscribers(1, kMatchTimeout));

    msg::Belief bad = testing::make_belief(1, 1, SampleSize::kTypical);
    bad.covariance(3, 4) += 1.0;  // no longer symmetric
    const Status s = pub->write(bad);
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(s.message().find("Belief(robot 1).covariance is not symmetric"), std::string::npos)
        << s.message();

    msg::Belief good = testing::make_belief(1, 2, SampleSize::kTypical);
    ASSERT_TRUE(pub->write(good));
    ASSERT_TRUE(sub->wait_for_samples(1, kReceiveTimeout));
    const auto got = sub->take();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].seq, 2u);
  }
}

// A process that creates and deletes participants in turn (a runner
// starting team after team, a benchmark's repetitions) keeps discovering:
// more pairs in turn than the 32 participant ids per host that unicast
// discovery reaches.
TEST(Participant, PairsCreatedInTurnInOneProcessKeepMatching) {
  constexpr int kPairs = 40;
  for (Backend backend : testing::kBackends) {
    SCOPED_TRACE(std::string(to_string(backend)));
    for (int i = 0; i < kPairs; ++i) {
      SCOPED_TRACE("pair " + std::to_string(i));
      auto a = Participant::create(testing::local_options(backend, kDomain));
      auto b = Participant::create(testing::local_options(backend, kDomain));
      ASSERT_TRUE(a && b);
      const std::string topic = testing::unique_topic("in_turn");
      auto sub = b.value()->create_subscriber<msg::Belief>(topic, QosProfile::kBeliefState);
      auto pub = a.value()->create_publisher<msg::Belief>(topic, QosProfile::kBeliefState);
      ASSERT_TRUE(sub && pub);
      ASSERT_TRUE(pub->wait_for_subscribers(1, kMatchTimeout));
      ASSERT_TRUE(pub->write(testing::make_belief(1, 1, SampleSize::kTypical)));
      ASSERT_TRUE(sub->wait_for_samples(1, kReceiveTimeout));
    }
  }
}

// A subscriber callback may publish to a reader in the same process
// (Fast DDS would deadlock with synchronous intra-process delivery).
TEST(Subscriber, CallbackMayPublishInTheSameProcess) {
  for (Backend backend : testing::kBackends) {
    SCOPED_TRACE(std::string(to_string(backend)));
    auto p = Participant::create(testing::local_options(backend, kDomain));
    ASSERT_TRUE(p) << p.status().to_string();
    const std::string in_topic = testing::unique_topic("relay_in");
    const std::string out_topic = testing::unique_topic("relay_out");
    auto relay_pub = p.value()->create_publisher<msg::Plan>(out_topic, QosProfile::kPlanCommand);
    ASSERT_TRUE(relay_pub);
    auto out_sub = p.value()->create_subscriber<msg::Plan>(out_topic, QosProfile::kPlanCommand);
    ASSERT_TRUE(out_sub);
    auto relay = p.value()->create_subscriber<msg::Plan>(in_topic, QosProfile::kPlanCommand,
                                                         [&](const msg::Plan& plan) {
                                                           msg::Plan copy = plan;
                                                           copy.robot_id += 100;
                                                           (void)relay_pub->write(copy);
                                                         });
    auto in_pub = p.value()->create_publisher<msg::Plan>(in_topic, QosProfile::kPlanCommand);
    ASSERT_TRUE(relay && in_pub);
    ASSERT_TRUE(in_pub->wait_for_subscribers(1, kMatchTimeout));
    ASSERT_TRUE(relay_pub->wait_for_subscribers(1, kMatchTimeout));
    ASSERT_TRUE(in_pub->write(testing::make_plan(7, 1, SampleSize::kTypical)));
    ASSERT_TRUE(out_sub->wait_for_samples(1, kReceiveTimeout));
    const auto got = out_sub->take();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].robot_id, 107u);
  }
}

TEST(ParticipantOptions, BadOptionsAreRefusedWithAReason) {
  ParticipantOptions o;
  o.domain_id = 300;
  auto p = Participant::create(o);
  ASSERT_FALSE(p);
  EXPECT_NE(p.status().message().find("domain_id 300"), std::string::npos);

  o = {};
  o.network.scope = NetworkOptions::Scope::kUnicastPeers;
  o.network.interface_address = "198.18.0.1";
  o.network.peers = {"not-an-address"};
  p = Participant::create(o);
  ASSERT_FALSE(p);
  EXPECT_NE(p.status().message().find("'not-an-address' is not an IPv4"), std::string::npos);

  o.network.peers = {"198.18.0.2"};
  o.network.max_message_bytes = 100;
  p = Participant::create(o);
  ASSERT_FALSE(p);
  EXPECT_NE(p.status().message().find("max_message_bytes 100 is outside"), std::string::npos);

  o.network.max_message_bytes = 1400;
  for (std::uint32_t slots : {0u, 33u}) {
    o.network.participants_per_host = slots;
    p = Participant::create(o);
    ASSERT_FALSE(p);
    EXPECT_NE(p.status().message().find("participants_per_host " + std::to_string(slots) +
                                        " is outside 1..32"),
              std::string::npos)
        << p.status().message();
  }

  EXPECT_FALSE(parse_backend("opendds"));
  EXPECT_EQ(parse_backend("cyclonedds").value(), Backend::kCycloneDds);
}

// A participant of another wire version (an old build) is discovered,
// refused with an error naming both and counted, on every backend pair;
// the two exchange nothing, while a participant of this version, created
// beside it, exchanges with it as always.
TEST(WireVersion, PeersOfAnotherVersionRefuseEachOtherAndSayWhy) {
  for (Backend now_backend : testing::kBackends) {
    for (Backend old_backend : testing::kBackends) {
      SCOPED_TRACE(std::string(to_string(now_backend)) + " meets an old " +
                   std::string(to_string(old_backend)));
      ParticipantOptions now_options = testing::local_options(now_backend, kDomain + 1);
      now_options.name = "cobsp-now";
      ParticipantOptions old_options = testing::local_options(old_backend, kDomain + 1);
      old_options.name = "cobsp-old";
      old_options.wire_version = kWireVersion - 1;
      ParticipantOptions peer_options = testing::local_options(old_backend, kDomain + 1);
      peer_options.name = "cobsp-peer";
      auto now = Participant::create(now_options);
      auto old = Participant::create(old_options);
      auto peer = Participant::create(peer_options);
      ASSERT_TRUE(now && old && peer);
      const std::string topic = testing::unique_topic(
          "wire_version/" + std::string(to_string(now_backend)) + "_" +
          std::string(to_string(old_backend)));
      auto sub = (*now)->create_subscriber<msg::Belief>(topic, QosProfile::kBeliefState);
      auto old_pub = (*old)->create_publisher<msg::Belief>(topic, QosProfile::kBeliefState);
      auto peer_pub = (*peer)->create_publisher<msg::Belief>(topic, QosProfile::kBeliefState);
      ASSERT_TRUE(sub && old_pub && peer_pub);
      ASSERT_TRUE(detail::wait_until(
          [&] {
            // Discovery is asynchronous: wait for `now` to have seen both
            // (CI once checked before it had seen the peer).
            return (*now)->peer_stats().refused >= 1 && (*old)->peer_stats().refused >= 2 &&
                   (*peer)->peer_stats().refused >= 1 && (*now)->peer_stats().discovered >= 2;
          },
          kMatchTimeout))
          << (*now)->peer_stats().refused << " " << (*old)->peer_stats().refused << " "
          << (*now)->peer_stats().discovered;
      const Status now_error = (*now)->peer_error();
      EXPECT_NE(now_error.message().find("participant 'cobsp-old' speaks cobsp wire version " +
                                         std::to_string(kWireVersion - 1) +
                                         ", participant 'cobsp-now' version " +
                                         std::to_string(kWireVersion)),
                std::string::npos)
          << now_error.to_string();
      EXPECT_NE((*old)->peer_error().message().find("speaks cobsp wire version " +
                                                    std::to_string(kWireVersion) + ","),
                std::string::npos);
      // The same version: discovered, not refused; samples flow.
      EXPECT_EQ((*now)->peer_stats().refused, 1u);
      EXPECT_GE((*now)->peer_stats().discovered, 2u);
      EXPECT_TRUE((*peer)->peer_error().message().find("'cobsp-old'") != std::string::npos);
      ASSERT_TRUE(peer_pub->wait_for_subscribers(1, kMatchTimeout));
      EXPECT_EQ(old_pub->matched_subscribers(), 0);
      ASSERT_TRUE(old_pub->write(testing::make_sample<msg::Belief>(7, 1, SampleSize::kTypical)));
      ASSERT_TRUE(peer_pub->write(testing::make_sample<msg::Belief>(8, 1, SampleSize::kTypical)));
      ASSERT_TRUE(sub->wait_for_samples(1, kReceiveTimeout));
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      const auto got = sub->take();
      ASSERT_EQ(got.size(), 1u);
      EXPECT_EQ(got[0].robot_id, 8u);  // the current peer's, never the old one's
    }
  }
}

// The team's host list: the interface is this host's one address in it.
TEST(UnicastPeersScope, PicksThisHostsAddressFromTheTeamList) {
  auto n = unicast_peers_scope({"203.0.113.7", "127.0.0.1", "203.0.113.9"});
  ASSERT_TRUE(n) << n.status().to_string();
  EXPECT_EQ(n->scope, NetworkOptions::Scope::kUnicastPeers);
  EXPECT_EQ(n->interface_address, "127.0.0.1");
  EXPECT_EQ(n->peers, (std::vector<std::string>{"203.0.113.7", "127.0.0.1", "203.0.113.9"}));
  EXPECT_EQ(n->max_message_bytes, 1400u);

  // 203.0.113.0/24 (TEST-NET-3, documentation only) is no address of this
  // host (the machine here has its own eth0 in TEST-NET-1, 192.0.2.0/24).
  auto none = unicast_peers_scope({"203.0.113.7", "203.0.113.9"});
  ASSERT_FALSE(none);
  EXPECT_NE(none.status().message().find("peers 203.0.113.7,203.0.113.9: none is an address of this"),
            std::string::npos)
      << none.status().message();
  auto twice = unicast_peers_scope({"127.0.0.1", "203.0.113.9", "127.0.0.1"});
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.status().message().find("127.0.0.1 is listed twice"), std::string::npos)
      << twice.status().message();

  auto list = parse_address_list("10.0.0.1,10.0.0.2");
  ASSERT_TRUE(list);
  EXPECT_EQ(*list, (std::vector<std::string>{"10.0.0.1", "10.0.0.2"}));
  EXPECT_FALSE(parse_address_list(""));
  EXPECT_FALSE(parse_address_list("10.0.0.1,"));
  EXPECT_FALSE(parse_address_list("robot2"));
}

}  // namespace
}  // namespace cobsp::transport

namespace cobsp::transport {
namespace {

// The deploy/dds localhost files load, and the vendors interoperate
// through them exactly as through the built-in scope.
TEST(VendorProfile, LocalhostProfilesInteroperate) {
  auto options = [](Backend backend, const char* file) {
    ParticipantOptions o = testing::local_options(backend, 27);
    o.network.scope = NetworkOptions::Scope::kVendorProfile;
    o.network.vendor_profile = std::string(COBSP_SOURCE_DIR) + "/deploy/dds/" + file;
    return o;
  };
  auto fast = Participant::create(options(Backend::kFastDds, "fastdds-localhost.xml"));
  ASSERT_TRUE(fast) << fast.status().to_string();
  auto cyclone = Participant::create(options(Backend::kCycloneDds, "cyclonedds-localhost.xml"));
  ASSERT_TRUE(cyclone) << cyclone.status().to_string();
  const std::string topic = testing::unique_topic("vendor_profile");
  auto sub = cyclone.value()->create_subscriber<msg::Plan>(topic, QosProfile::kPlanCommand);
  auto pub = fast.value()->create_publisher<msg::Plan>(topic, QosProfile::kPlanCommand);
  ASSERT_TRUE(sub && pub);
  ASSERT_TRUE(pub->wait_for_subscribers(1, kMatchTimeout));
  const msg::Plan plan = testing::make_plan(3, 1, SampleSize::kTypical);
  ASSERT_TRUE(pub->write(plan));
  ASSERT_TRUE(sub->wait_for_samples(1, kReceiveTimeout));
  EXPECT_TRUE(sub->take().at(0) == plan);

  ParticipantOptions missing = options(Backend::kFastDds, "no-such-file.xml");
  auto bad = Participant::create(missing);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find("cannot be read"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::transport
