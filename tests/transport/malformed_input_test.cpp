// A hostile peer speaking raw Fast DDS writes malformed beliefs; our
// subscriber (on each backend) refuses each with a clear error and a
// counter, refuses replays, and keeps delivering good samples.
#include <gtest/gtest.h>

#include <cmath>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <limits>
#include <thread>

#include "cobsp_messagesPubSubTypes.h"
#include "sample_messages.hpp"
#include "transport/fastdds/fastdds_config.hpp"
#include "transport/fastdds/fastdds_convert.hpp"
#include "transport/participant.hpp"
#include "transport_fixture.hpp"

namespace cobsp::transport {
namespace {

namespace dds = eprosima::fastdds::dds;
using namespace std::chrono_literals;

constexpr std::uint32_t kDomain = 22;
constexpr std::uint32_t kRobot = 5;

// Writes whatever it is given: no validation, no conversion checks.
class HostileWriter {
 public:
  explicit HostileWriter(const std::string& topic) {
    fastdds::configure_library_once();
    auto qos = fastdds::participant_qos(testing::local_options(Backend::kFastDds, kDomain));
    participant_ =
        dds::DomainParticipantFactory::get_instance()->create_participant(kDomain, qos.value());
    dds::TypeSupport type(new idl::BeliefPubSubType());
    (void)type.register_type(participant_);
    topic_ = participant_->create_topic(topic, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
    publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    dds::DataWriterQos wqos = dds::DATAWRITER_QOS_DEFAULT;
    fastdds::apply_qos(qos_settings(QosProfile::kBeliefState), wqos);
    writer_ = publisher_->create_datawriter(topic_, wqos);
  }
  ~HostileWriter() {
    (void)participant_->delete_contained_entities();
    (void)dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  bool ready() const { return writer_ != nullptr; }
  bool matched(std::chrono::milliseconds timeout) {
    return detail::wait_until(
        [&] {
          dds::PublicationMatchedStatus s;
          writer_->get_publication_matched_status(s);
          return s.current_count > 0;
        },
        timeout);
  }
  void write(idl::Belief& sample) { writer_->write(&sample); }

 private:
  dds::DomainParticipant* participant_ = nullptr;
  dds::Topic* topic_ = nullptr;
  dds::Publisher* publisher_ = nullptr;
  dds::DataWriter* writer_ = nullptr;
};

idl::Belief wire_belief(std::uint64_t seq) {
  idl::Belief b;
  fastdds::to_idl(testing::make_belief(kRobot, seq, testing::SampleSize::kTypical), b);
  return b;
}

class MalformedInput : public ::testing::TestWithParam<Backend> {};

TEST_P(MalformedInput, IsRefusedCountedAndGoodSamplesKeepFlowing) {
  auto p = Participant::create(testing::local_options(GetParam(), kDomain));
  ASSERT_TRUE(p) << p.status().to_string();
  const std::string topic = testing::unique_topic("hostile_" + std::string(to_string(GetParam())));
  auto sub = p.value()->create_subscriber<msg::Belief>(topic, QosProfile::kBeliefState);
  ASSERT_TRUE(sub) << sub.status().to_string();
  HostileWriter hostile(wire_topic_name(topic));  // raw Fast DDS: the name on the wire
  ASSERT_TRUE(hostile.ready());
  ASSERT_TRUE(hostile.matched(15s));
  ASSERT_TRUE(sub->wait_for_publishers(1, 15s));

  // Writes one sample and waits until the subscriber has handled it (or,
  // where the vendor drops it before us, until a short timeout).
  // Handled, not only received: `received` counts a sample as it arrives,
  // before the checks that set last_error (waiting on it raced them).
  const auto handled_count = [&] {
    const SubscriberStats s = sub->stats();
    return s.delivered + s.rejected_malformed + s.rejected_replay + s.dropped_queue_full;
  };
  const auto send = [&](idl::Belief sample, bool reaches_us = true) {
    const std::uint64_t before = handled_count();
    hostile.write(sample);
    const bool handled =
        detail::wait_until([&] { return handled_count() > before; }, reaches_us ? 10s : 1s);
    EXPECT_EQ(handled, reaches_us) << "seq " << sample.seq();
  };

  send(wire_belief(1));
  ASSERT_TRUE(sub->wait_for_samples(1, 5s));
  EXPECT_EQ(sub->take().at(0).seq, 1u);

  idl::Belief short_cov = wire_belief(2);
  short_cov.covariance().pop_back();
  send(short_cov);
  EXPECT_NE(sub->stats().last_error.find("Belief.covariance has 224 elements, expected 225"),
            std::string::npos)
      << sub->stats().last_error;

  idl::Belief nan_cov = wire_belief(3);
  nan_cov.covariance()[16] = std::numeric_limits<double>::quiet_NaN();
  send(nan_cov);
  EXPECT_NE(sub->stats().last_error.find("covariance(1,1) is not finite"), std::string::npos)
      << sub->stats().last_error;

  idl::Belief asymmetric = wire_belief(4);
  asymmetric.covariance()[1] += 1.0;
  send(asymmetric);
  EXPECT_NE(sub->stats().last_error.find("covariance is not symmetric"), std::string::npos)
      << sub->stats().last_error;

  // Cyclone's deserializer drops an out-of-range enum itself, before the
  // sample reaches us; Fast DDS hands it over and we refuse it.
  idl::Belief bad_enum = wire_belief(5);
  bad_enum.health(static_cast<idl::EstimatorHealth>(7));
  const bool enum_reaches_us = GetParam() == Backend::kFastDds;
  send(bad_enum, enum_reaches_us);
  if (enum_reaches_us) {
    EXPECT_NE(sub->stats().last_error.find("Belief.health has unknown value 7"), std::string::npos)
        << sub->stats().last_error;
  }

  send(wire_belief(1));  // a replay of an accepted sample
  EXPECT_NE(sub->stats().last_error.find("(replay)"), std::string::npos) << sub->stats().last_error;

  send(wire_belief(6));
  ASSERT_TRUE(sub->wait_for_samples(1, 5s));
  const auto good = sub->take();
  ASSERT_EQ(good.size(), 1u);
  EXPECT_TRUE(good[0] == testing::make_belief(kRobot, 6, testing::SampleSize::kTypical));

  const SubscriberStats stats = sub->stats();
  EXPECT_EQ(stats.delivered, 2u);
  EXPECT_EQ(stats.rejected_malformed, enum_reaches_us ? 4u : 3u);
  EXPECT_EQ(stats.rejected_replay, 1u);
}

INSTANTIATE_TEST_SUITE_P(Backends, MalformedInput,
                         ::testing::Values(Backend::kFastDds, Backend::kCycloneDds),
                         [](const auto& info) { return std::string(to_string(info.param)); });

}  // namespace
}  // namespace cobsp::transport
