#include "estimation/visual_inertial_estimator.hpp"

namespace cobsp::estimation {

Status EstimatorOptions::validate() const {
  if (Status s = RobotOptions::validate(); !s) return s.with_context("EstimatorOptions");
  if (Status s = SmootherOptions::validate(); !s) return s.with_context("EstimatorOptions");
  if (solve_every < 1) return invalid_argument("EstimatorOptions.solve_every must be >= 1");
  if (lag_keyframes < 0) return invalid_argument("EstimatorOptions.lag_keyframes must be >= 0");
  if (incremental && lag_keyframes > 0) {
    return invalid_argument(
        "EstimatorOptions: fixed-lag smoothing (lag_keyframes > 0) uses batch solves; set "
        "incremental = false");
  }
  return Status::ok();
}

VisualInertialEstimator::VisualInertialEstimator(
    EstimatorOptions options, std::map<std::uint64_t, KnownOrInitialLandmark> landmarks)
    : options_(std::move(options)), team_(options_, std::move(landmarks)) {}

Status VisualInertialEstimator::initialize(const NavState& x0,
                                           const std::vector<Observation>& observations) {
  if (Status s = options_.validate(); !s) return s;
  if (team_.has_robot(options_.robot)) return invalid_argument("estimator already initialised");
  return team_.add_robot(options_, x0, observations);
}

Status VisualInertialEstimator::feed_imu(const Vector3& f, const Vector3& w, double dt) {
  if (!team_.has_robot(options_.robot)) return invalid_argument("feed_imu before initialize");
  return team_.feed_imu(options_.robot, f, w, dt);
}

Status VisualInertialEstimator::add_keyframe(const std::vector<Observation>& observations) {
  if (!team_.has_robot(options_.robot)) return invalid_argument("add_keyframe before initialize");
  if (Status s = team_.add_keyframe(options_.robot, observations); !s) return s;
  if (options_.incremental) return Status::ok();
  const int k = keyframes() - 1;
  if (k % options_.solve_every == 0) {
    const graph::SolveSummary solved = solve();
    if (!solved.ok()) {
      return invalid_argument("keyframe " + std::to_string(k) +
                              ": solve failed: " + solved.message);
    }
  }
  if (options_.lag_keyframes > 0 && k - options_.lag_keyframes > 0) {
    if (Status s = team_.marginalize_before(options_.robot, k - options_.lag_keyframes); !s) {
      return s.with_context("keyframe " + std::to_string(k));
    }
  }
  return Status::ok();
}

Result<VisualInertialEstimator::Newest> VisualInertialEstimator::newest() const {
  if (!team_.has_robot(options_.robot)) return invalid_argument("newest before initialize");
  Newest n;
  n.keyframe = keyframes() - 1;
  const graph::Key x = nav_key(n.keyframe), c = calibration_key(n.keyframe);
  n.x = std::get<NavState>(team_.estimate(x));
  n.calibration = std::get<ImuCalibration>(team_.estimate(c));
  auto covariance = team_.joint_marginal({x, c});
  if (!covariance) return covariance.status();
  n.covariance = *covariance;
  return n;
}

}  // namespace cobsp::estimation
