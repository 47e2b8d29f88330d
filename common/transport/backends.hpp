// Factory functions of the vendor backends; only participant.cpp calls them.
#pragma once

#include <memory>

#include "transport/participant.hpp"

namespace cobsp::transport {

Result<std::unique_ptr<Participant>> make_fastdds_participant(const ParticipantOptions& options);
Result<std::unique_ptr<Participant>> make_cyclone_participant(const ParticipantOptions& options);

}  // namespace cobsp::transport
