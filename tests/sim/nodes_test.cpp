// The nodes of the team (sensor simulator, robot estimators, replicas):
// replicas fed MeasurementBatches in lockstep hold the same graph as a team
// estimator fed the raw sensors directly (the closed loop before it was
// split into nodes), bit for bit, in incremental and batch mode; whatever
// order the batches arrive in; and a replica refuses what it must refuse
// without changing what it holds.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cobsp_sim/passive_run.hpp"
#include "cobsp_sim/planner.hpp"
#include "cobsp_sim/sensor_simulator.hpp"
#include "estimation/replica_repair.hpp"
#include "msg/digest.hpp"
#include "same_values.hpp"

namespace cobsp::sim {
namespace {

using estimation::RobotEstimator;
using estimation::TeamReplica;
using graph::Key;
using testing::expect_same_estimate;

struct Loaded {
  Scenario scenario;
  World world;
};

// E4's robots beside each other (shared landmarks, mutual observations),
// shortened.
Loaded highest_correlation(double duration) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e4_indirect_cooperation.json");
  EXPECT_TRUE(base) << base.status().to_string();
  Loaded l{*with_variant(*base, "highest_correlation"), {}};
  l.scenario.duration = duration;
  l.world = *generate_world(l.scenario.world, l.scenario.seed);
  return l;
}

// The raw path: what the closed loop did before its split into nodes.
Status feed_raw(estimation::TeamEstimator& team, const Scenario& scenario,
                const SimulatedKeyframe& frame, int k) {
  for (std::size_t i = 0; i < frame.sensors.size(); ++i) {
    const estimation::RobotSensorInput& in = frame.sensors[i];
    const estimation::RobotOptions o = robot_options(scenario, scenario.robots[i]);
    Status s;
    if (k == 0) {
      s = team.add_robot(o, *in.initial_state, in.observations);
    } else {
      for (const auto& v : in.imu) {
        if (s) s = team.feed_imu(o.robot, v.head<3>(), v.segment<3>(3), v(6));
      }
      if (s) s = team.add_keyframe(o.robot, in.observations);
    }
    if (!s) return s;
  }
  for (std::size_t i = 0; i < frame.sensors.size(); ++i) {
    for (const estimation::MutualObservation& m : frame.sensors[i].mutual) {
      if (Status s = team.add_relative_pose(scenario.robots[i].id, m.other_robot, m.p_AB, m.R_AB,
                                            m.sigmas);
          !s) {
        return s;
      }
    }
  }
  return scenario.estimator.incremental ? Status::ok() : team.solve_keyframe(k);
}

struct Team {
  std::vector<RobotEstimator> estimators;
  TeamReplica observer;  // a replica that only listens, batches in reverse team order
  std::vector<msg::MeasurementBatch> log;
};

Team make_team(const Scenario& scenario, const World& world, std::uint64_t seed) {
  std::vector<RobotEstimator> estimators;
  for (const RobotScenario& r : scenario.robots) {
    auto e = RobotEstimator::create(r.id, team_replica_options(scenario, world, seed));
    EXPECT_TRUE(e) << e.status().to_string();
    estimators.push_back(std::move(*e));
  }
  auto observer = TeamReplica::create(team_replica_options(scenario, world, seed));
  EXPECT_TRUE(observer) << observer.status().to_string();
  return {std::move(estimators), std::move(*observer), {}};
}

// One keyframe in lockstep; the observer gets the keyframe's batches last
// robot first, so it has to hold them until their turn.
void lockstep(Team& team, const SimulatedKeyframe& frame) {
  for (std::size_t i = 0; i < team.estimators.size(); ++i) {
    ASSERT_TRUE(team.estimators[i].on_sensors(frame.sensors[i]));
  }
  std::vector<msg::MeasurementBatch> batches;
  for (std::size_t i = 0; i < team.estimators.size(); ++i) {
    auto b = team.estimators[i].poll();
    ASSERT_TRUE(b) << b.status().to_string();
    ASSERT_TRUE(b->has_value()) << "robot " << team.estimators[i].robot() << " made no batch";
    for (std::size_t j = 0; j < team.estimators.size(); ++j) {
      if (j == i) continue;
      const Status s = team.estimators[j].on_batch(**b);
      ASSERT_TRUE(s) << s.to_string();
    }
    batches.push_back(**b);
    // Not its turn twice.
    auto again = team.estimators[i].poll();
    ASSERT_TRUE(again);
    EXPECT_FALSE(again->has_value());
  }
  for (auto it = batches.rbegin(); it != batches.rend(); ++it) {
    ASSERT_TRUE(team.observer.offer(*it));
    auto fused = team.observer.advance();
    ASSERT_TRUE(fused) << fused.status().to_string();
    EXPECT_EQ(*fused, it == std::prev(batches.rend()) ? static_cast<int>(batches.size()) : 0);
  }
  team.log.insert(team.log.end(), batches.begin(), batches.end());
}

class NodesEqualRawTeam : public ::testing::TestWithParam<bool> {};

TEST_P(NodesEqualRawTeam, BitForBitAtEveryKeyframe) {
  Loaded l = highest_correlation(GetParam() ? 40.0 : 15.0);
  l.scenario.estimator.incremental = GetParam();
  const std::uint64_t seed = run_seed(l.scenario, 0);
  auto sim = SensorSimulator::create(l.scenario, l.world, seed, 12.0);
  ASSERT_TRUE(sim) << sim.status().to_string();
  estimation::SmootherOptions smoother;
  smoother.incremental = l.scenario.estimator.incremental;
  smoother.incremental_options = l.scenario.estimator.incremental_options;
  estimation::TeamEstimator raw(smoother, l.world.estimator_map(seed));
  Team team = make_team(l.scenario, l.world, seed);
  int mutual = 0;
  for (int k = 0; k < l.scenario.keyframes(); ++k) {
    auto frame = sim->sense(k);
    ASSERT_TRUE(frame) << frame.status().to_string();
    for (const auto& s : frame->sensors) mutual += static_cast<int>(s.mutual.size());
    ASSERT_TRUE(feed_raw(raw, l.scenario, *frame, k));
    lockstep(team, *frame);
    if (HasFatalFailure()) return;
    const std::string at = "keyframe " + std::to_string(k);
    for (const RobotEstimator& e : team.estimators) {
      EXPECT_EQ(e.replica().digest(), team.observer.digest()) << at;
      EXPECT_EQ(e.replica().keyframes_complete(), k + 1) << at;
    }
    expect_same_estimate(raw.estimate(), team.estimators[0].replica().estimator().estimate(),
                         at + ", robot 1's replica");
    expect_same_estimate(raw.estimate(), team.observer.estimator().estimate(), at + ", observer");
    if (HasFailure()) return;
  }
  EXPECT_GT(mutual, 10);  // the relative poses were exercised
  // The joint marginal too, and the belief built from it.
  const int last = l.scenario.keyframes() - 1;
  const std::vector<Key> keys{Key::nav_state(1, last), Key::calibration(1, last),
                              Key::nav_state(2, last), Key::calibration(2, last)};
  auto a = raw.joint_marginal(keys);
  auto b = team.estimators[1].replica().estimator().joint_marginal(keys);
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(*a == *b);
  auto belief = team.estimators[1].belief();
  ASSERT_TRUE(belief) << belief.status().to_string();
  EXPECT_EQ(belief->robot_id, 2u);
  EXPECT_EQ(belief->keyframe, static_cast<std::uint32_t>(last));
  // Blocks of the team-order marginal, bit for bit.
  EXPECT_TRUE(Eigen::MatrixXd(belief->covariance) == a->block(15, 15, 15, 15));
  ASSERT_EQ(belief->cross.size(), 1u);
  EXPECT_EQ(belief->cross[0].other_robot_id, 1u);
  EXPECT_TRUE(Eigen::MatrixXd(belief->cross[0].block) == a->block(15, 0, 15, 15));
  EXPECT_EQ(belief->stamp, team.log.back().stamp);  // robot 2's last batch
  EXPECT_EQ(belief->digest, team.observer.digest());
  if (!GetParam()) {
    // Batch mode sends the raw samples (its re-integration needs them).
    EXPECT_FALSE(team.log.back().raw_imu.empty());
  } else {
    EXPECT_TRUE(team.log.back().raw_imu.empty());
  }
}

INSTANTIATE_TEST_SUITE_P(Smoothers, NodesEqualRawTeam, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "incremental" : "batch"; });

