// The team's cost of being distributed, on the product's code path: the
// same E5 closed loop (dark corridor, Expendable-MR, 40 s re-planned every
// 10 s, one planner thread) in memory with one shared replica (the
// baseline), in memory with a replica per node, and over DDS (Fast DDS,
// localhost) with its services in this process and as processes. Every
// variant produces the same records and plans (tests/services). Counters:
// keyframes, and wall time per keyframe (real time: the DDS work runs in
// other threads and processes); over DDS also the latency from a robot's
// SensorFrame written to its Belief held (p50/p95/p99, ms, over every
// robot-keyframe of every iteration).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>
#include <vector>

#include "cobsp_sim/closed_loop.hpp"
#include "dds_team.hpp"

namespace {

using namespace cobsp;

struct Run {
  sim::Scenario scenario;
  sim::World world;
  sim::ClosedLoopOptions options;
  std::uint64_t seed = 0;
};

const Run& e5() {
  static std::unique_ptr<Run> run;
  if (run) return *run;
  run = std::make_unique<Run>();
  auto base = sim::load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  COBSP_CHECK(static_cast<bool>(base), "E5 scenario loads");
  run->scenario = *sim::with_variant(*base, "dark_corridor");
  run->scenario.duration = 40.0;
  run->world = *sim::generate_world(run->scenario.world, run->scenario.seed);
  run->options = sim::closed_loop_options(run->scenario, planning::PlanningMethod::kExpendableMr);
  run->options.replan_period = 10.0;
  run->options.decision.threads = 1;
  run->seed = sim::run_seed(run->scenario, 0);
  return *run;
}

void per_keyframe(benchmark::State& state, std::size_t records) {
  const double keyframes = static_cast<double>(records) / 2.0;
  state.counters["keyframes"] = keyframes;
  state.counters["s_per_keyframe"] =
      benchmark::Counter(keyframes * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void in_memory(benchmark::State& state, sim::ClosedLoopOptions::Replicas replicas) {
  const Run& r = e5();
  sim::ClosedLoopOptions options = r.options;
  options.replicas = replicas;
  std::size_t records = 0;
  for (auto _ : state) {
    auto run = sim::run_closed_loop(r.scenario, r.world, r.seed, options);
    COBSP_CHECK(static_cast<bool>(run), "closed loop runs");
    records = run->run.records.size();
  }
  per_keyframe(state, records);
}

// The in-memory counterpart of the over-DDS Belief latency: a replica per
// node, every robot's Belief formed after each keyframe (the estimators'
// belief(): the joint marginal the services publish), from the SensorFrame
// handed over to the Belief held, over every robot-keyframe. The loop runs
// the nodes one after the other on one thread, so robot 2's includes robot
// 1's work; a plan runs after the keyframe's beliefs.
void BM_InMemoryBeliefLatency(benchmark::State& state) {
  const Run& r = e5();
  sim::ClosedLoopOptions options = r.options;
  options.replicas = sim::ClosedLoopOptions::Replicas::kPerNode;
  options.measure_belief_latency = true;
  std::vector<double> latency;
  std::size_t records = 0;
  for (auto _ : state) {
    auto run = sim::run_closed_loop(r.scenario, r.world, r.seed, options);
    COBSP_CHECK(static_cast<bool>(run), "closed loop runs");
    records = run->run.records.size();
    COBSP_CHECK(run->belief_latency_ms.size() == records, "a latency per robot-keyframe");
    latency.insert(latency.end(), run->belief_latency_ms.begin(), run->belief_latency_ms.end());
  }
  per_keyframe(state, records);
  state.counters["belief_p50_ms"] = services::percentile(latency, 0.50);
  state.counters["belief_p95_ms"] = services::percentile(latency, 0.95);
  state.counters["belief_p99_ms"] = services::percentile(latency, 0.99);
}

void BM_InMemorySharedReplica(benchmark::State& state) {
  in_memory(state, sim::ClosedLoopOptions::Replicas::kShared);
}
void BM_InMemoryReplicaPerNode(benchmark::State& state) {
  in_memory(state, sim::ClosedLoopOptions::Replicas::kPerNode);
}

void over_dds(benchmark::State& state, bool processes) {
  const Run& r = e5();
  services::DdsTeamOptions dds;
  dds.domain_id = 40;
  dds.processes = processes;
  dds.service_dir = COBSP_SERVICE_DIR;
  std::size_t records = 0;
  std::vector<double> latency, planning;  // every robot-keyframe of every iteration
  for (auto _ : state) {
    auto run = services::run_team_over_dds(r.scenario, r.world, r.seed, r.options, dds);
    COBSP_CHECK(static_cast<bool>(run), "team over DDS runs");
    records = run->run.records.size();
    const auto& l = run->counters.belief_latency_ms;
    latency.insert(latency.end(), l.begin(), l.end());
    const auto& lp = run->counters.belief_latency_planning_ms;
    planning.insert(planning.end(), lp.begin(), lp.end());
  }
  per_keyframe(state, records);
  // SensorFrame written to Belief held, per robot-keyframe (ms).
  state.counters["belief_p50_ms"] = services::percentile(latency, 0.50);
  state.counters["belief_p95_ms"] = services::percentile(latency, 0.95);
  state.counters["belief_p99_ms"] = services::percentile(latency, 0.99);
  // Keyframes the planner planned at (its updates share the cores with it).
  state.counters["planning_belief_p50_ms"] = services::percentile(planning, 0.50);
  state.counters["planning_belief_max_ms"] = services::percentile(planning, 1.0);
  state.counters["planning_keyframes"] = static_cast<double>(planning.size()) / 2.0 /
                                        static_cast<double>(state.iterations());
}

void BM_DdsInProcess(benchmark::State& state) { over_dds(state, false); }
void BM_DdsProcesses(benchmark::State& state) { over_dds(state, true); }

// Teams of 2, 4 and 8 (sim/scenarios/teams.json, Expendable-MR), every
// node its own process (Fast DDS, localhost). Live: on the sensor clock at
// 1 keyframe/s for `duration` s; the target is every Belief within one
// keyframe period of its sensor time at p99. Lockstep: wall time per
// keyframe. CPU per replica: each process's, at the end.
Run teams(const std::string& variant, double duration) {
  auto base = sim::load_scenario(std::string(COBSP_SCENARIO_DIR) + "/teams.json");
  COBSP_CHECK(static_cast<bool>(base), "teams scenario loads");
  Run r;
  r.scenario = *sim::with_variant(*base, variant);
  r.scenario.duration = duration;
  r.world = *sim::generate_world(r.scenario.world, r.scenario.seed);
  r.options = sim::closed_loop_options(r.scenario, planning::PlanningMethod::kExpendableMr);
  r.options.replan_period = 20.0;
  r.options.decision.threads = 1;
  r.seed = sim::run_seed(r.scenario, 0);
  return r;
}

void team_of(benchmark::State& state, const std::string& variant, bool live, double duration) {
  Run r = teams(variant, duration);
  r.options.live = live;
  services::DdsTeamOptions dds;
  dds.domain_id = 41;
  dds.processes = true;
  dds.service_dir = COBSP_SERVICE_DIR;
  std::vector<double> latency;
  std::size_t records = 0;
  double estimator_cpu = 0, planner_cpu = 0;
  long missing = 0, stale = 0;
  for (auto _ : state) {
    auto run = services::run_team_over_dds(r.scenario, r.world, r.seed, r.options, dds);
    COBSP_CHECK(static_cast<bool>(run), "team over DDS runs");
    records = run->run.records.size();
    const auto& l = run->counters.belief_latency_ms;
    latency.insert(latency.end(), l.begin(), l.end());
    for (const auto& [node, s] : run->counters.cpu_seconds) {
      (node == "the planner" ? planner_cpu : estimator_cpu) += s;
    }
    missing += run->counters.beliefs_missing;
    stale += static_cast<long>(run->counters.stale_since.size());
  }
  const auto n = static_cast<double>(r.scenario.robots.size());
  const auto iterations = static_cast<double>(state.iterations());
  state.counters["robots"] = n;
  state.counters["keyframes"] = static_cast<double>(records) / n;
  state.counters["s_per_keyframe"] =
      benchmark::Counter(static_cast<double>(records) / n * iterations,
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["belief_p50_ms"] = services::percentile(latency, 0.50);
  state.counters["belief_p95_ms"] = services::percentile(latency, 0.95);
  state.counters["belief_p99_ms"] = services::percentile(latency, 0.99);
  state.counters["belief_max_ms"] = services::percentile(latency, 1.0);
  state.counters["estimator_cpu_s"] = estimator_cpu / n / iterations;  // per replica
  state.counters["planner_cpu_s"] = planner_cpu / iterations;
  state.counters["beliefs_missing"] = static_cast<double>(missing) / iterations;
  state.counters["stale_robots"] = static_cast<double>(stale) / iterations;
}

void BM_LiveTeam2(benchmark::State& state) { team_of(state, "team_2", true, 30.0); }
void BM_LiveTeam4(benchmark::State& state) { team_of(state, "team_4", true, 30.0); }
void BM_LockstepTeam2(benchmark::State& state) { team_of(state, "team_2", false, 10.0); }
void BM_LockstepTeam4(benchmark::State& state) { team_of(state, "team_4", false, 10.0); }
void BM_LockstepTeam8(benchmark::State& state) { team_of(state, "team_8", false, 10.0); }

BENCHMARK(BM_InMemorySharedReplica)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_InMemoryReplicaPerNode)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_InMemoryBeliefLatency)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_DdsInProcess)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_DdsProcesses)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_LiveTeam2)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_LiveTeam4)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_LockstepTeam2)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_LockstepTeam4)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_LockstepTeam8)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace
