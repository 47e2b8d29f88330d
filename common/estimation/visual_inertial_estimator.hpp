// One robot's visual-inertial estimator: a team of one
// (estimation/team_estimator.hpp), with a batch solve every `solve_every`
// keyframes (or incremental smoothing every keyframe) and optional
// fixed-lag smoothing.
#pragma once

#include "estimation/team_estimator.hpp"

namespace cobsp::estimation {

struct EstimatorOptions : RobotOptions, SmootherOptions {
  int solve_every = 25;  // keyframes between batch solves (batch mode)
  // Fixed-lag smoothing (batch mode): when > 0, keyframes older than this
  // many are marginalised out (exactly, graph/marginalization.hpp) together
  // with the landmarks only they observed; later observations of such a
  // landmark are ignored. 0 keeps the full history.
  int lag_keyframes = 0;
  Status validate() const;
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

  graph::SolveSummary solve() { return team_.solve(); }
  Result<int> refine() { return team_.refine(); }

  // The newest keyframe's state and calibration and their joint 15x15
  // covariance (layout [nav (9), calibration (6)], geometry/nav_state.hpp):
  // what a Belief message carries. From the factor in incremental mode; in
  // batch mode the estimate is that of the last solve and the covariance
  // costs a factorisation.
  struct Newest {
    int keyframe = 0;
    NavState x;
    ImuCalibration calibration;
    Eigen::Matrix<double, 15, 15> covariance;
  };
  Result<Newest> newest() const;

  int keyframes() const { return team_.keyframes(options_.robot); }
  graph::Values estimate() const { return team_.estimate(); }
  const graph::UpdateSummary& last_update() const { return team_.last_update(); }
  const graph::FactorGraph& graph() const { return team_.graph(); }
  graph::Key nav_key(int k) const { return graph::Key::nav_state(options_.robot, k); }
  graph::Key calibration_key(int k) const { return graph::Key::calibration(options_.robot, k); }

 private:
  EstimatorOptions options_;
  TeamEstimator team_;
};

}  // namespace cobsp::estimation
