// The services as processes (cobsp-estimator, cobsp-planner, cobsp-sensors):
// each reads the scenario file as a launch file and builds the same team
// configuration from the same arguments, which every service of a run takes
// alike (a units' environment file holds them once):
//
//   FILE [--variant V] [--seed S | --run N] [--duration S] [--batch]
//   [--method M] [--replan S] [--threads N] --run-id ID [--domain N]
//   [--backend fastdds|cyclonedds] [--team-hosts A,B,...]
//
// (--run N: the seed of `cobsp sim`'s run N, default 0; --duration,
// --replan: default the file's, as `cobsp sim`; --team-hosts: every host of
// the team once, this one included, for the unicast-peer scope; default
// localhost only). Then
//
//   cobsp-estimator --robot N [--journal PATH [--incarnation N]]
//       robot N's estimator (restores from the journal when it exists),
//       until SIGTERM or SIGINT: exit 0; 1 when it stopped on an error
//       (printed), 2 for bad arguments;
//   cobsp-planner --method M   the planner, the same way;
//   cobsp-sensors --method M --out DIR
//       the sensor simulator and recorder of one run: waits for the team
//       by discovery, runs it in lockstep, writes what `cobsp sim` writes
//       for that run into DIR (CSV, plots, plans.json), prints the summary
//       and the transport counters, and exits 0 (1 on an error).
#pragma once

#include <string>
#include <vector>

#include "cobsp_sim/closed_loop.hpp"

namespace cobsp::services {

int estimator_main(int argc, char** argv);
int planner_main(int argc, char** argv);
int sensors_main(int argc, char** argv);

// The arguments the runner passes for a run: what the services need to
// rebuild its scenario and options (doubles in full precision).
std::vector<std::string> service_arguments(const sim::Scenario& scenario, std::uint64_t seed,
                                           const sim::ClosedLoopOptions& options);

}  // namespace cobsp::services
