// How the Fast DDS backend configures participants and endpoints, exposed
// for code that must speak raw Fast DDS with the same settings (the tests'
// hostile peer, the raw ping-pong baseline of the benchmark).
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include "core/status.hpp"
#include "transport/participant.hpp"

namespace cobsp::transport::fastdds {

// Participant QoS for the localhost or unicast-peer scope.
Result<eprosima::fastdds::dds::DomainParticipantQos> participant_qos(
    const ParticipantOptions& options);

void apply_qos(const QosSettings& settings, eprosima::fastdds::dds::DataWriterQos& qos);
void apply_qos(const QosSettings& settings, eprosima::fastdds::dds::DataReaderQos& qos);

// Process-wide library settings; called before the first participant.
void configure_library_once();

}  // namespace cobsp::transport::fastdds
