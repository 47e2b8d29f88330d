// Monte Carlo over passive runs: N runs from the scenario's seed (run i has
// seed run_seed(scenario, i): same seed, same numbers), and per robot and
// keyframe the statistics across runs: RMS errors, mean sigmas, average
// NEES, with the two-sided 95% chi-square band of the average NEES.
#pragma once

#include "cobsp_sim/passive_run.hpp"

namespace cobsp::sim {

struct KeyframeStats {
  std::uint32_t robot = 0;
  int keyframe = 0;
  double t = 0.0;
  double rms_position_error = 0.0;   // m
  double mean_position_sigma = 0.0;  // m, sqrt(trace(P)/3) averaged over runs
  double mean_nees_position = 0.0;   // average over runs, chi-square(3) per run
  double rms_bias_error = 0.0;       // m/s^2
  double mean_bias_sigma = 0.0;      // m/s^2
  double mean_nees_bias = 0.0;
  double rms_drift_error = 0.0;   // rad/s
  double mean_drift_sigma = 0.0;  // rad/s
  double mean_nees_drift = 0.0;
  double mean_cross_position = 0.0;  // m^2
};

struct MonteCarloResult {
  std::vector<RunResult> runs;
  std::vector<KeyframeStats> stats;  // by keyframe, then robot
  // Two-sided 95% band of an average over `runs` of chi-square(3) NEES.
  double nees_band_low = 0.0, nees_band_high = 0.0;
  double seconds = 0.0;
};

// Quantile of the chi-square distribution with k degrees of freedom
// (Wilson-Hilferty; relative error below 1e-3 for k >= 10).
double chi_square_quantile(double p, double k);

// Statistics across runs (at least one, with the same robots), over the
// keyframes every run has.
MonteCarloResult summarize_runs(std::vector<RunResult> runs);

Result<MonteCarloResult> run_monte_carlo(const Scenario& scenario, const World& world, int runs,
                                         const Progress& progress = {});

}  // namespace cobsp::sim