TEST(TeamReplica, RefusesWhatItMustAndKeepsWhatItHolds) {
  Loaded l = highest_correlation(4.0);
  const std::uint64_t seed = run_seed(l.scenario, 0);
  auto sim = SensorSimulator::create(l.scenario, l.world, seed, 12.0);
  ASSERT_TRUE(sim);
  Team team = make_team(l.scenario, l.world, seed);
  for (int k = 0; k < 3; ++k) {
    lockstep(team, *sim->sense(k));
    if (HasFatalFailure()) return;
  }
  TeamReplica& r = team.observer;
  const std::uint64_t digest = r.digest();
  const long fused = r.counters().fused;
  ASSERT_EQ(fused, 6);
  const auto expect_refused = [&](const msg::MeasurementBatch& b, const std::string& why) {
    const long refused = r.counters().refused;
    const Status s = r.offer(b);
    EXPECT_FALSE(s) << why;
    EXPECT_NE(s.message().find(why), std::string::npos) << s.message();
    EXPECT_EQ(r.counters().refused, refused + 1) << why;
    auto advanced = r.advance();
    ASSERT_TRUE(advanced);
    EXPECT_EQ(*advanced, 0);
    EXPECT_EQ(r.digest(), digest) << why;
  };
  // A replay of a fused batch: a counted duplicate, nothing changes.
  ASSERT_TRUE(r.offer(team.log[2]));
  EXPECT_EQ(r.counters().duplicates, 1);
  EXPECT_EQ(r.digest(), digest);
  // Different content under a (robot, seq) already held.
  msg::MeasurementBatch b = team.log[2];
  b.observations.at(0).uv.x() += 1.0;
  expect_refused(b, "a different batch with this robot and seq is already held");
  // A new seq for a keyframe already fused.
  b.seq = 100;
  expect_refused(b, "this robot's keyframe was fused already");
  // A second batch for a keyframe still waiting.
  b = team.log[4];
  b.seq = 50;
  b.keyframe = 5;
  ASSERT_TRUE(r.offer(b));
  b.seq = 51;
  expect_refused(b, "another batch of this robot's keyframe is waiting to be fused");
  // Malformed and hostile fields.
  b = team.log[4];  // robot 1, keyframe 2
  b.seq = 101;
  b.keyframe = 3;
  b.imu.delta_p.x() = std::numeric_limits<double>::quiet_NaN();
  expect_refused(b, "imu.delta_p(0,0) is not finite");
  b = team.log[4];
  b.seq = 101;
  b.keyframe = 3;
  b.imu.covariance(0, 0) = -1.0;
  expect_refused(b, "imu.covariance is not positive semi-definite");
  b.imu.covariance.setZero();  // semi-definite, so valid as a message, yet no noise model
  expect_refused(b, "imu.covariance cannot weigh an IMU factor");
  b = team.log[4];
  b.robot_id = 9;
  expect_refused(b, "robot 9 is not in the team");
  // Still due: robot 1's keyframe 3.
  EXPECT_EQ(r.robot_due(), 1u);
  EXPECT_EQ(r.keyframe_due(), 3);
  EXPECT_EQ(r.counters().fused, fused);
}

