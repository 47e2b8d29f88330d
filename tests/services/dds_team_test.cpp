// The team over DDS in one process (an estimator service per robot, the
// planner service, the sensor simulator, each with its own participant and
// replica), in lockstep, on each backend and mixed: the same records and
// plans as the in-memory closed loop, every replica's digest equal at every
// keyframe (checked by the runner), every batch and belief delivered.
#include "dds_team.hpp"

#include <gtest/gtest.h>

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

TEST_P(DdsTeam, EqualsTheClosedLoop) {
  auto base = sim::load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  ASSERT_TRUE(base) << base.status().to_string();
  sim::Scenario e5 = *sim::with_variant(*base, "dark_corridor");
  e5.duration = 25.0;
  const sim::World world = *sim::generate_world(e5.world, e5.seed);
  sim::ClosedLoopOptions options =
      sim::closed_loop_options(e5, planning::PlanningMethod::kExpendableMr);
  options.replan_period = 10.0;
  const std::uint64_t seed = sim::run_seed(e5, 0);
  auto memory = sim::run_closed_loop(e5, world, seed, options);
  ASSERT_TRUE(memory) << memory.status().to_string();
  auto dds = dds_team_backends(GetParam().backends);
  ASSERT_TRUE(dds) << dds.status().to_string();
  dds->domain_id = 27;
  dds->keyframe_timeout = std::chrono::seconds(120);
  auto team = run_team_over_dds(e5, world, seed, options, *dds);
  ASSERT_TRUE(team) << team.status().to_string();

  const sim::RunResult& a = memory->run;
  const sim::RunResult& b = team->run;
  ASSERT_EQ(a.records.size(), b.records.size());
  const long keyframes = static_cast<long>(a.records.size() / 2);
  EXPECT_EQ(team->counters.sensor_frames, 2 * keyframes);
  EXPECT_EQ(team->counters.batches, 2 * keyframes);
  EXPECT_EQ(team->counters.beliefs, 2 * keyframes);
  EXPECT_EQ(team->counters.decisions, keyframes);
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
  ASSERT_EQ(memory->plans.size(), team->plans.size());
  ASSERT_GE(team->plans.size(), 2u);
  for (std::size_t i = 0; i < team->plans.size(); ++i) {
    EXPECT_EQ(without_wall_clock(sim::plan_record_json(memory->plans[i])),
              without_wall_clock(team->plans[i]))
        << "plan " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, DdsTeam,
                         ::testing::Values(Case{"fastdds", "fastdds"}, Case{"cyclone", "cyclone"},
                                           Case{"mixed", "mixed"}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace cobsp::services
