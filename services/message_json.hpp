// The team's messages as JSON, every field (matrices row-major, as on the
// wire), for `cobsp echo` and logs. Decisions carry their plan record as
// JSON, not as a string.
#pragma once

#include <nlohmann/json.hpp>

#include "msg/messages.hpp"

namespace cobsp::services {

nlohmann::json to_json(const msg::SensorFrame& m);
nlohmann::json to_json(const msg::MeasurementBatch& m);
nlohmann::json to_json(const msg::Belief& m);
nlohmann::json to_json(const msg::TeamDecision& m);
nlohmann::json to_json(const msg::RepairRequest& m);
nlohmann::json to_json(const msg::GroundTruth& m);

}  // namespace cobsp::services