// A replica that missed batches asks for exactly those; holders answer
// (the robot's own estimator first, every holder on a retry); fed the
// answers it reaches the team's digest, and then asks for nothing.
TEST(ReplicaRepair, AsksForWhatItMissesAndHoldersAnswer) {
  using estimation::ReplicaRepair;
  using namespace std::chrono_literals;
  Loaded l = highest_correlation(4.0);
  const std::uint64_t seed = run_seed(l.scenario, 0);
  auto sim = SensorSimulator::create(l.scenario, l.world, seed, 12.0);
  ASSERT_TRUE(sim);
  Team team = make_team(l.scenario, l.world, seed);
  constexpr int kKeyframes = 6;
  for (int k = 0; k < kKeyframes; ++k) {
    lockstep(team, *sim->sense(k));
    if (HasFatalFailure()) return;
  }
  ASSERT_EQ(team.log.size(), 2u * kKeyframes);
  const std::uint32_t r1 = team.estimators[0].robot(), r2 = team.estimators[1].robot();
  // A late joiner: only keyframe 5's batches, and robot 2's keyframe 3
  // from an earlier repair.
  auto late = TeamReplica::create(team_replica_options(l.scenario, l.world, seed));
  ASSERT_TRUE(late);
  for (const msg::MeasurementBatch& b : team.log) {
    if (b.keyframe == 5 || (b.robot_id == r2 && b.keyframe == 3)) {
      ASSERT_TRUE(late->offer(b));
    }
  }
  ASSERT_TRUE(late->advance());
  EXPECT_EQ(late->keyframes_complete(), 0);
  ReplicaRepair asker =
      ReplicaRepair::create(0, 7, "late replica", {.grace = 300ms, .retry = 1000ms}).value();
  const auto t0 = ReplicaRepair::Clock::now();
  EXPECT_TRUE(asker.due(*late, t0).empty());  // within the grace period
  auto asked = asker.due(*late, t0 + 300ms);
  ASSERT_EQ(asked.size(), 2u);
  EXPECT_EQ(asked[0].robot_id, r1);
  EXPECT_EQ(asked[0].first_keyframe, 0u);
  EXPECT_EQ(asked[0].last_keyframe, 4u);
  EXPECT_EQ(asked[1].robot_id, r2);
  EXPECT_EQ(asked[1].first_keyframe, 0u);
  EXPECT_EQ(asked[1].last_keyframe, 4u);  // keyframe 3 inside: held, sent again
  EXPECT_EQ(asked[0].attempt, 0u);
  EXPECT_EQ(asked[0].requester, "late replica");
  EXPECT_LT(asked[0].seq, asked[1].seq);
  EXPECT_TRUE(asker.due(*late, t0 + 800ms).empty());  // not again before the retry
  // Attempt 0: only the robot's own estimator answers.
  ReplicaRepair holder1 = ReplicaRepair::create(r1, 8, "estimator of robot 1").value();
  const TeamReplica& held1 = team.estimators[0].replica();
  EXPECT_EQ(holder1.answer(held1, asked[0]).size(), 5u);
  EXPECT_TRUE(holder1.answer(held1, asked[1]).empty());
  EXPECT_TRUE(asker.answer(*late, asked[0]).empty());  // its own request
  // Robot 2's estimator is gone: the retry is answered by every holder.
  auto retry = asker.due(*late, t0 + 1400ms);
  ASSERT_EQ(retry.size(), 2u);
  EXPECT_EQ(retry[1].attempt, 1u);
  const std::vector<msg::MeasurementBatch> answers = holder1.answer(held1, retry[1]);
  ASSERT_EQ(answers.size(), 5u);
  for (std::size_t i = 0; i < answers.size(); ++i) {
    EXPECT_EQ(answers[i], team.log[2 * i + 1]) << "robot 2's keyframe " << i;
  }
  EXPECT_EQ(holder1.counters().answered, 2);
  EXPECT_EQ(holder1.counters().batches_sent, 10);
  for (const auto& b : holder1.answer(held1, retry[0])) ASSERT_TRUE(late->offer(b));
  for (const auto& b : answers) ASSERT_TRUE(late->offer(b));
  ASSERT_TRUE(late->advance());
  EXPECT_EQ(late->keyframes_complete(), kKeyframes);
  EXPECT_EQ(late->digest(), team.observer.digest());
  EXPECT_EQ(late->counters().duplicates, 1);  // robot 2's keyframe 3
  EXPECT_TRUE(asker.due(*late, t0 + 5s).empty());
  EXPECT_EQ(asker.counters().requests, 4);
}

