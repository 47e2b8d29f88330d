// The scenario command (`cobsp sim`, `cobsp run`, cobsp-sim): runs a
// scenario file's passive Monte Carlo or closed loop and writes the
// outputs; the closed loop's runs come from a runner (in memory, or the team
// over DDS). Returns the exit code: 0, 1 when a run failed, 2 for bad
// arguments or a scenario file that cannot be read.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>

#include "cobsp_sim/closed_loop.hpp"

namespace cobsp::tools {

struct ClosedLoopRun {
  sim::RunResult run;
  nlohmann::json plans;  // an array, as plans.json records each run's plans
};
using ClosedLoopRunner = std::function<Result<ClosedLoopRun>(
    const sim::Scenario&, const sim::World&, std::uint64_t seed, const sim::ClosedLoopOptions&,
    const sim::Progress&)>;

// run_closed_loop.
ClosedLoopRunner in_memory_runner();

int sim_command(int argc, char** argv, const char* program, const ClosedLoopRunner& runner);

}  // namespace cobsp::tools
