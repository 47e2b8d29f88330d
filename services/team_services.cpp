#include "team_services.hpp"

#include <fcntl.h>
#include <pthread.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "cobsp_sim/report.hpp"
#include "msg/digest.hpp"
#include "transport/topics.hpp"

namespace cobsp::services {

using namespace std::chrono_literals;

namespace {

// A batch to a node's replica (an estimator's or the planner's): refused
// input (the replica counts it) is said and the node goes on; a failed
// fusion is the service's error.
template <class Node>
Status offer_batch(Node& node, const msg::MeasurementBatch& b, const std::string& who,
                   ServiceCounters& counters) {
  ++counters.batches_in;
  const long refused = node.replica().counters().refused;
  const Status s = node.on_batch(b);
  if (s) return s;
  if (node.replica().counters().refused == refused) return s.with_context(who);
  if (++counters.batches_refused <= 10) {
    std::fprintf(stderr, "cobsp: %s: %s\n", who.c_str(), s.to_string().c_str());
  }
  return Status::ok();
}

}  // namespace

Result<TeamTopics> team_topics(const std::string& run_id) {
  const bool ok = !run_id.empty() && run_id.size() <= 64 &&
                  run_id.find_first_not_of(
                      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                      "0123456789_-") == std::string::npos;
  if (!ok) {
    return invalid_argument("run id '" + run_id + "' must be 1..64 letters, digits, '_' or '-'");
  }
  return TeamTopics{"cobsp/" + run_id + "/"};
}

msg::SensorFrame to_message(std::uint32_t robot, std::uint64_t seq,
                            const estimation::RobotSensorInput& in) {
  msg::SensorFrame f;
  f.robot_id = robot;
  f.seq = seq;
  f.keyframe = static_cast<std::uint32_t>(in.keyframe);
  f.stamp = in.stamp;
  if (in.initial_state) {
    f.has_initial_state = true;
    f.initial_state.R_WB = in.initial_state->R_WB;
    f.initial_state.p_WB = in.initial_state->p_WB;
    f.initial_state.v_WB = in.initial_state->v_WB;
  }
  for (const auto& s : in.imu) f.imu.push_back({s(6), s.head<3>(), s.segment<3>(3)});
  for (const auto& o : in.observations) f.observations.push_back({o.landmark_id, o.uv});
  for (const auto& m : in.mutual) f.mutual.push_back({m.other_robot, m.p_AB, m.R_AB, m.sigmas});
  return f;
}

estimation::RobotSensorInput from_message(const msg::SensorFrame& f) {
  estimation::RobotSensorInput in;
  in.keyframe = static_cast<int>(f.keyframe);
  in.stamp = f.stamp;
  if (f.has_initial_state) {
    geometry::NavState x0;
    x0.R_WB = f.initial_state.R_WB;
    x0.p_WB = f.initial_state.p_WB;
    x0.v_WB = f.initial_state.v_WB;
    in.initial_state = x0;
  }
  for (const msg::ImuIncrement& s : f.imu) {
    Eigen::Matrix<double, 7, 1> v;
    v << s.specific_force_B, s.angular_rate_B, s.dt;
    in.imu.push_back(v);
  }
  for (const msg::LandmarkObservation& o : f.observations) {
    in.observations.push_back({o.landmark_id, o.uv});
  }
  for (const msg::MutualObservation& m : f.mutual) {
    in.mutual.push_back({m.other_robot_id, m.p_AB, m.R_AB, m.sigmas});
  }
  return in;
}

msg::TeamDecision to_message(const sim::PlannerOutput& out, std::uint64_t seq,
                             const std::string& plan_record) {
  msg::TeamDecision d;
  d.seq = seq;
  d.keyframe = static_cast<std::uint32_t>(out.keyframe);
  d.arrived = out.arrived;
  for (const sim::RouteCommand& r : out.routes) {
    d.routes.push_back(
        {r.robot, static_cast<std::uint32_t>(r.keyframe), r.waypoints, r.p_estimate});
  }
  d.mission_over = out.mission_over;
  d.has_plan = !plan_record.empty();
  d.plan_record = plan_record;
  return d;
}

std::vector<sim::RouteCommand> routes_of(const msg::TeamDecision& d) {
  std::vector<sim::RouteCommand> out;
  for (const msg::RouteCommand& r : d.routes) {
    out.push_back({r.robot_id, static_cast<int>(r.keyframe), r.waypoints, r.p_estimate});
  }
  return out;
}

Result<BatchJournal> BatchJournal::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Status(StatusCode::kUnavailable,
                  "journal " + path + ": cannot open: " + std::strerror(errno));
  }
  return BatchJournal(path, fd);
}

