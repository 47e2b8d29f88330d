// The team over DDS in one process (an estimator service per robot, the
// planner service, the sensor simulator, each with its own participant and
// replica), in lockstep, on each backend and mixed: the same records and
// plans as the in-memory closed loop, every replica's digest equal at every
// keyframe (checked by the runner), every batch and belief delivered.
#include "dds_team.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "sample_messages.hpp"
#include "team_services.hpp"
#include "team_status.hpp"

#include "cobsp_sim/report.hpp"

namespace cobsp::services {
namespace {

struct Case {
  const char* name;
  const char* backends;
};

class DdsTeam : public ::testing::TestWithParam<Case> {};

nlohmann::json without_wall_clock(nlohmann::json plan) {
  for (const char* k : {"seconds", "setup_seconds", "search_seconds"}) plan.erase(k);
  return plan;
}

struct Compared {
  sim::ClosedLoopResult memory;
  TeamRun team;
};

// E5's dark corridor for `duration` s, Expendable-MR re-planned every 10 s.
struct DarkCorridor {
  sim::Scenario scenario;
  sim::World world;
  sim::ClosedLoopOptions options;
  std::uint64_t seed = 0;
};
DarkCorridor dark_corridor(double duration) {
  auto base = sim::load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  EXPECT_TRUE(base) << base.status().to_string();
  DarkCorridor d;
  d.scenario = *sim::with_variant(*base, "dark_corridor");
  d.scenario.duration = duration;
  d.world = *sim::generate_world(d.scenario.world, d.scenario.seed);
  d.options = sim::closed_loop_options(d.scenario, planning::PlanningMethod::kExpendableMr);
  d.options.replan_period = 10.0;
  d.seed = sim::run_seed(d.scenario, 0);
  return d;
}

// `duration` s of it in memory and as a team over DDS (re-planned every
// `replan_period` s).
void run_both(DdsTeamOptions dds, Compared& out, double duration = 25.0,
              double replan_period = 10.0) {
  DarkCorridor d = dark_corridor(duration);
  d.options.replan_period = replan_period;
  const sim::Scenario& e5 = d.scenario;
  const sim::World& world = d.world;
  const sim::ClosedLoopOptions& options = d.options;
  const std::uint64_t seed = d.seed;
  auto memory = sim::run_closed_loop(e5, world, seed, options);
  ASSERT_TRUE(memory) << memory.status().to_string();
  dds.keyframe_timeout = std::chrono::seconds(120);
  auto team = run_team_over_dds(e5, world, seed, options, dds);
  ASSERT_TRUE(team) << team.status().to_string();
  out = {std::move(*memory), std::move(*team)};
}

void expect_equal(const Compared& c) {
  const sim::RunResult& a = c.memory.run;
  const sim::RunResult& b = c.team.run;
  ASSERT_EQ(a.records.size(), b.records.size());
  const long keyframes = static_cast<long>(a.records.size() / 2);
  EXPECT_EQ(c.team.counters.sensor_frames, 2 * keyframes);
  EXPECT_EQ(c.team.counters.batches, 2 * keyframes);
  EXPECT_EQ(c.team.counters.beliefs, 2 * keyframes);
  EXPECT_EQ(c.team.counters.decisions, keyframes);
  for (std::size_t i = 0; i < a.records.size(); ++i) {
    const sim::KeyframeRecord& x = a.records[i];
    const sim::KeyframeRecord& y = b.records[i];
    SCOPED_TRACE("robot " + std::to_string(x.robot) + " keyframe " + std::to_string(x.keyframe));
    EXPECT_TRUE(x.p_true == y.p_true && x.p_est == y.p_est && x.v_est == y.v_est);
    EXPECT_TRUE(x.P_position == y.P_position && x.P_bias == y.P_bias && x.P_drift == y.P_drift);
    EXPECT_TRUE(x.bias_est == y.bias_est && x.drift_est == y.drift_est);
    EXPECT_EQ(x.nees_position, y.nees_position);
    EXPECT_EQ(x.cross_position, y.cross_position);
    EXPECT_EQ(x.observations, y.observations);
    // The Belief's attitude is a quaternion: its rotation matrix differs
    // from the estimator's in the last bits.
    EXPECT_NEAR(x.rotation_error, y.rotation_error, 1e-14);
  }
  for (std::size_t r = 0; r < a.paths.size(); ++r) {
    EXPECT_EQ(a.paths[r].goal_keyframe, b.paths[r].goal_keyframe);
    EXPECT_EQ(a.paths[r].length, b.paths[r].length);
  }
  ASSERT_EQ(c.memory.plans.size(), c.team.plans.size());
  ASSERT_GE(c.team.plans.size(), 2u);
  for (std::size_t i = 0; i < c.team.plans.size(); ++i) {
    EXPECT_EQ(without_wall_clock(sim::plan_record_json(c.memory.plans[i])),
              without_wall_clock(c.team.plans[i]))
        << "plan " << i;
  }
}

TEST_P(DdsTeam, EqualsTheClosedLoop) {
  auto dds = dds_team_backends(GetParam().backends);
  ASSERT_TRUE(dds) << dds.status().to_string();
  dds->domain_id = 27;
  Compared c;
  run_both(*dds, c);
  if (HasFatalFailure()) return;
  expect_equal(c);
  EXPECT_EQ(c.team.counters.batches_replayed, 0);
}

INSTANTIATE_TEST_SUITE_P(Backends, DdsTeam,
                         ::testing::Values(Case{"fastdds", "fastdds"}, Case{"cyclone", "cyclone"},
                                           Case{"mixed", "mixed"}),
                         [](const auto& info) { return std::string(info.param.name); });

// An estimator process killed (SIGKILL) at keyframe 40 of 51 and
// restarted 10 s later: it restores its journal, republishes it (copies
// the receivers refuse), rebuilds its replica from the others' durable
// history, and the run ends as if nothing had happened.
TEST(DdsTeamRecovery, EstimatorKilledAndRestartedChangesNothing) {
  auto dds = dds_team_backends("cyclone");  // Fast DDS leaves shared memory behind a SIGKILL
  ASSERT_TRUE(dds);
  dds->domain_id = 28;
  dds->processes = true;
  dds->service_dir = COBSP_SERVICE_DIR;
  const std::filesystem::path journals =
      std::filesystem::temp_directory_path() / ("cobsp_journal_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(journals);
  std::filesystem::create_directories(journals);
  dds->journal_dir = journals.string();
  dds->crash = DdsTeamOptions::EstimatorCrash{2, 40, std::chrono::milliseconds(10000)};
  Compared c;
  run_both(*dds, c, 50.0);
  if (HasFatalFailure()) return;
  expect_equal(c);
  EXPECT_EQ(c.team.counters.restarts, 1);
  // What the journal held when it was killed: keyframes 0..39, maybe 40.
  auto journal = BatchJournal::read((journals / "robot_2.journal").string());
  ASSERT_TRUE(journal) << journal.status().to_string();
  EXPECT_EQ(journal->size(), c.memory.run.records.size() / 2);  // every keyframe, once
  // The copies of robot 2's batches the runner saw are its journal, sent
  // again (0..39, maybe 40). Copies of robot 1's are repair answers: under
  // load the restarted replica asks for what the durable history has not
  // brought within the grace (seen in CI: keyframes 11..38).
  EXPECT_GE(c.team.counters.batch_copies[2], 40);
  EXPECT_LE(c.team.counters.batch_copies[2], 41);
  // One batch per keyframe in order; those before the crash from the first
  // incarnation, those after it from the second (which the restarted
  // process, started with the same command line, took from its journal).
  for (std::size_t i = 0; i < journal->size(); ++i) {
    const msg::MeasurementBatch& b = (*journal)[i];
    EXPECT_EQ(b.seq, i);
    EXPECT_EQ(b.keyframe, i);
    if (b.keyframe <= 39) {
      EXPECT_EQ(b.incarnation, 0u) << i;
    }
    if (b.keyframe >= 41) {
      EXPECT_EQ(b.incarnation, 1u) << i;
    }
  }
  std::filesystem::remove_all(journals);
}

// The planner process killed while it plans at keyframe 20 (50 ms after
// the keyframe's batches are out, before its decision) and restarted 1 s
// later: it rebuilds its replica from the batches' durable history,
// decides every keyframe again (the runner refuses those it has as
// replays) and plans keyframe 20 anew; the run ends as if nothing had
// happened: the robots flew the last plan meanwhile (lockstep: the team
// waits).
TEST(DdsTeamRecovery, PlannerKilledAndRestartedChangesNothing) {
  auto dds = dds_team_backends("cyclone");
  ASSERT_TRUE(dds);
  dds->domain_id = 32;
  dds->processes = true;
  dds->service_dir = COBSP_SERVICE_DIR;
  dds->crash = DdsTeamOptions::EstimatorCrash{0, 20, std::chrono::milliseconds(1000), true,
                                               std::chrono::milliseconds(50)};
  Compared c;
  run_both(*dds, c);
  if (HasFatalFailure()) return;
  expect_equal(c);
  EXPECT_EQ(c.team.counters.restarts, 1);
  EXPECT_TRUE(c.team.counters.crashed_before_decision) << "the planner was not killed mid-plan";
  EXPECT_TRUE(c.memory.plans.size() >= 3 && c.memory.plans[2].keyframe == 20);
  // How many of its decisions 0..11 reach the runner again (refused as
  // replays) depends on timing: the decision topic keeps the last one.
  EXPECT_LE(c.team.counters.decisions_replayed, 20);
}

// A replica that joins at keyframe 100 of 111, without the batches'
// durable history (a volatile reader), rebuilds the whole graph by asking
// the team on the repair topic, and ends with the team's digest.
TEST(DdsTeamLateJoiner, ReachesTheTeamsDigestByRepair) {
  auto dds = dds_team_backends("mixed");
  ASSERT_TRUE(dds);
  dds->domain_id = 33;
  dds->late_replica_at = 100;
  Compared c;
  run_both(*dds, c, 110.0, 50.0);  // plans at 0, 50 and 100: the rest is estimation
  if (HasFatalFailure()) return;
  expect_equal(c);
  EXPECT_EQ(c.team.counters.late_replica_keyframes,
            static_cast<int>(c.memory.run.records.size() / 2));
  EXPECT_TRUE(c.team.counters.late_replica_digest_equal);
  EXPECT_GE(c.team.counters.late_replica_repair_requests, 2);  // both robots' keyframes 0..99
  // The answers reached every member, the runner too: copies it refused.
  EXPECT_GE(c.team.counters.batches_replayed, 2 * 100);
}

// Live, on the sensor clock (4x real time): robot 2's sensors go silent at
// keyframe 10. It is reported stale by message time (no belief newer than
// keyframe 9 once keyframe 13 is out), and robot 1's estimator goes on:
// its beliefs keep coming to the last keyframe. Nothing waits for robot 2.
TEST(DdsTeamLive, ASilentRobotIsReportedStaleAndTheOthersGoOn) {
  auto dds = dds_team_backends("fastdds");
  ASSERT_TRUE(dds);
  dds->domain_id = 38;
  dds->live.speed = 4.0;
  dds->live.silent_robot = 2;
  dds->live.silent_from = 10;
  dds->keyframe_timeout = std::chrono::seconds(60);
  DarkCorridor d = dark_corridor(30.0);
  d.options.live = true;
  const auto start = std::chrono::steady_clock::now();
  auto team = run_team_over_dds(d.scenario, d.world, d.seed, d.options, *dds);
  ASSERT_TRUE(team) << team.status().to_string();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const TeamRunCounters& c = team->counters;
  const int keyframes = d.scenario.keyframes();
  ASSERT_EQ(keyframes, 31);
  EXPECT_EQ(c.sensor_frames, keyframes + 10);  // robot 2's from keyframe 10 on are not sent
  ASSERT_EQ(c.stale_since.size(), 1u) << counters_json(c, team->run);
  ASSERT_TRUE(c.stale_since.count(2));
  EXPECT_EQ(c.stale_since.at(2), 13);
  int newest_1 = -1, newest_2 = -1, records_1 = 0;
  for (const sim::KeyframeRecord& r : team->run.records) {
    if (r.robot == 1) {
      newest_1 = std::max(newest_1, r.keyframe);
      ++records_1;
    } else {
      newest_2 = std::max(newest_2, r.keyframe);
    }
    EXPECT_TRUE(r.p_est.allFinite());
  }
  EXPECT_EQ(newest_1, keyframes - 1);  // robot 1 went on to the end
  EXPECT_GE(records_1, keyframes * 3 / 4);
  EXPECT_EQ(newest_2, 9);
  // The sensor clock set the pace, not the answers: 30 s of flight at 4x
  // (plus start-up and the tail).
  EXPECT_GE(wall, 30.0 / 4.0);
  std::printf("live: %.1f s wall, %s\n", wall, counters_json(c, team->run).dump().c_str());
}

// A node of an older build on the team's domain: the team does not start,
// and the error names it and both wire versions (services and runner alike
// refuse it; nothing is exchanged with it).
TEST(DdsTeamWireVersion, APeerOfAnotherVersionStopsTheTeamWithTheReason) {
  const DarkCorridor d = dark_corridor(10.0);
  for (const char* backends : {"fastdds", "mixed"}) {
    SCOPED_TRACE(backends);
    auto dds = dds_team_backends(backends);
    ASSERT_TRUE(dds);
    dds->domain_id = 34;
    dds->keyframe_timeout = std::chrono::seconds(60);
    transport::ParticipantOptions old;
    old.backend = transport::Backend::kCycloneDds;
    old.domain_id = 34;
    old.name = "cobsp-estimator-of-last-year";
    old.wire_version = transport::kWireVersion - 1;
    auto intruder = transport::Participant::create(old);
    ASSERT_TRUE(intruder) << intruder.status().to_string();
    auto team = run_team_over_dds(d.scenario, d.world, d.seed, d.options, *dds);
    ASSERT_FALSE(team);
    EXPECT_NE(team.status().message().find(
                  "participant 'cobsp-estimator-of-last-year' speaks cobsp wire version " +
                  std::to_string(transport::kWireVersion - 1)),
              std::string::npos)
        << team.status().to_string();
    EXPECT_GE((*intruder)->peer_stats().refused, 4u);  // 2 estimators, planner, sensors
  }
}

// `cobsp status` of a running team: its members, both robots' batches and
// beliefs, equal digests, the planner's decisions, nothing refused; and of a
// run nobody runs: no robot.
TEST(TeamStatus, SeesTheRunningTeam) {
  const DarkCorridor d = dark_corridor(40.0);
  auto dds = dds_team_backends("mixed");
  ASSERT_TRUE(dds);
  dds->domain_id = 36;
  dds->run_id = "status_check";
  std::atomic<int> keyframes{0};
  std::atomic<bool> finished{false}, observed{false};
  Result<TeamRun> team = Status(StatusCode::kInternal, "not run");
  std::thread runner([&] {
    // The team holds after keyframe 5 (lockstep: nothing moves while the
    // progress callback runs) until the observers are done: a fast machine
    // ran the whole 40 s before the echo began.
    team = run_team_over_dds(d.scenario, d.world, d.seed, d.options, *dds, [&](int done, int) {
      keyframes = done;
      for (int waited = 0; done == 6 && !observed && waited < 12000; ++waited) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    finished = true;
  });
  while (keyframes < 5 && !finished) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  TeamStatusOptions o;
  o.run_id = "status_check";
  o.participant.backend = transport::Backend::kFastDds;
  o.participant.domain_id = 36;
  // Longer than Fast DDS's 3 s announcement period: a participant whose
  // first announcements were missed (seen under CI's load: estimator 1 not
  // discovered within 1.5 s) is announced again within it.
  o.watch = std::chrono::milliseconds(5000);
  auto status = observe_team(o);
  TeamStatusOptions nobody = o;
  nobody.run_id = "nobody_runs_this";
  nobody.watch = std::chrono::milliseconds(300);
  auto empty = observe_team(nobody);
  // `cobsp echo measurements --robot 2 --count 3`: its durable history, in order.
  EchoOptions echo;
  echo.run_id = "status_check";
  echo.topic = "measurements";
  echo.robot = 2;
  echo.count = 3;
  echo.watch = std::chrono::milliseconds(20000);
  echo.participant = o.participant;
  std::vector<nlohmann::json> echoed;
  auto n_echoed = echo_topic(echo, [&](const nlohmann::json& j) { echoed.push_back(j); });
  // `cobsp echo truth --robot 1 --count 3`: the simulator's truth on its own
  // topic (checked below against what the run records as true).
  EchoOptions truth_echo = echo;
  truth_echo.topic = "truth";
  truth_echo.robot = 1;
  std::vector<nlohmann::json> truth;
  auto n_truth = echo_topic(truth_echo, [&](const nlohmann::json& j) { truth.push_back(j); });
  observed = true;
  runner.join();
  ASSERT_TRUE(n_echoed) << n_echoed.status().to_string();
  ASSERT_EQ(*n_echoed, 3);
  ASSERT_EQ(echoed.size(), 3u);
  for (std::size_t i = 0; i < echoed.size(); ++i) {
    EXPECT_EQ(echoed[i]["robot_id"], 2);
    EXPECT_EQ(echoed[i]["seq"], i);
    EXPECT_EQ(echoed[i]["keyframe"], i);
    EXPECT_EQ(echoed[i].contains("initial_state"), i == 0) << i;  // the prior mean, once
    EXPECT_EQ(echoed[i].contains("imu"), i > 0) << i;
  }
  EXPECT_EQ(echoed[1]["imu"]["covariance"].size(), 15u);
  EXPECT_EQ(echoed[1]["imu"]["covariance"][0].size(), 15u);
  EXPECT_GT(echoed[1]["observations"].size(), 0u);
  ASSERT_TRUE(n_truth) << n_truth.status().to_string();
  ASSERT_EQ(truth.size(), 3u);
  ASSERT_TRUE(team) << team.status().to_string();
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const sim::KeyframeRecord& r = team->run.records.at(2 * i);  // robot 1, keyframe i
    ASSERT_EQ(r.robot, 1u);
    EXPECT_EQ(truth[i]["keyframe"], i);
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(truth[i]["state"]["p_WB"][j].get<double>(), r.p_true(j)) << i;
    }
  }
  ASSERT_TRUE(status) << status.status().to_string();
  const nlohmann::json& s = *status;
  std::set<std::string> names;
  for (const auto& p : s["participants"]) names.insert(p["name"].get<std::string>());
  for (const char* n : {"cobsp-estimator-1", "cobsp-estimator-2", "cobsp-planner", "cobsp-sensors"}) {
    EXPECT_TRUE(names.count(n)) << n << " " << s["participants"];
  }
  EXPECT_EQ(s["participants_refused"], 0);
  ASSERT_EQ(s["robots"].size(), 2u) << s.dump(1);
  for (const auto& r : s["robots"]) {
    EXPECT_GE(r["batches"].get<int>(), 5) << r;  // the durable history from keyframe 0
    EXPECT_GE(r["last_batch_keyframe"].get<int>(), 4) << r;
    EXPECT_EQ(r["last_seq"], r["last_batch_keyframe"]) << r;  // one batch per keyframe
    EXPECT_GE(r["beliefs"].get<int>(), 1) << r;
    EXPECT_EQ(r["incarnation"], 0) << r;
  }
  EXPECT_GE(s["digests_compared_at_keyframe"].get<int>(), 4);
  EXPECT_TRUE(s["digests_equal"].get<bool>()) << s.dump(1);
  EXPECT_GE(s["planner"]["decisions"].get<int>(), 1);
  for (const char* t : {"measurements", "belief", "decisions"}) {
    EXPECT_EQ(s["refused_samples"][t]["malformed"], 0) << t;
  }
  ASSERT_TRUE(empty);
  EXPECT_TRUE((*empty)["robots"].empty());
}

TEST(BatchJournal, KeepsBatchesDropsATornEndRefusesCorruption) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("cobsp_journal_unit_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "robot_1.journal").string();
  std::vector<msg::MeasurementBatch> written;
  {
    auto j = BatchJournal::open(path);
    ASSERT_TRUE(j) << j.status().to_string();
    for (std::uint64_t seq = 0; seq < 3; ++seq) {
      written.push_back(testing::make_batch(1, seq, testing::SampleSize::kTypical));
      ASSERT_TRUE(j->append(written.back()));
    }
  }
  int torn = -1;
  auto back = BatchJournal::read(path, &torn);
  ASSERT_TRUE(back) << back.status().to_string();
  EXPECT_EQ(*back, written);
  EXPECT_EQ(torn, 0);
  // A crash in the middle of a record: the whole records stay.
  { std::ofstream(path, std::ios::app | std::ios::binary) << "\x10\x00\x00"; }
  back = BatchJournal::read(path, &torn);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->size(), 3u);
  EXPECT_EQ(torn, 1);
  // A record whose bytes are not a batch (a flag byte of 7) is an error.
  std::string all;
  {
    std::ifstream in(path, std::ios::binary);
    all.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::size_t first_flag = sizeof(std::uint64_t) + 4 + 4 + 8 + 4 + 8;  // has_initial_state
  all[first_flag] = 7;
  { std::ofstream(path, std::ios::binary | std::ios::trunc) << all; }
  auto refused = BatchJournal::read(path);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("record 0 at byte 0"), std::string::npos)
      << refused.status().message();
  EXPECT_TRUE(BatchJournal::read((dir / "none.journal").string())->empty());  // a first start
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cobsp::services