// Nobody answers (the robot is gone, and so is every holder): the gap is
// asked for after retry, then twice as long at each attempt up to
// max_retry; once it closes and opens again, from the start.
TEST(ReplicaRepair, AsksAGoneRobotLessAndLessOften) {
  using estimation::ReplicaRepair;
  using namespace std::chrono_literals;
  Loaded l = highest_correlation(4.0);
  const std::uint64_t seed = run_seed(l.scenario, 0);
  auto sim = SensorSimulator::create(l.scenario, l.world, seed, 12.0);
  ASSERT_TRUE(sim);
  Team team = make_team(l.scenario, l.world, seed);
  for (int k = 0; k < 3; ++k) {
    lockstep(team, *sim->sense(k));
    if (HasFatalFailure()) return;
  }
  auto late = TeamReplica::create(team_replica_options(l.scenario, l.world, seed));
  ASSERT_TRUE(late);
  for (const msg::MeasurementBatch& b : team.log) {
    if (b.keyframe == 2) {
      ASSERT_TRUE(late->offer(b));
    }
  }
  ASSERT_TRUE(late->advance());
  ReplicaRepair asker =
      ReplicaRepair::create(0, 7, "late replica",
                            {.grace = 300ms, .retry = 1000ms, .max_retry = 10000ms})
          .value();
  const auto t0 = ReplicaRepair::Clock::now();
  std::vector<long> sent_ms;
  std::vector<std::uint32_t> attempts;
  for (long ms = 0; ms <= 60000; ms += 100) {
    for (const msg::RepairRequest& q : asker.due(*late, t0 + std::chrono::milliseconds(ms))) {
      if (q.robot_id != team.estimators[0].robot()) continue;
      sent_ms.push_back(ms);
      attempts.push_back(q.attempt);
    }
  }
  // Waits 1, 2, 4, 8 s, then 10 s (the cap).
  const std::vector<long> expected = {300, 1300, 3300, 7300, 15300, 25300, 35300, 45300, 55300};
  EXPECT_EQ(sent_ms, expected);
  for (std::size_t i = 0; i < attempts.size(); ++i) EXPECT_EQ(attempts[i], i);
  // The gap closes (what it missed arrives), then another opens: asked
  // after the grace period and one retry again.
  for (const msg::MeasurementBatch& b : team.log) {
    if (b.keyframe < 2) {
      ASSERT_TRUE(late->offer(b));
    }
  }
  ASSERT_TRUE(late->advance());
  EXPECT_EQ(late->keyframes_complete(), 3);
  EXPECT_TRUE(asker.due(*late, t0 + 61s).empty());
  lockstep(team, *sim->sense(3));
  lockstep(team, *sim->sense(4));
  if (HasFatalFailure()) return;
  for (const msg::MeasurementBatch& b : team.log) {
    if (b.keyframe == 4) {
      ASSERT_TRUE(late->offer(b));
    }
  }
  ASSERT_TRUE(late->advance());
  EXPECT_TRUE(asker.due(*late, t0 + 61s).empty());  // the grace period
  auto again = asker.due(*late, t0 + 61300ms);
  ASSERT_FALSE(again.empty());
  EXPECT_EQ(again[0].attempt, 0u);
  EXPECT_TRUE(asker.due(*late, t0 + 62200ms).empty());
  EXPECT_FALSE(asker.due(*late, t0 + 62300ms).empty());
  estimation::RepairOptions bad;
  bad.max_retry = 500ms;
  const auto refused = ReplicaRepair::create(0, 8, "impatient replica", bad);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("max_retry"), std::string::npos);
  EXPECT_NE(refused.status().message().find("impatient replica"), std::string::npos);
}

