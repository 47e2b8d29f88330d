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

BENCHMARK(BM_InMemorySharedReplica)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_InMemoryReplicaPerNode)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_DdsInProcess)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();
BENCHMARK(BM_DdsProcesses)->Unit(benchmark::kSecond)->Iterations(3)->UseRealTime();

}  // namespace
