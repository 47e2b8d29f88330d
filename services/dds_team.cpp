#include "dds_team.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <thread>

#include "cobsp_sim/passive_run.hpp"
#include "cobsp_sim/planner.hpp"
#include "cobsp_sim/sensor_simulator.hpp"
#include "core/child_process.hpp"
#include "service_main.hpp"
#include "team_services.hpp"
#include "transport/topics.hpp"

namespace cobsp::services {

using namespace std::chrono_literals;
using graph::Key;
using transport::Backend;

Status DdsTeamOptions::validate() const {
  if (!(live.speed > 0 && live.speed <= 100) || live.stale_after < 1 ||
      live.tail.count() < 0) {
    return invalid_argument(
        "DdsTeamOptions.live: speed in (0, 100], stale_after >= 1 keyframe, tail >= 0 ms");
  }
  if (keyframe_timeout <= std::chrono::seconds(0)) {
    return invalid_argument("DdsTeamOptions.keyframe_timeout must be > 0 s");
  }
  if (domain_id > 232) return invalid_argument("DdsTeamOptions.domain_id must be 0..232");
  if (!run_id.empty()) {
    if (auto t = team_topics(run_id); !t) return t.status();
  }
  if (processes && service_dir.empty()) {
    return invalid_argument("DdsTeamOptions.service_dir is needed with processes");
  }
  if (attach && (processes || crash || run_id.empty())) {
    return invalid_argument(
        "DdsTeamOptions.attach needs a run_id and neither processes nor a crash");
  }
  if (!launch.empty() && !processes) {
    return invalid_argument("DdsTeamOptions.launch needs processes");
  }
  for (const auto& [node, prefix] : launch) {
    if (prefix.empty()) {
      return invalid_argument("DdsTeamOptions.launch of node " + std::to_string(node) +
                              " is an empty command");
    }
  }
  if (!team_hosts.empty()) {
    if (auto n = transport::unicast_peers_scope(team_hosts); !n) {
      return n.status().with_context("DdsTeamOptions.team_hosts");
    }
  }
  if (crash && (!processes || (crash->robot != 0 && journal_dir.empty()))) {
    return invalid_argument(
        "DdsTeamOptions.crash needs processes (and a journal_dir for an estimator)");
  }
  return Status::ok();
}

Result<DdsTeamOptions> dds_team_backends(const std::string& name) {
  DdsTeamOptions o;
  if (name == "mixed") {
    o.estimators = Backend::kFastDds;
    o.planner = o.sensors = Backend::kCycloneDds;
    return o;
  }
  // "cyclone" as the issue and users spell it; "cyclonedds" as the transport does.
  auto backend = transport::parse_backend(name == "cyclone" ? "cyclonedds" : name);
  if (!backend) return invalid_argument("backend '" + name + "': fastdds, cyclone or mixed");
  o.estimators = o.planner = o.sensors = *backend;
  return o;
}

namespace {

// A participant of this process: localhost only (the default scope) or, with
// team hosts, bound to this host's address in the list.
Result<std::unique_ptr<transport::Participant>> participant(Backend backend,
                                                            const DdsTeamOptions& dds,
                                                            const std::string& name) {
  transport::ParticipantOptions o;
  o.backend = backend;
  o.domain_id = dds.domain_id;
  o.name = name;
  if (!dds.team_hosts.empty()) {
    auto network = transport::unicast_peers_scope(dds.team_hosts);
    if (!network) return network.status();
    o.network = *network;
  }
  return transport::Participant::create(o);
}

// The team's estimate and joint marginal at a keyframe, from its Beliefs.
// A Belief's own state and calibration at its keyframe.
void insert_estimate(const msg::Belief& b, graph::Values& estimate) {
  geometry::NavState x;
  x.R_WB = b.q_WB.toRotationMatrix();
  x.p_WB = b.p_WB;
  x.v_WB = b.v_WB;
  estimate.insert_or_assign(Key::nav_state(b.robot_id, b.keyframe), x);
  estimate.insert_or_assign(Key::calibration(b.robot_id, b.keyframe),
                            geometry::ImuCalibration{b.gyro_drift, b.accel_bias});
}

void from_beliefs(const std::vector<msg::Belief>& beliefs, graph::Values& estimate,
                  Eigen::MatrixXd& joint) {
  const auto n = static_cast<Eigen::Index>(beliefs.size());
  joint.setZero(15 * n, 15 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const msg::Belief& b = beliefs[static_cast<std::size_t>(i)];
    insert_estimate(b, estimate);
    joint.block<15, 15>(15 * i, 15 * i) = b.covariance;
    Eigen::Index j = 0;
    for (const msg::CrossCovariance& c : b.cross) {
      if (j == i) ++j;  // the cross blocks follow the team order, skipping itself
      joint.block<15, 15>(15 * i, 15 * j) = c.block;
      ++j;
    }
  }
}

// The estimators and the planner, in this process or as child processes.
class TeamNodes {
 public:
  std::vector<std::unique_ptr<Service>> services;
  std::vector<std::unique_ptr<ChildProcess>> processes;
  std::vector<std::string> names;  // of the processes
  Status error() const {
    for (const auto& s : services) {
      if (Status e = s->error(); !e) return e;
    }
    for (std::size_t i = 0; i < processes.size(); ++i) {
      if (auto code = processes[i]->wait_exit(std::chrono::milliseconds(0))) {
        return Status(StatusCode::kUnavailable,
                      names[i] + " exited with code " + std::to_string(*code));
      }
    }
    return Status::ok();
  }
  // CPU time per node so far (s): a service's worker thread in this
  // process, a service process as a whole.
  std::map<std::string, double> cpu_seconds() const {
    std::map<std::string, double> out;
    for (std::size_t i = 0; i < services.size(); ++i) {
      out[i + 1 < services.size() ? "estimator " + std::to_string(i + 1) : "planner"] =
          services[i]->cpu_seconds();
    }
    for (std::size_t i = 0; i < processes.size(); ++i) {
      if (auto s = processes[i]->cpu_seconds()) out[names[i]] = *s;
    }
    return out;
  }
  void stop() {
    for (auto& s : services) s->stop();
    for (auto& p : processes) p->terminate();
  }
};

Status start_in_process(const sim::Scenario& scenario, const sim::World& world,
                        std::uint64_t seed, const sim::ClosedLoopOptions& options,
                        const DdsTeamOptions& dds, const TeamTopics& topics, TeamNodes& nodes) {
  for (const sim::RobotScenario& r : scenario.robots) {
    auto p = participant(dds.estimators, dds, "cobsp-estimator-" + std::to_string(r.id));
    if (!p) return p.status();
    auto e = EstimatorService::start(std::move(*p), topics, r.id,
                                     sim::team_replica_options(scenario, world, seed, options.live));
    if (!e) return e.status().with_context("estimator of robot " + std::to_string(r.id));
    nodes.services.push_back(std::move(*e));
  }
  auto p = participant(dds.planner, dds, "cobsp-planner");
  if (!p) return p.status();
  auto planner = PlannerService::start(std::move(*p), topics, scenario, world, seed, options);
  if (!planner) return planner.status();
  nodes.services.push_back(std::move(*planner));
  return Status::ok();
}

// The command line of robot `robot`'s estimator process or, with robot 0,
// the planner's; the same for a restart (a restarted estimator takes its
// incarnation from its journal).
std::vector<std::string> service_argv(const sim::Scenario& scenario, std::uint64_t seed,
                                      const sim::ClosedLoopOptions& options,
                                      const DdsTeamOptions& dds, const std::string& run_id,
                                      std::uint32_t robot) {
  std::vector<std::string> argv;
  if (auto prefix = dds.launch.find(robot); prefix != dds.launch.end()) argv = prefix->second;
  argv.push_back(dds.service_dir + (robot ? "/cobsp-estimator" : "/cobsp-planner"));
  const std::vector<std::string> common = service_arguments(scenario, seed, options);
  argv.insert(argv.end(), common.begin(), common.end());
  argv.insert(argv.end(), {"--run-id", run_id, "--domain", std::to_string(dds.domain_id),
                           "--backend",
                           std::string(transport::to_string(robot ? dds.estimators : dds.planner))});
  if (!dds.team_hosts.empty()) {
    std::string hosts;
    for (const std::string& h : dds.team_hosts) hosts += (hosts.empty() ? "" : ",") + h;
    argv.insert(argv.end(), {"--team-hosts", hosts});
  }
  if (robot) {
    argv.insert(argv.end(), {"--robot", std::to_string(robot)});
    if (!dds.journal_dir.empty()) {
      argv.insert(argv.end(), {"--journal", dds.journal_dir + "/robot_" + std::to_string(robot) +
                                                ".journal"});
    }
  }
  return argv;
}

Result<std::unique_ptr<ChildProcess>> spawn(const std::vector<std::string>& argv) {
  auto child = std::make_unique<ChildProcess>(argv);
  if (!child->started()) return Status(StatusCode::kUnavailable, "could not start " + argv.front());
  return child;
}

Status start_processes(const sim::Scenario& scenario, std::uint64_t seed,
                       const sim::ClosedLoopOptions& options, const DdsTeamOptions& dds,
                       const std::string& run_id, TeamNodes& nodes) {
  for (std::uint32_t robot : [&] {
         std::vector<std::uint32_t> ids;
         for (const sim::RobotScenario& r : scenario.robots) ids.push_back(r.id);
         ids.push_back(0);  // the planner
         return ids;
       }()) {
    auto child = spawn(service_argv(scenario, seed, options, dds, run_id, robot));
    if (!child) return child.status();
    nodes.processes.push_back(std::move(*child));
    nodes.names.push_back(robot ? "estimator of robot " + std::to_string(robot) : "the planner");
  }
  return Status::ok();
}

std::string unique_run_id() {
  static std::atomic<int> runs{0};
  return "run" + std::to_string(::getpid()) + "_" + std::to_string(runs++);
}

}  // namespace

double percentile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
}

