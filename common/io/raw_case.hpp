// Loader for the raw-measurement reference layout (scenario_full of
// ../shared/reference/gtsam: params.json, imu.txt, pixels.txt,
// landmarks.txt), and a run of the visual-inertial estimator over it,
// keyframe by keyframe, as the reference README's estimator flow.
#pragma once

#include <string>
#include <vector>

#include "estimation/visual_inertial_estimator.hpp"

namespace cobsp::io {

struct RawCase {
  std::string dir;
  estimation::EstimatorOptions options;  // noise, camera, priors from params.json
  geometry::NavState x0;                 // prior mean at keyframe 0
  int imu_per_keyframe = 100;
  double imu_dt = 0.01;                                      // s
  std::vector<Eigen::Matrix<double, 6, 1>> imu;              // measured f, w per sample
  std::vector<std::vector<estimation::Observation>> pixels;  // per keyframe
  std::map<std::uint64_t, estimation::KnownOrInitialLandmark> landmarks;
};

Result<RawCase> load_raw_case(const std::string& dir);

struct RawCaseRun {
  int keyframes = 0;
  graph::Values estimate;
  graph::FactorGraph graph;  // the final graph (factors shared, not copied)
  graph::SolveSummary final_solve;
  int reintegrated_intervals = 0;
  double total_seconds = 0;
  std::size_t factors = 0, landmarks = 0;
  std::vector<double> keyframe_seconds;
  // Incremental runs: the newest state's position-covariance trace after
  // each keyframe (m^2), computed inside the timed step.
  std::vector<double> newest_position_trace_m2;
  // Graph error (0.5 chi-square) at the online estimate after the last
  // keyframe, before the final solve: comparable with GTSAM's error at its
  // iSAM2 estimate.
  double cost_before_final_solve = 0.0;
  // Incremental runs: keyframes absorbed without a batch step.
  int incremental_keyframes = 0;
  long swapped_factors = 0;
  // Marginal covariance of the last state and calibration (15x15, cobsp layout).
  Eigen::MatrixXd last_covariance;
  // Incremental runs with accuracy_every > 0: the online estimate after a
  // keyframe against the batch solution of the same graph (Levenberg-
  // Marquardt from the online estimate, to convergence), outside the timing.
  struct AccuracySample {
    int keyframe = 0;
    double online_cost = 0.0;              // 0.5 chi-square at the online estimate
    double batch_cost = 0.0;               // ... at the batch solution
    double newest_position_error_m = 0.0;  // |online - batch| of the newest p_WB
    double newest_position_sigma_m = 0.0;  // sqrt of the largest eigenvalue of its covariance
  };
  std::vector<AccuracySample> accuracy;
};

struct RawRunOptions {
  int max_keyframes = 0;     // 0: all
  int solve_every = 25;      // keyframes between solves
  int lag_keyframes = 0;     // > 0: fixed-lag smoothing with this window
  bool incremental = false;  // incremental smoother every keyframe instead of batch solves
  graph::IncrementalOptions incremental_options;
  int accuracy_every = 0;  // incremental: compare with a batch solve every this many keyframes
};

// Runs the keyframes, then a final solve and one refine pass. Also records
// per-keyframe processing times (feed + add_keyframe, solves included; in
// incremental mode also the newest state and its covariance).
Result<RawCaseRun> run_raw_case(const RawCase& rc, const RawRunOptions& options);
inline Result<RawCaseRun> run_raw_case(const RawCase& rc, int max_keyframes) {
  RawRunOptions o;
  o.max_keyframes = max_keyframes;
  return run_raw_case(rc, o);
}

}  // namespace cobsp::io
