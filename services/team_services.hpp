// The team's nodes as DDS services: each wraps one node (an estimator per
// robot, the planner) with its own participant, subscribers and
// publishers, and a worker thread that feeds the node what arrives and
// publishes what it emits. No logic beyond the wiring: the nodes decide.
//
// Topics: "<prefix>sensors" (SensorFrame), "<prefix>measurements"
// (MeasurementBatch), "<prefix>belief" (Belief), "<prefix>decisions"
// (TeamDecision), with the profiles of transport/topics.hpp. The prefix
// ("cobsp/<run id>/") keeps concurrent teams on one domain apart.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "cobsp_sim/planner.hpp"
#include "estimation/replica_repair.hpp"
#include "estimation/robot_estimator.hpp"
#include "transport/participant.hpp"

namespace cobsp::services {

struct TeamTopics {
  std::string prefix = "cobsp/";
  std::string sensors() const { return prefix + "sensors"; }
  std::string measurements() const { return prefix + "measurements"; }
  std::string belief() const { return prefix + "belief"; }
  std::string decisions() const { return prefix + "decisions"; }
  std::string repair() const { return prefix + "repair"; }
  std::string truth() const { return prefix + "truth"; }
};
// "cobsp/<run id>/" (run id: letters, digits, '_' and '-', 1..64).
Result<TeamTopics> team_topics(const std::string& run_id);

// Node types <-> wire, exact both ways.
msg::SensorFrame to_message(std::uint32_t robot, std::uint64_t seq,
                            const estimation::RobotSensorInput& input);
estimation::RobotSensorInput from_message(const msg::SensorFrame& frame);
msg::TeamDecision to_message(const sim::PlannerOutput& output, std::uint64_t seq,
                             const std::string& plan_record);
std::vector<sim::RouteCommand> routes_of(const msg::TeamDecision& decision);

// An estimator's own batches, append-only, each flushed to the disk before
// it is published; a restarted estimator republishes them with the same
// (robot, incarnation, seq). Records: [u64 length][msg::encode bytes].
class BatchJournal {
 public:
  // Opens (creating) the file for appending.
  static Result<BatchJournal> open(const std::string& path);
  BatchJournal(BatchJournal&& other) noexcept : path_(std::move(other.path_)), fd_(other.fd_) {
    other.fd_ = -1;
  }
  BatchJournal& operator=(BatchJournal&&) = delete;
  ~BatchJournal();
  Status append(const msg::MeasurementBatch& batch);
  // Every record; a last record cut short (a crash while writing) is
  // dropped and counted in `torn`; anything else unreadable is an error.
  static Result<std::vector<msg::MeasurementBatch>> read(const std::string& path, int* torn = nullptr);

 private:
  BatchJournal(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
  std::string path_;
  int fd_ = -1;
};

// What a service counts, for status and tests.
struct ServiceCounters {
  long sensor_frames = 0;  // its robot's frames taken
  long batches_in = 0;     // batches received (its own included)
  long batches_refused = 0;  // of those, refused by its replica (logged)
  long batches_out = 0;    // published
  long beliefs_out = 0;
  long decisions_out = 0;
  long republished = 0;  // batches from the journal, sent again after a restart
  estimation::RepairCounters repair;
};

// A replica's batches in, with repair: the measurements subscriber (copies
// delivered: the replica refuses what it holds, by (robot, seq)), the
// repair requests out for what it misses, and, for a replica that answers
// (the estimators), the requests of others in. Shared by the services and
// the runner's late replica.
class ReplicaLink {
 public:
  // `own_robot`: 0 for a replica that is no robot's (it answers nothing).
  // `batch_profile`: the measurements' QoS (a late joiner's may be
  // volatile: it rebuilds by repair alone).
  static Result<ReplicaLink> open(
      transport::Participant& participant, const TeamTopics& topics, std::uint32_t own_robot,
      const std::string& requester,
      transport::QosProfile batch_profile = transport::QosProfile::kMeasurementLog);
  std::vector<msg::MeasurementBatch> take_batches() { return batches_->take(); }
  bool wait_for_batches(std::chrono::milliseconds timeout) {
    return batches_->wait_for_samples(1, timeout);
  }
  // Answers the requests that arrived from what `replica` holds (through
  // `answers`, the replica's own measurements writer; null: answers
  // nothing), then asks for what it misses. True if anything was sent.
  Result<bool> repair(const estimation::TeamReplica& replica,
                      transport::Publisher<msg::MeasurementBatch>* answers);
  const estimation::RepairCounters& counters() const { return repair_.counters(); }

