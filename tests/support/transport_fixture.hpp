// Helpers shared by the transport tests.
#pragma once

#include <unistd.h>

#include <ostream>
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

inline constexpr transport::Backend kBackends[] = {transport::Backend::kFastDds,
                                                   transport::Backend::kCycloneDds};

}  // namespace cobsp::testing

namespace cobsp::transport {
// Readable test parameter names in gtest output.
inline void PrintTo(Backend backend, std::ostream* os) { *os << to_string(backend); }
}  // namespace cobsp::transport