BatchJournal::~BatchJournal() {
  if (fd_ >= 0) ::close(fd_);
}

Status BatchJournal::append(const msg::MeasurementBatch& batch) {
  const std::string bytes = msg::encode(batch);
  const std::uint64_t n = bytes.size();
  std::string record(reinterpret_cast<const char*>(&n), sizeof n);
  record += bytes;
  for (std::size_t done = 0; done < record.size();) {
    const ssize_t w = ::write(fd_, record.data() + done, record.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      return Status(StatusCode::kUnavailable,
                    "journal " + path_ + ": cannot write: " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fdatasync(fd_) != 0) {
    return Status(StatusCode::kUnavailable,
                  "journal " + path_ + ": cannot flush: " + std::strerror(errno));
  }
  return Status::ok();
}

Result<std::vector<msg::MeasurementBatch>> BatchJournal::read(const std::string& path, int* torn) {
  std::vector<msg::MeasurementBatch> out;
  std::ifstream in(path, std::ios::binary);
  if (!in) return out;  // no journal: a first start
  std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t at = 0;
  while (at < all.size()) {
    std::uint64_t n = 0;
    if (all.size() - at < sizeof n) break;  // torn length
    std::memcpy(&n, all.data() + at, sizeof n);
    if (all.size() - at - sizeof n < n) break;  // torn record
    auto b = msg::decode(std::string_view(all).substr(at + sizeof n, n));
    if (!b) {
      return b.status().with_context("journal " + path + ", record " + std::to_string(out.size()) +
                                     " at byte " + std::to_string(at));
    }
    out.push_back(std::move(*b));
    at += sizeof n + n;
  }
  if (torn != nullptr) *torn = at < all.size() ? 1 : 0;
  return out;
}

Result<ReplicaLink> ReplicaLink::open(transport::Participant& p, const TeamTopics& topics,
                                      std::uint32_t own_robot, const std::string& requester,
                                      transport::QosProfile batch_profile) {
  using transport::Topic;
  auto batches = p.create_subscriber<msg::MeasurementBatch>(topics.measurements(), batch_profile,
                                                            transport::Replays::kDeliver);
  if (!batches) return batches.status();
  auto in =
      p.create_subscriber<msg::RepairRequest>(topics.repair(), Topic<msg::RepairRequest>::kProfile);
  if (!in) return in.status();
  auto out =
      p.create_publisher<msg::RepairRequest>(topics.repair(), Topic<msg::RepairRequest>::kProfile);
  if (!out) return out.status();
  auto repair =
      estimation::ReplicaRepair::create(own_robot, estimation::random_requester_id(), requester);
  if (!repair) return repair.status();
  return ReplicaLink(std::move(*batches), std::move(*in), std::move(*out), std::move(*repair));
}

Result<bool> ReplicaLink::repair(const estimation::TeamReplica& replica,
                                 transport::Publisher<msg::MeasurementBatch>* answers) {
  bool sent = false;
  for (const msg::RepairRequest& q : requests_in_->take()) {
    if (answers == nullptr) continue;
    for (const msg::MeasurementBatch& b : repair_.answer(replica, q)) {
      if (Status s = answers->write(b); !s) return s.with_context("answering " + q.requester);
      sent = true;
    }
  }
  for (const msg::RepairRequest& q : repair_.due(replica, std::chrono::steady_clock::now())) {
    if (Status s = requests_out_->write(q); !s) return s.with_context("asking for a repair");
    if (q.attempt <= 1 || q.attempt % 10 == 0) {  // a long wait: said now and then
      std::fprintf(stderr, "cobsp: %s asks for robot %u's keyframes %u..%u (attempt %u)\n",
                   q.requester.c_str(), q.robot_id, q.first_keyframe, q.last_keyframe, q.attempt);
    }
    sent = true;
  }
  return sent;
}

Service::~Service() { stop(); }

void Service::start() {
  worker_ = std::thread([this] { run(); });
}

void Service::stop() {
  stop_ = true;
  if (worker_.joinable()) worker_.join();
}

Status Service::error() const {
  std::lock_guard lock(error_mutex_);
  return error_;
}

double Service::cpu_seconds() const {
  clockid_t clock;
  timespec t{};
  if (!worker_.joinable() ||
      pthread_getcpuclockid(const_cast<std::thread&>(worker_).native_handle(), &clock) != 0 ||
      clock_gettime(clock, &t) != 0) {
    return 0.0;
  }
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

ServiceCounters Service::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

void Service::run() {
  while (!stop_) {
    auto progressed = step();
    if (!progressed) {
      std::lock_guard lock(error_mutex_);
      error_ = progressed.status();
      return;
    }
    if (!*progressed) wait_for_input();
  }
}

Result<std::unique_ptr<EstimatorService>> EstimatorService::start(
    std::unique_ptr<transport::Participant> participant, const TeamTopics& topics,
    std::uint32_t robot, estimation::TeamReplicaOptions team, const std::string& journal_path,
    std::uint32_t incarnation) {
  std::vector<msg::MeasurementBatch> journaled;
  if (!journal_path.empty()) {
    auto held = BatchJournal::read(journal_path);
    if (!held) return held.status();
    journaled = std::move(*held);
  }
  // A restart is a new incarnation even when nobody counted the starts (a
  // unit's Restart=): one after the journal's last.
  if (!journaled.empty()) incarnation = std::max(incarnation, journaled.back().incarnation + 1);
  auto node = estimation::RobotEstimator::create(robot, std::move(team), incarnation);
  if (!node) return node.status();
  std::unique_ptr<EstimatorService> s(
      new EstimatorService(std::move(participant), std::move(*node)));
  if (!journal_path.empty()) {
    if (Status st = s->node_.restore(journaled); !st) return st;
    auto journal = BatchJournal::open(journal_path);
    if (!journal) return journal.status();
    s->journal_.emplace(std::move(*journal));
  }
  transport::Participant& p = *s->participant_;
  using transport::Topic;
  auto sensors =
      p.create_subscriber<msg::SensorFrame>(topics.sensors(), Topic<msg::SensorFrame>::kProfile);
  if (!sensors) return sensors.status();
  auto link = ReplicaLink::open(p, topics, robot, "estimator of robot " + std::to_string(robot));
  if (!link) return link.status();
  auto out = p.create_publisher<msg::MeasurementBatch>(topics.measurements(),
                                                       Topic<msg::MeasurementBatch>::kProfile);
  if (!out) return out.status();
  auto beliefs = p.create_publisher<msg::Belief>(topics.belief(), Topic<msg::Belief>::kProfile);
  if (!beliefs) return beliefs.status();
  s->sensors_.emplace(std::move(*sensors));
  s->link_.emplace(std::move(*link));
  s->batches_out_.emplace(std::move(*out));
  s->beliefs_.emplace(std::move(*beliefs));
  // A restart: what it had published goes out again (receivers count the
  // duplicates; a replica that missed one gets it).
  for (const msg::MeasurementBatch& b : journaled) {
    if (Status st = s->batches_out_->write(b); !st) return st;
    ++s->counters_.republished;
  }
  s->Service::start();
  return s;
}

std::uint64_t EstimatorService::digest() const {
  std::lock_guard lock(mutex_);
  return node_.replica().digest();
}

Result<bool> EstimatorService::step() {
  // A peer of another wire version: the team cannot run with it.
  if (Status s = participant_->peer_error(); !s) return s;
  auto frames = sensors_->take();
  auto batches = link_->take_batches();
  std::lock_guard lock(mutex_);
  const std::string who = "estimator of robot " + std::to_string(node_.robot());
  bool progressed = !frames.empty() || !batches.empty();
  for (const msg::SensorFrame& f : frames) {
    if (f.robot_id != node_.robot()) continue;  // another robot's sensors
    ++counters_.sensor_frames;
    if (Status s = node_.on_sensors(from_message(f)); !s) return s.with_context(who);
  }
  for (const msg::MeasurementBatch& b : batches) {
    if (Status s = offer_batch(node_, b, who, counters_); !s) return s;
  }
  while (true) {
    auto mine = node_.poll();
    if (!mine) return mine.status().with_context(who);
    if (!mine->has_value()) break;
    if (journal_) {
      if (Status s = journal_->append(**mine); !s) return s.with_context(who);
    }
    if (Status s = batches_out_->write(**mine); !s) return s.with_context(who);
    ++counters_.batches_out;
    progressed = true;
  }
  auto repaired = link_->repair(node_.replica(), &*batches_out_);
  if (!repaired) return repaired.status().with_context(who);
  progressed = progressed || *repaired;
  counters_.repair = link_->counters();
  // The newest belief (after a restart's catch-up, only the last keyframe's).
  if (beliefs_published_ < node_.belief_keyframes()) {
    auto belief = node_.belief();
    if (!belief) return belief.status().with_context(who);
    if (Status s = beliefs_->write(*belief); !s) return s.with_context(who);
    beliefs_published_ = node_.belief_keyframes();
    ++counters_.beliefs_out;
    progressed = true;
  }
  return progressed;
}

void EstimatorService::wait_for_input() {
  if (!link_->wait_for_batches(1ms)) sensors_->wait_for_samples(1, 1ms);
}

Result<std::unique_ptr<PlannerService>> PlannerService::start(
    std::unique_ptr<transport::Participant> participant, const TeamTopics& topics,
    const sim::Scenario& scenario, const sim::World& world, std::uint64_t seed,
    const sim::ClosedLoopOptions& options) {
  auto node = sim::Planner::create(scenario, world, seed, options);
  if (!node) return node.status();
  std::unique_ptr<PlannerService> s(new PlannerService(std::move(participant), std::move(*node)));
  transport::Participant& p = *s->participant_;
  using transport::Topic;
  auto link = ReplicaLink::open(p, topics, 0, "planner");
  if (!link) return link.status();
  auto out =
      p.create_publisher<msg::TeamDecision>(topics.decisions(), Topic<msg::TeamDecision>::kProfile);
  if (!out) return out.status();
  s->link_.emplace(std::move(*link));
  s->decisions_.emplace(std::move(*out));
  s->Service::start();
  return s;
}

Result<bool> PlannerService::step() {
  if (Status s = participant_->peer_error(); !s) return s;
  auto batches = link_->take_batches();
  std::lock_guard lock(mutex_);
  auto repaired = link_->repair(node_.replica(), nullptr);
  if (!repaired) return repaired.status().with_context("planner");
  counters_.repair = link_->counters();
  if (batches.empty()) return *repaired;
  for (const msg::MeasurementBatch& b : batches) {
    if (Status s = offer_batch(node_, b, "planner", counters_); !s) return s;
    // Decide as soon as a keyframe is complete (lockstep: before the next).
    while (decided_ < node_.replica().keyframes_complete()) {
      auto out = node_.decide(decided_);
      if (!out) return out.status().with_context("planner");
      const std::string record = out->plan ? sim::plan_record_json(*out->plan).dump() : "";
      if (Status s =
              decisions_->write(to_message(*out, static_cast<std::uint64_t>(decided_), record));
          !s) {
        return s.with_context("planner");
      }
      ++decided_;
      ++counters_.decisions_out;
    }
  }
  return true;
}

void PlannerService::wait_for_input() { link_->wait_for_batches(1ms); }

}  // namespace cobsp::services
