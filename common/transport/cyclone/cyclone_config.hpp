// How the Cyclone DDS backend configures domains and endpoints, exposed for
// code that must speak the raw C API with the same settings (the raw
// ping-pong baseline of the benchmark).
#pragma once

#include <dds/dds.h>

#include <memory>
#include <string>

#include "transport/participant.hpp"

namespace cobsp::transport::cyclone {

// Domain configuration XML for the localhost or unicast-peer scope.
std::string domain_config(const ParticipantOptions& options);

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

// Writer or reader QoS for the settings.
QosPtr endpoint_qos(const QosSettings& settings, bool writer);

}  // namespace cobsp::transport::cyclone