nlohmann::json counters_json(const TeamRunCounters& c, const sim::RunResult& run) {
  nlohmann::json stale = nlohmann::json::object();
  for (const auto& [robot, keyframe] : c.stale_since) stale[std::to_string(robot)] = keyframe;
  return {{"records", run.records.size()},
          {"belief_latency_ms",
           {{"p50", percentile(c.belief_latency_ms, 0.50)},
            {"p95", percentile(c.belief_latency_ms, 0.95)},
            {"p99", percentile(c.belief_latency_ms, 0.99)},
            {"max", percentile(c.belief_latency_ms, 1.0)},
            {"while_planning_p50", percentile(c.belief_latency_planning_ms, 0.50)},
            {"while_planning_max", percentile(c.belief_latency_planning_ms, 1.0)}}},
          {"sensor_frames", c.sensor_frames},
          {"batches", c.batches},
          {"beliefs", c.beliefs},
          {"decisions", c.decisions},
          {"restarts", c.restarts},
          {"crashed_before_decision", c.crashed_before_decision},
          {"batches_replayed", c.batches_replayed},
          {"beliefs_replayed", c.beliefs_replayed},
          {"decisions_replayed", c.decisions_replayed},
          {"late_replica_keyframes", c.late_replica_keyframes},
          {"late_replica_digest_equal", c.late_replica_digest_equal},
          {"late_replica_repair_requests", c.late_replica_repair_requests},
          {"stale_since", stale},
          {"beliefs_missing", c.beliefs_missing},
          {"cpu_seconds", c.cpu_seconds}};
}