 private:
  ReplicaLink(transport::Subscriber<msg::MeasurementBatch> batches,
              transport::Subscriber<msg::RepairRequest> requests_in,
              transport::Publisher<msg::RepairRequest> requests_out,
              estimation::ReplicaRepair repair)
      : batches_(std::move(batches)),
        requests_in_(std::move(requests_in)),
        requests_out_(std::move(requests_out)),
        repair_(std::move(repair)) {}
  std::optional<transport::Subscriber<msg::MeasurementBatch>> batches_;
  std::optional<transport::Subscriber<msg::RepairRequest>> requests_in_;
  std::optional<transport::Publisher<msg::RepairRequest>> requests_out_;
  estimation::ReplicaRepair repair_;
};

// A worker thread over a node; the first error stops it and is kept.
class Service {
 public:
  virtual ~Service();
  // The error that stopped the worker (ok while it runs).
  Status error() const;
  ServiceCounters counters() const;
  // CPU time its worker thread has used (s): the node's work, without the
  // middleware's threads.
  double cpu_seconds() const;
  void stop();

 protected:
  void start();
  // One pass: take what arrived, feed the node, publish; true if anything
  // happened. An error stops the worker.
  virtual Result<bool> step() = 0;
  // Waits briefly for input when a step found nothing.
  virtual void wait_for_input() = 0;
  // Held by step() while it works (a plan takes seconds): guards the node
  // and the counters.
  mutable std::mutex mutex_;
  ServiceCounters counters_;

 private:
  void run();
  std::atomic<bool> stop_{false};
  // Apart from mutex_: asking whether a service failed must not wait for
  // its plan (the in-process runner asks all the time; it waited for every
  // plan, which delayed the Beliefs of re-planning keyframes by the plan's
  // duration in one process only).
  mutable std::mutex error_mutex_;
  Status error_;
  std::thread worker_;
};

class EstimatorService final : public Service {
 public:
  // With a journal path: restores and republishes what the journal holds
  // (a restart) and journals every batch before publishing it. The new
  // batches' incarnation: `incarnation`, and after a non-empty journal at
  // least one more than its last batch's.
  static Result<std::unique_ptr<EstimatorService>> start(
      std::unique_ptr<transport::Participant> participant, const TeamTopics& topics,
      std::uint32_t robot, estimation::TeamReplicaOptions team,
      const std::string& journal_path = "", std::uint32_t incarnation = 0);
  ~EstimatorService() override { stop(); }
  std::uint64_t digest() const;

 private:
  EstimatorService(std::unique_ptr<transport::Participant> participant,
                   estimation::RobotEstimator node)
      : participant_(std::move(participant)), node_(std::move(node)) {}
  std::optional<BatchJournal> journal_;
  Result<bool> step() override;
  void wait_for_input() override;

  std::unique_ptr<transport::Participant> participant_;
  estimation::RobotEstimator node_;
  std::optional<transport::Subscriber<msg::SensorFrame>> sensors_;
  std::optional<ReplicaLink> link_;
  std::optional<transport::Publisher<msg::MeasurementBatch>> batches_out_;
  std::optional<transport::Publisher<msg::Belief>> beliefs_;
  int beliefs_published_ = 0;  // keyframes
};

class PlannerService final : public Service {
 public:
  // scenario and world must outlive it.
  static Result<std::unique_ptr<PlannerService>> start(
      std::unique_ptr<transport::Participant> participant, const TeamTopics& topics,
      const sim::Scenario& scenario, const sim::World& world, std::uint64_t seed,
      const sim::ClosedLoopOptions& options);
  ~PlannerService() override { stop(); }

 private:
  PlannerService(std::unique_ptr<transport::Participant> participant, sim::Planner node)
      : participant_(std::move(participant)), node_(std::move(node)) {}
  Result<bool> step() override;
  void wait_for_input() override;

  std::unique_ptr<transport::Participant> participant_;
  sim::Planner node_;
  std::optional<ReplicaLink> link_;
  std::optional<transport::Publisher<msg::TeamDecision>> decisions_;
  int decided_ = 0;  // keyframes
};

}  // namespace cobsp::services
