// What a scenario run leaves behind: CSV per run and across runs, a JSON
// summary, and SVG plots (the world with landmarks, regions, trajectories
// and covariance ellipses, as the thesis's figures 5.1 and 5.8; sigma and
// error over time, figures 5.2, 5.3 and 5.9; NEES with its 95% band).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "cobsp_sim/closed_loop.hpp"
#include "cobsp_sim/monte_carlo.hpp"

namespace cobsp::sim {

// One plan as plans.json records it (wall-clock fields: seconds,
// setup_seconds, search_seconds).
nlohmann::json plan_record_json(const PlanRecord& plan);

// Per robot, at the last keyframe and over the run (for docs and tests).
nlohmann::json summarize(const Scenario& scenario, const MonteCarloResult& mc);

// Writes summary.json, stats.csv, runs/run_NNN.csv, map.svg,
// position_sigma.svg, calibration_sigma.svg and nees.svg into dir.
Status write_outputs(const Scenario& scenario, const World& world, const MonteCarloResult& mc,
                     const std::string& dir);

// Variants side by side, per robot: position and accelerometer-bias sigma
// over time (compare_position_sigma_r<N>.svg, compare_accel_bias_sigma_r<N>.svg).
struct VariantResult {
  std::string name;
  const MonteCarloResult* result;
};
Status write_variant_comparison(const Scenario& scenario,
                                const std::vector<VariantResult>& variants, const std::string& dir);

}  // namespace cobsp::sim