msg::GroundTruth to_message(const sim::RobotTruth& t) {
  msg::GroundTruth m;
  m.robot_id = t.robot;
  m.seq = static_cast<std::uint64_t>(t.keyframe);
  m.keyframe = static_cast<std::uint32_t>(t.keyframe);
  m.stamp = t.t;
  m.state.R_WB = t.x.R_WB;
  m.state.p_WB = t.x.p_WB;
  m.state.v_WB = t.x.v_WB;
  m.gyro_drift = t.calibration.gyro_drift;
  m.accel_bias = t.calibration.accel_bias;
  return m;
}

// A keyframe's truth, every robot's (the silent ones' too: the truth goes on).
Status publish_truth(transport::Publisher<msg::GroundTruth>& truth,
                     const sim::SimulatedKeyframe& frame) {
  for (const sim::RobotTruth& t : frame.truth) {
    if (Status s = truth.write(to_message(t)); !s) return s;
  }
  return Status::ok();
}

// What the live runner works with (the lockstep runner's own objects).
struct LiveSide {
  const sim::Scenario& scenario;
  const DdsTeamOptions& dds;
  double keyframe_period;  // s
  sim::SensorSimulator& sensors;
  transport::Publisher<msg::SensorFrame>& frames;
  transport::Publisher<msg::GroundTruth>& truth;
  transport::Subscriber<msg::Belief>& beliefs;
  transport::Subscriber<msg::TeamDecision>& decisions;
  std::function<void()> count_batches;
  std::function<Status()> service_error;
  const sim::Progress& progress;
};