TEST(TeamReplica, RelativePoseNoiseIsTheSigmasExactly) {
  // sqrt(fl(s^2)) == s for binary64: the diagonal covariance on the wire
  // gives back the sigmas' noise model bit for bit.
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> exponent(-12.0, 4.0);
  for (int n = 0; n < 2000; ++n) {
    Eigen::Matrix<double, 6, 1> sigmas;
    for (int i = 0; i < 6; ++i) sigmas(i) = std::pow(10.0, exponent(g));
    msg::Matrix6 c = sigmas.array().square().matrix().asDiagonal();
    auto noise = estimation::relative_pose_noise(c);
    ASSERT_TRUE(noise);
    ASSERT_TRUE(noise->sqrt_information() ==
                graph::NoiseModel::from_sigmas(sigmas).sqrt_information())
        << sigmas.transpose();
  }
  // A full covariance goes through its Cholesky factor.
  msg::Matrix6 full = msg::Matrix6::Identity();
  full(0, 1) = full(1, 0) = 0.5;
  auto noise = estimation::relative_pose_noise(full);
  ASSERT_TRUE(noise);
  const Eigen::MatrixXd R = noise->sqrt_information();
  EXPECT_LT(((R.transpose() * R).inverse() - Eigen::MatrixXd(full)).norm(), 1e-14);
  full(0, 0) = -1;
  EXPECT_FALSE(estimation::relative_pose_noise(full));
}

