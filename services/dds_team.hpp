// A whole team over DDS: an EstimatorService per robot, the PlannerService
// (in this process or, with `processes`, each its own), and the sensor
// simulator, each with its own participant,
// in lockstep: the simulator sends keyframe k once every robot's Belief and
// the planner's TeamDecision for k-1 are in. Everything that affects a
// result runs on message time; the outputs equal the in-memory closed loop
// (run_closed_loop) record for record and plan for plan.
//
// The simulator's side records each keyframe from the ground truth and the
// Beliefs (each robot's marginal and cross-covariances: blocks of the same
// team-order marginal every replica computes) and checks that every
// replica's digest is equal at every keyframe.
#pragma once

#include <chrono>
#include <map>
#include <optional>
#include <vector>
#include <nlohmann/json.hpp>

#include "cobsp_sim/closed_loop.hpp"
#include "transport/participant.hpp"

namespace cobsp::services {

struct DdsTeamOptions {
  transport::Backend estimators = transport::Backend::kFastDds;
  transport::Backend planner = transport::Backend::kFastDds;
  transport::Backend sensors = transport::Backend::kFastDds;
  std::uint32_t domain_id = 0;
  std::string run_id;  // the topics' prefix; empty: one unique to this process and run
  // Wall clock allowed for one keyframe's answers (a plan takes seconds);
  // longer is an error naming what is missing.
  std::chrono::seconds keyframe_timeout{600};
  // Each estimator and the planner as its own process (cobsp-estimator,
  // cobsp-planner from service_dir), started and stopped by the runner;
  // they rebuild the run from the scenario file, its variant, the seed,
  // the duration, batch mode, the method, the re-planning period and the
  // threads (other options are the file's).
  bool processes = false;
  std::string service_dir;
  // The services run elsewhere, started by hand, by units or on other
  // hosts (cobsp-estimator, cobsp-planner with the same file, run id and
  // options; service_arguments): start none, find them by discovery.
  bool attach = false;
  // Processes only: each estimator journals its batches in this directory
  // (robot_<id>.journal; empty: none), and a fault to inject: that robot's
  // estimator (robot 0: the planner) killed (SIGKILL) once keyframe
  // `keyframe`'s sensors are out, restarted `down` later (an estimator from
  // its journal; the planner from the batches' durable history, deciding
  // every keyframe again, which the runner refuses as replays).
  std::string journal_dir;
  // Hosts of the team (IPv4, every host once, this one included; empty:
  // this host only, the default localhost scope). Every participant, the
  // runner's and each service's, binds to the one address of the list
  // that is its host's and discovers the others by unicast
  // (transport::unicast_peers_scope).
  std::vector<std::string> team_hosts;
  // Processes only: a command prefix per node (robot id; 0: the planner)
  // that starts it elsewhere, e.g. {"ip", "netns", "exec", "host2"} or
  // {"ssh", "robot2"}; the prefix must exec the service (its pid is the
  // service's: a crash is a SIGKILL to it). Nodes without one start here.
  std::map<std::uint32_t, std::vector<std::string>> launch;
  struct EstimatorCrash {
    std::uint32_t robot = 0;
    int keyframe = 0;
    std::chrono::milliseconds down{0};
    // Killed once every robot's batch of the keyframe is out, `after`
    // later (the planner then decides: a plan keyframe kills it mid-plan),
    // instead of when the keyframe's sensors are out.
    bool after_batches = false;
    std::chrono::milliseconds after{0};
  };
  std::optional<EstimatorCrash> crash;  // robot 0: the planner
  // A replica that joins at this keyframe (its own participant, after the
  // team has run that long) and must reach the team's digest from the
  // batches' durable history; -1: none.
  int late_replica_at = -1;
  // Live (ClosedLoopOptions::live): the simulator sends keyframe k at its
  // sensor time (k keyframe periods after the start, divided by `speed`),
  // without waiting for anyone; the records are the Beliefs that came.
  struct Live {
    double speed = 1.0;  // sensor time per wall time
    // A robot with no Belief newer than this many keyframes of message
    // time (the keyframe being sent) is reported stale; the others go on.
    int stale_after = 3;
    // Wall clock allowed, after the last keyframe, for the last Beliefs.
    std::chrono::milliseconds tail{5000};
    // A robot that goes silent: its sensors are not sent from this
    // keyframe on (robot 0: none).
    std::uint32_t silent_robot = 0;
    int silent_from = 0;
  };
  Live live;
  Status validate() const;
};
// "fastdds", "cyclone" or "mixed" (estimators on Fast DDS, the planner and
// the sensors on Cyclone DDS).
Result<DdsTeamOptions> dds_team_backends(const std::string& name);

struct TeamRunCounters {
  long sensor_frames = 0, batches = 0, beliefs = 0, decisions = 0;
  long restarts = 0;
  // The crash came before the runner held the keyframe's decision (for the
  // planner at a plan keyframe: it was killed while planning).
  bool crashed_before_decision = false;
  // Seen by the runner's own subscribers again and refused as replays (a
  // restarted estimator's journal and beliefs, a restarted planner's
  // decisions); batches: copies of a (robot, seq) it had, which include
  // the answers to repair requests.
  long batches_replayed = 0, beliefs_replayed = 0, decisions_replayed = 0;
  // The batch copies by the robot whose batches they are: a restarted
  // estimator's republished journal counts under its robot, repair answers
  // under the robots asked for.
  std::map<std::uint32_t, long> batch_copies;
  // The late replica: keyframes it fused, and whether its digest at the
  // end equals every estimator's.
  int late_replica_keyframes = 0;
  bool late_replica_digest_equal = false;
  long late_replica_repair_requests = 0;  // it asked the team (it has no durable history)
  // Wall clock, measurement only: per robot and keyframe, from writing its
  // SensorFrame to holding its Belief (the estimator's update, the team's
  // lockstep wait for the other robots' batches, both transport hops).
  std::vector<double> belief_latency_ms;
  // Those of keyframes the planner planned at (its decision has a plan):
  // the estimators' updates then share the cores with the plan.
  std::vector<double> belief_latency_planning_ms;
  // Live: per robot, the keyframe (message time) at which it was first
  // reported stale; Beliefs that never came (robots x keyframes sent).
  std::map<std::uint32_t, int> stale_since;
  long beliefs_missing = 0;
  // CPU time per node (s, at the end of the run): each replica solves the
  // whole team. In one process: the service's worker thread; as processes:
  // the process (its middleware threads included).
  std::map<std::string, double> cpu_seconds;
};
// Nearest-rank percentile (q in [0, 1]) of `values`; NaN when empty.
double percentile(std::vector<double> values, double q);

struct TeamRun {
  sim::RunResult run;
  std::vector<nlohmann::json> plans;  // as plans.json records them
  TeamRunCounters counters;
};

// The counters, and the records they should match (robots x keyframes: one
// batch and one belief each), as JSON for logs and tests.
nlohmann::json counters_json(const TeamRunCounters& counters, const sim::RunResult& run);

Result<TeamRun> run_team_over_dds(const sim::Scenario& scenario, const sim::World& world,
                                  std::uint64_t seed, const sim::ClosedLoopOptions& options,
                                  const DdsTeamOptions& dds, const sim::Progress& progress = {});

}  // namespace cobsp::services
