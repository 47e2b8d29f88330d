// One robot's visual-inertial estimator, fed plain data (OpenVINS-style):
// feed_imu() for every sample, add_keyframe() with the camera's landmark
// observations. Per keyframe it pre-integrates the samples since the last
// keyframe with the current calibration estimate, adds the IMU factor and
// the projection factors by the insertion rule (a known landmark at its
// first observation, with its prior; an unknown one once two keyframes saw
// it), and predicts the new state.
//
// Solving is either incremental (graph/incremental_smoother.hpp: every
// keyframe updates the factor in place) or batch Levenberg-Marquardt over
// the whole graph every `solve_every` keyframes, warm-started. refine()
// re-integrates intervals whose calibration estimate moved beyond a
// threshold.
#pragma once

#include <map>
#include <set>
#include <vector>

#include "graph/batch_solver.hpp"
#include "graph/factors.hpp"
#include "graph/incremental_smoother.hpp"
#include "graph/marginalization.hpp"

namespace cobsp::estimation {

using geometry::ImuCalibration;
using geometry::NavState;
using geometry::Vector3;

struct KnownOrInitialLandmark {
  Vector3 p_W;  // prior mean (known) or initial value (unknown)
  bool known = false;
};

struct EstimatorOptions {
  std::uint32_t robot = 1;
  imu::ImuNoise imu;
  graph::PinholeCamera camera;
  double pixel_sigma = 0.5;            // pixels
  double known_landmark_sigma = 1e-5;  // m
  // Incremental smoothing every keyframe; false: batch solves every
  // `solve_every` keyframes.
  bool incremental = false;
  graph::IncrementalOptions incremental_options;
  int solve_every = 25;  // keyframes between batch solves
  // Fixed-lag smoothing: when > 0, keyframes older than this many are
  // marginalised out (exactly, graph/marginalization.hpp) together with the
  // landmarks only they observed; later observations of such a landmark are
  // ignored. 0 keeps the full history.
  int lag_keyframes = 0;
  // Re-integrate an interval from its raw samples when the calibration
  // estimate at its start moved more than this from the one used
  // (whitened by the calibration prior sigmas below; 0.1 = a tenth of one).
  double reintegrate_threshold = 0.1;
  Eigen::Matrix<double, 6, 1> pose_prior_sigmas =
      (Eigen::Matrix<double, 6, 1>() << 0.01, 0.01, 0.01, 1, 1, 1).finished();  // rad, m
  double velocity_prior_sigma = 0.1;                                            // m/s
  Eigen::Matrix<double, 6, 1> calibration_prior_sigmas =
      (Eigen::Matrix<double, 6, 1>() << 5e-4, 5e-4, 5e-4, 0.2, 0.2, 0.2).finished();  // [d, b]
  graph::SolverOptions solver;
  Status validate() const;
};

struct Observation {
  std::uint64_t landmark_id = 0;
  Eigen::Vector2d uv;  // pixels
};

class VisualInertialEstimator {
 public:
  VisualInertialEstimator(EstimatorOptions options,
                          std::map<std::uint64_t, KnownOrInitialLandmark> landmarks);

  // Keyframe 0: the prior state (mean of the priors) and its observations.
  Status initialize(const NavState& x0, const std::vector<Observation>& observations);
  // Raw IMU, body frame, applied over [t, t + dt).
  Status feed_imu(const Vector3& specific_force_B, const Vector3& angular_rate_B, double dt);
  Status add_keyframe(const std::vector<Observation>& observations);

  // Batch: a solve of the whole graph. Incremental: Gauss-Newton steps on
  // the whole graph until converged (the batch solution).
  graph::SolveSummary solve();
  // Re-integrates intervals whose calibration moved, then solves; returns
  // how many intervals were re-integrated.
  int refine();

  int keyframes() const { return keyframe_ + 1; }
  graph::Values estimate() const { return options_.incremental ? smoother_.estimate() : values_; }
  // The last incremental update (zeros in batch mode).
  const graph::UpdateSummary& last_update() const { return last_update_; }
  const graph::FactorGraph& graph() const { return graph_; }
  graph::Key nav_key(int k) const { return graph::Key::nav_state(options_.robot, k); }
  graph::Key calibration_key(int k) const { return graph::Key::calibration(options_.robot, k); }

 private:
  struct Interval {
    graph::FactorPtr factor;                           // the IMU factor in the graph
    std::vector<Eigen::Matrix<double, 7, 1>> samples;  // f, w, dt
    ImuCalibration bias_hat;
  };
  void add_observations(const std::vector<Observation>& observations);
  Result<imu::PreintegratedImu> integrate(const Interval& interval) const;
  template <class T>
  T current(graph::Key key) const {
    if (options_.incremental && smoother_.linearization_point().contains(key)) {
      return std::get<T>(smoother_.estimate(key));
    }
    return values_.get<T>(key);
  }
  void add_value(graph::Key key, graph::Variable value);
  // Incremental mode: hands the factors and values added since the last
  // call to the smoother.
  Status flush(const std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>>& replaced = {});

  EstimatorOptions options_;
  std::map<std::uint64_t, KnownOrInitialLandmark> landmarks_;
  graph::FactorGraph graph_;
  graph::Values values_;  // batch: the estimate; incremental: initial values
  graph::IncrementalSmoother smoother_;
  graph::UpdateSummary last_update_;
  std::size_t flushed_factors_ = 0;
  graph::Values pending_values_;
  int keyframe_ = -1;
  std::vector<Eigen::Matrix<double, 7, 1>> pending_samples_;
  std::vector<Interval> intervals_;  // interval k: keyframe k -> k + 1
  std::map<std::uint64_t, std::vector<std::pair<int, Eigen::Vector2d>>> waiting_;  // seen once
  std::set<std::uint64_t> in_graph_;
  std::set<std::uint64_t> retired_;  // marginalised landmarks
  int oldest_ = 0;                   // oldest keyframe still in the graph
  void marginalize_old_keyframes();
};

}  // namespace cobsp::estimation
