// The services as processes (cobsp-estimator, cobsp-planner): each reads
// the scenario file as a launch file, builds the same team configuration
// as the runner that started it, runs its service until SIGTERM or SIGINT,
// and exits 0; 1 when the service stopped on an error (printed), 2 for bad
// arguments.
//
//   cobsp-estimator --robot N FILE [--variant V] --seed S --duration S [--batch]
//                   --run-id ID [--domain N] [--backend fastdds|cyclonedds]
//                   [--journal PATH [--incarnation N]]   (restores from it when it exists)
//   cobsp-planner FILE [--variant V] --seed S --duration S [--batch] --method M
//                 --replan S --threads N --run-id ID [--domain N] [--backend ...]
#pragma once

#include <string>
#include <vector>

#include "cobsp_sim/closed_loop.hpp"

namespace cobsp::services {

int estimator_main(int argc, char** argv);
int planner_main(int argc, char** argv);

// The arguments the runner passes for a run: what the services need to
// rebuild its scenario and options (doubles in full precision).
std::vector<std::string> service_arguments(const sim::Scenario& scenario, std::uint64_t seed,
                                           const sim::ClosedLoopOptions& options);

}  // namespace cobsp::services
