#include "transport/qos.hpp"

namespace cobsp::transport {

using std::chrono::milliseconds;

QosSettings qos_settings(QosProfile profile) {
  QosSettings q;
  switch (profile) {
    case QosProfile::kSensorStream:
      // Every sample matters for pre-integration: reliable and deep.
      // Transient-local, not volatile: a (re)starting estimator gets the
      // recent raw data, and Cyclone 0.10's volatile readers lose the first
      // fragmented sample from a Fast DDS writer (docs/qos.md).
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kTransientLocal;
      q.depth = 256;
      return q;
    case QosProfile::kMeasurementLog:
      // Factors are added once each by every estimator; a late joiner must
      // rebuild the whole graph, so the durable history is deep.
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kTransientLocal;
      q.depth = 4096;
      return q;
    case QosProfile::kMeasurementLive:
      // A reader of the measurement log that takes only what is written
      // from now on and asks for the rest on the repair topic (a late
      // joiner that does not depend on its writers' lifetimes).
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kVolatile;
      q.depth = 4096;
      return q;
    case QosProfile::kBeliefState:
      // Consumers need the newest belief only. Keyframes come at ~1 Hz:
      // a deadline of two periods flags a stalled estimator.
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kTransientLocal;
      q.depth = 1;
      q.deadline = milliseconds(2000);
      q.liveliness_lease = milliseconds(3000);
      return q;
    case QosProfile::kPlanCommand:
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kTransientLocal;
      q.depth = 1;
      return q;
    case QosProfile::kConfiguration:
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kTransientLocal;
      q.depth = 1;
      return q;
    case QosProfile::kGroundTruth:
      // Evaluation only; transient-local for the same reason as sensors.
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kTransientLocal;
      q.depth = 64;
      return q;
    case QosProfile::kRepairRequest:
      // Transient-local although a request is repeated until answered: a
      // volatile reader misses what a writer wrote before the reader
      // matched it (seen Fast DDS -> Cyclone across processes), and an
      // estimator that joins after a request should still answer it.
      // Per requester (the key), one request per robot of a full team.
      q.reliability = Reliability::kReliable;
      q.durability = Durability::kTransientLocal;
      q.depth = 64;
      return q;
  }
  return q;
}

std::string_view to_string(QosProfile profile) {
  switch (profile) {
    case QosProfile::kSensorStream:
      return "sensor_stream";
    case QosProfile::kMeasurementLog:
      return "measurement_log";
    case QosProfile::kMeasurementLive:
      return "measurement_live";
    case QosProfile::kBeliefState:
      return "belief_state";
    case QosProfile::kPlanCommand:
      return "plan_command";
    case QosProfile::kConfiguration:
      return "configuration";
    case QosProfile::kGroundTruth:
      return "ground_truth";
    case QosProfile::kRepairRequest:
      return "repair_request";
  }
  return "unknown";
}

}  // namespace cobsp::transport
