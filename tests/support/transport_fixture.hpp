// Helpers shared by the transport tests.
#pragma once

#include <unistd.h>

#include <string>

#include "transport/participant.hpp"

namespace cobsp::testing {

// Topic names unique to this process, so tests running in parallel on the
// same DDS domain never see each other's samples.
inline std::string unique_topic(const std::string& name) {
  return "cobsp_test/" + std::to_string(::getpid()) + "/" + name;
}

inline transport::ParticipantOptions local_options(transport::Backend backend,
                                                   std::uint32_t domain_id) {
  transport::ParticipantOptions o;
  o.backend = backend;
  o.domain_id = domain_id;
  o.name = "cobsp-test";
  return o;
}

inline constexpr transport::Backend kBackends[] = {
    transport::Backend::kFastDds, transport::Backend::kCycloneDds};

}  // namespace cobsp::testing