TEST(TeamReplica, PreintegratedImuCrossesTheWireExactly) {
  imu::ImuNoise noise;
  geometry::ImuCalibration bias{{1e-5, -2e-5, 3e-5}, {0.05, -0.1, 0.02}};
  imu::PreintegratedImu pim(noise, bias, imu::PreintegratedImu::Covariance::kCombined);
  std::mt19937_64 g(3);
  std::normal_distribution<double> n;
  for (int i = 0; i < 200; ++i) {
    ASSERT_TRUE(
        pim.integrate({n(g), n(g), 9.81 + n(g)}, {0.1 * n(g), 0.1 * n(g), 0.1 * n(g)}, 0.005));
  }
  const imu::PreintegratedImu back = estimation::from_message(estimation::to_message(pim), noise);
  EXPECT_EQ(back.delta_t(), pim.delta_t());
  EXPECT_TRUE(back.delta() == pim.delta());
  EXPECT_TRUE(back.bias_jacobian() == pim.bias_jacobian());
  EXPECT_TRUE(back.combined_covariance() == pim.combined_covariance());
  EXPECT_TRUE(back.bias_hat().vector() == pim.bias_hat().vector());
  // The factors built from both agree bit for bit.
  const Key xi = Key::nav_state(1, 0), xj = Key::nav_state(1, 1);
  const Key ci = Key::calibration(1, 0), cj = Key::calibration(1, 1);
  graph::Values v;
  geometry::NavState x0;
  x0.v_WB = {15, 0, 0};
  ASSERT_TRUE(v.insert(xi, x0));
  ASSERT_TRUE(v.insert(xj, pim.predict(x0, bias)));
  ASSERT_TRUE(v.insert(ci, bias));
  ASSERT_TRUE(v.insert(cj, geometry::ImuCalibration{}));
  std::vector<Eigen::MatrixXd> Ja, Jb;
  const Eigen::VectorXd ea =
      graph::CombinedImuFactor::create(xi, xj, ci, cj, pim).value()->evaluate_error(v, &Ja);
  const Eigen::VectorXd eb =
      graph::CombinedImuFactor::create(xi, xj, ci, cj, back).value()->evaluate_error(v, &Jb);
  EXPECT_TRUE(ea == eb);
  ASSERT_EQ(Ja.size(), Jb.size());
  for (std::size_t i = 0; i < Ja.size(); ++i) EXPECT_TRUE(Ja[i] == Jb[i]) << i;
}

}  // namespace
}  // namespace cobsp::sim

namespace cobsp::sim {
namespace {

// The closed loop with a replica per node (as the services run) equals the
// one whose nodes share a replica, record for record and plan for plan;
// measuring the Belief latency on the way (every estimator forms its
// Belief after each keyframe) changes nothing either, and gives one
// latency per robot-keyframe.
TEST(ClosedLoopNodes, ReplicaPerNodeEqualsSharedReplica) {
  auto base = load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  ASSERT_TRUE(base) << base.status().to_string();
  Scenario e5 = *with_variant(*base, "dark_corridor");
  e5.duration = 25.0;
  const World world = *generate_world(e5.world, e5.seed);
  ClosedLoopOptions options = closed_loop_options(e5, planning::PlanningMethod::kExpendableMr);
  options.replan_period = 10.0;
  auto shared = run_closed_loop(e5, world, run_seed(e5, 0), options);
  options.replicas = ClosedLoopOptions::Replicas::kPerNode;
  options.measure_belief_latency = true;
  auto per_node = run_closed_loop(e5, world, run_seed(e5, 0), options);
  ASSERT_TRUE(shared) << shared.status().to_string();
  ASSERT_TRUE(per_node) << per_node.status().to_string();
  EXPECT_TRUE(shared->belief_latency_ms.empty());
  ASSERT_EQ(per_node->belief_latency_ms.size(), per_node->run.records.size());
  for (double ms : per_node->belief_latency_ms) EXPECT_TRUE(ms > 0 && std::isfinite(ms)) << ms;
  ASSERT_EQ(shared->run.records.size(), per_node->run.records.size());
  ASSERT_GE(shared->run.records.size(), 2u * 20u);
  for (std::size_t i = 0; i < shared->run.records.size(); ++i) {
    const KeyframeRecord& a = shared->run.records[i];
    const KeyframeRecord& b = per_node->run.records[i];
    EXPECT_TRUE(a.p_est == b.p_est && a.P_position == b.P_position && a.bias_est == b.bias_est &&
                a.P_bias == b.P_bias && a.cross_position == b.cross_position)
        << "robot " << a.robot << " keyframe " << a.keyframe;
  }
  ASSERT_EQ(shared->plans.size(), per_node->plans.size());
  ASSERT_GE(shared->plans.size(), 2u);
  for (std::size_t i = 0; i < shared->plans.size(); ++i) {
    EXPECT_EQ(shared->plans[i].families, per_node->plans[i].families);
    EXPECT_EQ(shared->plans[i].cost, per_node->plans[i].cost);
  }
}

}  // namespace
}  // namespace cobsp::sim