// A Belief's own record: its marginal and its cross-covariances (by the
// other robot's slot) in a team-sized joint.
void record_belief(const sim::Scenario& scenario, const sim::SimulatedKeyframe& frame,
                   std::size_t slot, const msg::Belief& b,
                   const std::vector<std::uint32_t>& arrived, sim::RunResult& run) {
  const auto n = static_cast<Eigen::Index>(scenario.robots.size());
  graph::Values estimate;
  insert_estimate(b, estimate);
  Eigen::MatrixXd joint = Eigen::MatrixXd::Zero(15 * n, 15 * n);
  const auto o = static_cast<Eigen::Index>(15 * slot);
  joint.block<15, 15>(o, o) = b.covariance;
  for (const msg::CrossCovariance& c : b.cross) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (scenario.robots[static_cast<std::size_t>(j)].id == c.other_robot_id) {
        joint.block<15, 15>(o, 15 * j) = c.block;
      }
    }
  }
  sim::record_robot(frame, slot, estimate, joint, arrived, run);
}

Status run_live(const LiveSide& side, TeamRun& out) {
  const sim::Scenario& scenario = side.scenario;
  const DdsTeamOptions::Live& live = side.dds.live;
  const std::size_t n = scenario.robots.size();
  const auto period = std::chrono::duration<double>(side.keyframe_period / live.speed);
  const auto start = std::chrono::steady_clock::now();
  std::vector<sim::SimulatedKeyframe> sensed;
  std::vector<std::chrono::steady_clock::time_point> sent;
  std::map<std::pair<std::uint32_t, std::uint32_t>, msg::Belief> held;  // (keyframe, robot)
  std::map<std::uint32_t, int> newest;  // robot -> newest Belief's keyframe
  std::set<std::uint32_t> stale_now;
  std::map<int, std::vector<std::uint32_t>> arrivals;  // decision keyframe -> robots
  bool mission_over = false;
  const auto poll = [&]() -> Status {
    if (Status s = side.service_error(); !s) return s;
    for (msg::Belief& b : side.beliefs.take()) {
      ++out.counters.beliefs;
      if (b.keyframe < sent.size()) {
        out.counters.belief_latency_ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() -
                                                      sent[b.keyframe])
                .count());
      }
      auto [it, first] = newest.try_emplace(b.robot_id, static_cast<int>(b.keyframe));
      if (!first) it->second = std::max(it->second, static_cast<int>(b.keyframe));
      if (stale_now.erase(b.robot_id) > 0) {
        std::fprintf(stderr, "cobsp run: robot %u is back (belief of keyframe %u)\n", b.robot_id,
                     b.keyframe);
      }
      held[{b.keyframe, b.robot_id}] = std::move(b);
    }
    side.count_batches();
    for (msg::TeamDecision& d : side.decisions.take()) {
      ++out.counters.decisions;
      // Routes from the last keyframe sent: the sensed past stays as it was.
      for (const sim::RouteCommand& route : routes_of(d)) {
        if (Status s = side.sensors.steer(route, true); !s) return s;
      }
      if (!d.arrived.empty()) arrivals[static_cast<int>(d.keyframe)] = d.arrived;
      if (d.has_plan) {
        auto plan = nlohmann::json::parse(d.plan_record, nullptr, false);
        if (plan.is_discarded()) {
          return invalid_argument("team over DDS: the plan record of keyframe " +
                                  std::to_string(d.keyframe) + " is not JSON");
        }
        out.plans.push_back(std::move(plan));
      }
      mission_over = mission_over || d.mission_over;
    }
    return Status::ok();
  };
  const int keyframes = scenario.keyframes();
  for (int k = 0; k < keyframes && !mission_over; ++k) {
    // The sensor clock: keyframe k at its time, whatever has come back.
    const auto due = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(k * period);
    while (std::chrono::steady_clock::now() < due) {
      side.beliefs.wait_for_samples(1, 2ms);
      if (Status s = poll(); !s) return s.with_context("live, keyframe " + std::to_string(k));
    }
    auto frame = side.sensors.sense(k);
    if (!frame) return frame.status();
    if (Status s = publish_truth(side.truth, *frame); !s) return s;
    sent.push_back(std::chrono::steady_clock::now());
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t robot = scenario.robots[i].id;
      if (robot == live.silent_robot && k >= live.silent_from) continue;
      if (Status s = side.frames.write(to_message(robot, static_cast<std::uint64_t>(k),
                                                  frame->sensors[i]));
          !s) {
        return s;
      }
      ++out.counters.sensor_frames;
    }
    sensed.push_back(std::move(*frame));
    // Stale by message time: no Belief of the last `stale_after` keyframes.
    for (const sim::RobotScenario& r : scenario.robots) {
      const int last = newest.count(r.id) ? newest[r.id] : -1;
      if (k - last > live.stale_after && stale_now.insert(r.id).second) {
        out.counters.stale_since.try_emplace(r.id, k);
        std::fprintf(stderr,
                     "cobsp run: robot %u is stale: its newest belief is of keyframe %d, "
                     "keyframe %d is out\n",
                     r.id, last, k);
      }
    }
    if (side.progress) side.progress(k + 1, keyframes);
  }
  // The last Beliefs of the robots that are not stale.
  const int last_sent = static_cast<int>(sensed.size()) - 1;
  const auto tail_end = std::chrono::steady_clock::now() + live.tail;
  const auto caught_up = [&] {
    for (const sim::RobotScenario& r : scenario.robots) {
      if (stale_now.count(r.id)) continue;
      if (!newest.count(r.id) || newest[r.id] < last_sent) return false;
    }
    return true;
  };
  while (!caught_up() && std::chrono::steady_clock::now() < tail_end) {
    side.beliefs.wait_for_samples(1, 10ms);
    if (Status s = poll(); !s) return s.with_context("live, after the last keyframe");
  }
  // Records: every Belief that came, keyframe by keyframe.
  std::vector<std::uint32_t> arrived_so_far;
  for (const sim::SimulatedKeyframe& frame : sensed) {
    const int k = frame.truth.front().keyframe;
    for (std::size_t i = 0; i < n; ++i) {
      const auto it = held.find({static_cast<std::uint32_t>(k), scenario.robots[i].id});
      if (it == held.end()) {
        ++out.counters.beliefs_missing;
        continue;
      }
      record_belief(scenario, frame, i, it->second,
                    arrivals.count(k) ? arrivals[k] : std::vector<std::uint32_t>{}, out.run);
    }
  }
  return Status::ok();
}

Result<TeamRun> run_team_over_dds(const sim::Scenario& scenario, const sim::World& world,
                                  std::uint64_t seed, const sim::ClosedLoopOptions& options,
                                  const DdsTeamOptions& dds, const sim::Progress& progress) {
  if (Status s = options.validate(); !s) return s;
  if (Status s = dds.validate(); !s) return s;
  if (options.live && (dds.crash || dds.late_replica_at >= 0)) {
    return invalid_argument("team over DDS: live runs take no crash and no late replica (lockstep only)");
  }
  const std::string run_id = dds.run_id.empty() ? unique_run_id() : dds.run_id;
  auto topics = team_topics(run_id);
  if (!topics) return topics.status();
  const std::size_t n = scenario.robots.size();
  // The services, each with its own participant and replica.
  TeamNodes nodes;
  struct StopNodes {
    TeamNodes& nodes;
    ~StopNodes() { nodes.stop(); }
  } stop_nodes{nodes};
  if (Status s = dds.attach      ? Status::ok()
                 : dds.processes ? start_processes(scenario, seed, options, dds, run_id, nodes)
                                 : start_in_process(scenario, world, seed, options, dds, *topics,
                                                    nodes);
      !s) {
    return s.with_context("team over DDS");
  }
  // The simulator's side.
  auto sim_participant = participant(dds.sensors, dds, "cobsp-sensors");
  if (!sim_participant) return sim_participant.status();
  transport::Participant& p = **sim_participant;
  using transport::Topic;
  auto frames = p.create_publisher<msg::SensorFrame>(topics->sensors(),
                                                     Topic<msg::SensorFrame>::kProfile);
  if (!frames) return frames.status();
  auto beliefs = p.create_subscriber<msg::Belief>(topics->belief(), Topic<msg::Belief>::kProfile);
  if (!beliefs) return beliefs.status();
  // The truth on its own topic, for whoever evaluates (never a replica).
  auto truth = p.create_publisher<msg::GroundTruth>(topics->truth(),
                                                    Topic<msg::GroundTruth>::kProfile);
  if (!truth) return truth.status();
  auto decisions = p.create_subscriber<msg::TeamDecision>(topics->decisions(),
                                                          Topic<msg::TeamDecision>::kProfile);
  if (!decisions) return decisions.status();
  // Counted only: the batches every replica fuses, each (robot, seq) once;
  // copies (a restarted estimator's journal, repair answers) apart.
  auto batches = p.create_subscriber<msg::MeasurementBatch>(
      topics->measurements(), Topic<msg::MeasurementBatch>::kProfile, transport::Replays::kDeliver);
  if (!batches) return batches.status();
  std::set<std::pair<std::uint32_t, std::uint64_t>> batches_seen;
  long out_batches = 0, out_batch_copies = 0;
  std::map<std::uint32_t, long> copies_by_robot;
  std::map<std::uint32_t, int> batches_of_keyframe;  // distinct, per keyframe
  std::optional<std::chrono::steady_clock::time_point> crash_batches_seen;
  const auto count_batches = [&] {
    for (const msg::MeasurementBatch& b : batches->take()) {
      if (batches_seen.insert({b.robot_id, b.seq}).second) {
        ++out_batches;
        ++batches_of_keyframe[b.keyframe];
      } else {
        ++out_batch_copies;
        ++copies_by_robot[b.robot_id];
      }
    }
  };
  // Discovery before the first keyframe (the histories would cover a late
  // match; waiting makes the start deterministic).
  const auto discovered = [&] {
    return frames->matched_subscribers() >= static_cast<int>(n) &&
           beliefs->matched_publishers() >= static_cast<int>(n) &&
           decisions->matched_publishers() >= 1;
  };
  const auto discovery_deadline = std::chrono::steady_clock::now() + dds.keyframe_timeout;
  while (!discovered() && std::chrono::steady_clock::now() < discovery_deadline) {
    if (Status s = nodes.error(); !s) return s.with_context("team over DDS, starting");
    if (Status s = p.peer_error(); !s) return s.with_context("team over DDS, starting");
    std::this_thread::sleep_for(10ms);
  }
  if (!discovered()) {
    return Status(StatusCode::kUnavailable,
                  "team over DDS: the services did not discover each other (sensors matched " +
                      std::to_string(frames->matched_subscribers()) + " of " + std::to_string(n) +
                      " estimators)");
  }

  const double dt = 1.0 / scenario.imu.rate_hz;
  const double keyframe_period = scenario.imu_per_keyframe() * dt;
  const int replan_every =
      std::max(1, static_cast<int>(std::lround(options.replan_period / keyframe_period)));
  auto sensors =
      sim::SensorSimulator::create(scenario, world, seed, (replan_every + 2) * keyframe_period);
  if (!sensors) return sensors.status();
  TeamRun out;
  out.run.seed = seed;
  for (const sim::RobotScenario& r : scenario.robots) {
    sim::RobotPath path;
    path.robot = r.id;
    out.run.paths.push_back(path);
  }
  const auto start_time = std::chrono::steady_clock::now();
  const auto service_error = [&]() -> Status {
    if (Status s = p.peer_error(); !s) return s;
    return nodes.error();
  };
  // The end of a run, live or lockstep: CPU per node, the services
  // stopped, the last batches counted, the replays.
  const auto finish = [&] {
    out.counters.cpu_seconds = nodes.cpu_seconds();
    nodes.stop();
    count_batches();
    out.counters.batches = out_batches;
    out.counters.batches_replayed = out_batch_copies;
    out.counters.batch_copies = copies_by_robot;
    out.counters.beliefs_replayed = static_cast<long>(beliefs->stats().rejected_replay);
    out.counters.decisions_replayed = static_cast<long>(decisions->stats().rejected_replay);
    out.run.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  };
  if (options.live) {
    const LiveSide side{scenario,   dds,           keyframe_period, *sensors, *frames, *truth,
                        *beliefs,   *decisions,    count_batches,   service_error, progress};
    if (Status s = run_live(side, out); !s) return s;
    finish();
    return out;
  }
  std::map<std::pair<std::uint32_t, std::uint32_t>, msg::Belief> held_beliefs;  // (keyframe, robot)
  std::map<std::uint32_t, msg::TeamDecision> held_decisions;
  // It takes the batches written from its start on and rebuilds the rest
  // by repair alone (no durable history).
  struct LateReplica {
    std::unique_ptr<transport::Participant> participant;
    std::optional<ReplicaLink> link;
    std::optional<estimation::TeamReplica> replica;
    Status feed() {
      for (const msg::MeasurementBatch& b : link->take_batches()) {
        if (Status s = replica->offer(b); !s) return s;
      }
      auto fused = replica->advance();
      if (!fused) return fused.status();
      auto asked = link->repair(*replica, nullptr);
      return asked ? Status::ok() : asked.status();
    }
  };
  std::optional<LateReplica> late;
  std::uint64_t team_digest = 0;
  const int keyframes = scenario.keyframes();
  for (int k = 0; k < keyframes; ++k) {
    if (k == dds.late_replica_at) {
      auto lp = participant(dds.sensors, dds, "cobsp-late-replica");
      if (!lp) return lp.status();
      auto link = ReplicaLink::open(**lp, *topics, 0, "late replica",
                                    transport::QosProfile::kMeasurementLive);
      if (!link) return link.status();
      auto replica = estimation::TeamReplica::create(sim::team_replica_options(scenario, world, seed));
      if (!replica) return replica.status();
      late.emplace();
      late->participant = std::move(*lp);
      late->link.emplace(std::move(*link));
      late->replica.emplace(std::move(*replica));
    }
    if (late) {
      if (Status s = late->feed(); !s) return s.with_context("late replica");
    }
    auto frame = sensors->sense(k);
    if (!frame) return frame.status();
    if (Status s = publish_truth(*truth, *frame); !s) return s;
    const auto frames_out = std::chrono::steady_clock::now();
    std::vector<double> latency_k;  // this keyframe's beliefs
    for (std::size_t i = 0; i < n; ++i) {
      if (Status s = frames->write(to_message(scenario.robots[i].id, static_cast<std::uint64_t>(k),
                                              frame->sensors[i]));
          !s) {
        return s;
      }
      ++out.counters.sensor_frames;
    }
    const auto kf = static_cast<std::uint32_t>(k);
    // A crash and a restart (the team waits meanwhile).
    bool crash_due = dds.crash && dds.crash->keyframe == k;
    const auto crash = [&]() -> Status {
      crash_due = false;
      const std::size_t slot = [&] {
        if (dds.crash->robot == 0) return n;  // the planner, started last
        for (std::size_t i = 0; i < n; ++i) {
          if (scenario.robots[i].id == dds.crash->robot) return i;
        }
        return n + 1;
      }();
      if (slot > n) {
        return invalid_argument("crash: robot " + std::to_string(dds.crash->robot) +
                                " is not in the team");
      }
      out.counters.crashed_before_decision = !held_decisions.count(kf);
      nodes.processes[slot]->kill_now();
      std::this_thread::sleep_for(dds.crash->down);
      auto child = spawn(service_argv(scenario, seed, options, dds, run_id, dds.crash->robot));
      if (!child) return child.status();
      nodes.processes[slot] = std::move(*child);
      ++out.counters.restarts;
      return Status::ok();
    };
    if (crash_due && !dds.crash->after_batches) {
      if (Status s = crash(); !s) return s;
    }
    // Every robot's Belief and the decision for k.
    const auto deadline = std::chrono::steady_clock::now() + dds.keyframe_timeout;
    const auto complete = [&] {
      if (!held_decisions.count(kf)) return false;
      for (const sim::RobotScenario& r : scenario.robots) {
        if (!held_beliefs.count({kf, r.id})) return false;
      }
      return true;
    };
    while (!complete()) {
      if (Status s = service_error(); !s) return s.with_context("team over DDS, keyframe " + std::to_string(k));
      if (std::chrono::steady_clock::now() > deadline) {
        std::string missing;
        if (!held_decisions.count(kf)) missing += " the decision";
        for (const sim::RobotScenario& r : scenario.robots) {
          if (!held_beliefs.count({kf, r.id})) missing += " robot " + std::to_string(r.id) + "'s belief";
        }
        return Status(StatusCode::kUnavailable,
                      "team over DDS: keyframe " + std::to_string(k) + " unanswered after " +
                          std::to_string(dds.keyframe_timeout.count()) + " s:" + missing);
      }
      decisions->wait_for_samples(1, 2ms);
      for (msg::Belief& b : beliefs->take()) {
        ++out.counters.beliefs;
        if (b.keyframe == kf) {
          latency_k.push_back(std::chrono::duration<double, std::milli>(
                                  std::chrono::steady_clock::now() - frames_out)
                                  .count());
        }
        held_beliefs[{b.keyframe, b.robot_id}] = std::move(b);
      }
      count_batches();
      for (msg::TeamDecision& d : decisions->take()) {
        ++out.counters.decisions;
        held_decisions[d.keyframe] = std::move(d);
      }
      // Mid-plan: every robot's batch k is out (the planner has them and
      // decides), then `after`.
      if (crash_due && dds.crash->after_batches && batches_of_keyframe[kf] == static_cast<int>(n)) {
        if (!crash_batches_seen) crash_batches_seen = std::chrono::steady_clock::now();
        if (std::chrono::steady_clock::now() >= *crash_batches_seen + dds.crash->after) {
          if (Status s = crash(); !s) return s;
        }
      }
    }
    std::vector<msg::Belief> team;
    for (const sim::RobotScenario& r : scenario.robots) {
      team.push_back(held_beliefs.at({kf, r.id}));
      held_beliefs.erase({kf, r.id});
      if (team.back().digest != team.front().digest) {
        return Status(StatusCode::kInternal,
                      "team over DDS: replicas differ at keyframe " + std::to_string(k) +
                          ": robot " + std::to_string(team.front().robot_id) + "'s digest " +
                          std::to_string(team.front().digest) + ", robot " +
                          std::to_string(r.id) + "'s " + std::to_string(team.back().digest));
      }
    }
    team_digest = team.front().digest;
    const msg::TeamDecision decision = held_decisions.at(kf);
    held_decisions.erase(kf);
    auto& latency = out.counters.belief_latency_ms;
    latency.insert(latency.end(), latency_k.begin(), latency_k.end());
    if (decision.has_plan) {
      auto& planning = out.counters.belief_latency_planning_ms;
      planning.insert(planning.end(), latency_k.begin(), latency_k.end());
    }
    graph::Values estimate;
    Eigen::MatrixXd joint;
    from_beliefs(team, estimate, joint);
    sim::record_keyframe(*frame, estimate, joint, decision.arrived, out.run);
    for (const sim::RouteCommand& route : routes_of(decision)) {
      if (Status s = sensors->steer(route); !s) return s;
    }
    if (decision.has_plan) {
      auto plan = nlohmann::json::parse(decision.plan_record, nullptr, false);
      if (plan.is_discarded()) {
        return invalid_argument("team over DDS: the plan record of keyframe " +
                                std::to_string(k) + " is not JSON");
      }
      out.plans.push_back(std::move(plan));
    }
    if (progress) progress(k + 1, keyframes);
    if (decision.mission_over) break;
  }
  // The last keyframe's batches may trail its decision on their topic
  // (one batch per record).
  const auto expected = static_cast<long>(out.run.records.size());
  const auto batch_deadline = std::chrono::steady_clock::now() + 10s;
  while (out_batches < expected && std::chrono::steady_clock::now() < batch_deadline) {
    batches->wait_for_samples(1, 10ms);
    count_batches();
  }
  if (late) {
    // Its catch-up from the durable history: bounded by the keyframe timeout.
    const int done = static_cast<int>(out.run.records.size() / std::max<std::size_t>(n, 1));
    const auto late_deadline = std::chrono::steady_clock::now() + dds.keyframe_timeout;
    while (late->replica->keyframes_complete() < done &&
           std::chrono::steady_clock::now() < late_deadline) {
      late->link->wait_for_batches(10ms);
      if (Status s = late->feed(); !s) return s.with_context("late replica");
    }
    out.counters.late_replica_keyframes = late->replica->keyframes_complete();
    out.counters.late_replica_repair_requests = late->link->counters().requests;
    out.counters.late_replica_digest_equal = late->replica->digest() == team_digest;
  }
  if (Status s = service_error(); !s) return s;
  finish();
  return out;
}

}  // namespace cobsp::services
