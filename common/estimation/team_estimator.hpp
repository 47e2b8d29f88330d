// The joint visual-inertial estimator of a team: every robot's states and
// calibrations and the shared landmarks in one factor graph (thesis 3.2,
// 4.20), so that cross-covariances between robots, and with them indirect
// updates, are exact. Fed plain data per robot (OpenVINS-style):
// feed_imu() for every sample, add_keyframe() with the camera's landmark
// observations, add_relative_pose() for mutual observations (thesis 4.22).
//
// Per keyframe of a robot it pre-integrates the samples since its last
// keyframe with its current calibration estimate, adds the combined IMU
// factor (which carries the calibration's random walk) and the projection
// factors by the insertion rule (a known landmark at its first observation, with its prior;
// an unknown one once two states, of any robots, saw it), and predicts the
// new state. Solving is incremental (graph/incremental_smoother.hpp, every
// keyframe) or batch Levenberg-Marquardt when the caller asks (solve()).
#pragma once

#include <map>
#include <optional>
#include <set>
#include <vector>

#include "graph/batch_solver.hpp"
#include "graph/factors.hpp"
#include "graph/incremental_smoother.hpp"

namespace cobsp::estimation {

using geometry::ImuCalibration;
using geometry::NavState;
using geometry::Vector3;

struct KnownOrInitialLandmark {
  Vector3 p_W;  // prior mean (known) or initial value (unknown)
  bool known = false;
  double prior_sigma = 0.0;  // m, known landmarks; 0: the robot's known_landmark_sigma
};

// One robot's sensors and priors.
struct RobotOptions {
  std::uint32_t robot = 1;
  imu::ImuNoise imu;
  graph::PinholeCamera camera;
  double pixel_sigma = 0.5;  // pixels
  // Optional robust loss on projection factors (outlier observations), its
  // threshold on the whitened error (1.345: Huber's 95% efficiency).
  graph::RobustLoss pixel_loss = graph::RobustLoss::kNone;
  double pixel_loss_threshold = 1.345;
  // Gate: an observation further than this (pixels) from the landmark's
  // projection at the current estimate is refused as an outlier (counted);
  // 0 accepts all. Needed before a landmark enters: two observations alone
  // cannot tell an outlier, and a landmark triangulated from one diverges.
  double outlier_gate_px = 0.0;
  double known_landmark_sigma = 1e-5;  // m
  // Re-integrate an interval from its raw samples when the calibration
  // estimate at its start moved more than this from the one used
  // (whitened by the calibration prior sigmas below; 0.1 = a tenth of one).
  double reintegrate_threshold = 0.1;
  Eigen::Matrix<double, 6, 1> pose_prior_sigmas =
      (Eigen::Matrix<double, 6, 1>() << 0.01, 0.01, 0.01, 1, 1, 1).finished();  // rad, m
  double velocity_prior_sigma = 0.1;                                            // m/s
  Eigen::Matrix<double, 6, 1> calibration_prior_sigmas =
      (Eigen::Matrix<double, 6, 1>() << 5e-4, 5e-4, 5e-4, 0.2, 0.2, 0.2).finished();  // [d, b]
  Status validate() const;
};

struct SmootherOptions {
  // Incremental smoothing every keyframe; false: batch solves on solve().
  bool incremental = false;
  graph::IncrementalOptions incremental_options;
  graph::SolverOptions solver;
  Status validate() const;
};

struct Observation {
  std::uint64_t landmark_id = 0;
  Eigen::Vector2d uv;  // pixels
};

// Raw IMU samples as integrated: [f_B (m/s^2), w_B (rad/s), dt (s)].
using RawImuSamples = std::vector<Eigen::Matrix<double, 7, 1>>;

class TeamEstimator {
 public:
  TeamEstimator(SmootherOptions options, std::map<std::uint64_t, KnownOrInitialLandmark> landmarks);

  // Keyframe 0 of a robot: its prior state (mean of the priors) and its
  // observations. A robot id may be added once.
  Status add_robot(const RobotOptions& robot, const NavState& x0,
                   const std::vector<Observation>& observations);
  // Raw IMU, body frame, applied over [t, t + dt).
  Status feed_imu(std::uint32_t robot, const Vector3& specific_force_B,
                  const Vector3& angular_rate_B, double dt);
  // The next keyframe from the samples fed since the last one
  // (preintegrate(), then the keyframe from the result).
  Status add_keyframe(std::uint32_t robot, const std::vector<Observation>& observations);
  // The samples integrated as add_keyframe() would now: with the current
  // calibration estimate at the robot's last keyframe, combined covariance.
  Result<imu::PreintegratedImu> preintegrate(std::uint32_t robot,
                                             const RawImuSamples& samples) const;
  // The next keyframe from IMU pre-integrated elsewhere (another replica's
  // MeasurementBatch; combined covariance required): the same factors as
  // add_keyframe() when `pim` came from preintegrate() on an equal
  // estimator. `raw`: its samples, for refine()'s re-integration (batch
  // mode); without them an interval whose calibration moved is an error
  // there.
  Status add_keyframe(std::uint32_t robot, const imu::PreintegratedImu& pim,
                      const std::vector<Observation>& observations, RawImuSamples raw = {});
  // Relative pose of robot b's current state seen from robot a's current
  // state (T_AB = T_WA^-1 T_WB), with sigmas [rot (rad), trans (m)].
  Status add_relative_pose(std::uint32_t robot_a, std::uint32_t robot_b, const Vector3& p_AB,
                           const geometry::Matrix3& R_AB,
                           const Eigen::Matrix<double, 6, 1>& sigmas);
  // The same between named keyframes (each in the graph) with any noise.
  Status add_relative_pose(std::uint32_t robot_a, int keyframe_a, std::uint32_t robot_b,
                           int keyframe_b, const Vector3& p_AB, const geometry::Matrix3& R_AB,
                           const graph::NoiseModel& noise);

  // Batch: a solve of the whole graph. Incremental: Gauss-Newton steps on
  // the whole graph until converged (the batch solution).
  graph::SolveSummary solve();
  // Re-integrates intervals whose calibration moved, then solves; returns
  // how many intervals were re-integrated, or why the re-integration, the
  // smoother's update or the solve failed.
  Result<int> refine();
  // Batch mode's step at a keyframe: solve(), then refine(); an error
  // names the keyframe.
  Status solve_keyframe(int keyframe);
  // Joint covariance of keys (tangent layouts, in order) at the estimate,
  // computed on `threads` threads (the same numbers for any count).
  Result<Eigen::MatrixXd> joint_marginal(const std::vector<graph::Key>& keys,
                                         int threads = 1) const;

  int keyframes(std::uint32_t robot) const;  // 0 for an unknown robot
  bool has_robot(std::uint32_t robot) const { return tracks_.count(robot) != 0; }
  graph::Values estimate() const { return options_.incremental ? smoother_.estimate() : values_; }
  // One variable's estimate, without copying the others (COBSP_CHECK: a
  // variable).
  graph::Variable estimate(graph::Key key) const;
  const graph::FactorGraph& graph() const { return graph_; }
  // The last incremental update (zeros in batch mode).
  const graph::UpdateSummary& last_update() const { return last_update_; }
  // Observations refused by the outlier gate, all robots.
  long rejected_observations() const { return rejected_observations_; }
  // Landmarks retired because the estimate put them behind their cameras
  // (see retire_unconstrained()).
  long retired_landmarks() const { return retired_landmarks_; }

  // Fixed-lag smoothing (batch mode, one robot): marginalises that robot's
  // keyframes before `first_kept`, with the landmarks only they observed;
  // later observations of those landmarks are ignored.
  Status marginalize_before(std::uint32_t robot, int first_kept);

 private:
  struct Interval {
    graph::FactorPtr factor;                           // the IMU factor in the graph
    std::vector<Eigen::Matrix<double, 7, 1>> samples;  // f, w, dt
    ImuCalibration bias_hat;
  };
  struct Track {
    RobotOptions options;
    int keyframe = -1;
    int oldest = 0;  // oldest keyframe still in the graph
    std::vector<Eigen::Matrix<double, 7, 1>> pending_samples;
    std::vector<Interval> intervals;  // interval n: keyframe oldest + n -> + 1
  };
  struct Sighting {
    graph::Key state;
    std::uint32_t robot;
    Eigen::Vector2d uv;
  };
  Result<Track*> track(std::uint32_t robot);
  static graph::NoiseModel pixel_noise(const RobotOptions& o);
  void add_observations(const Track& track, const std::vector<Observation>& observations);
  std::optional<Vector3> triangulate(const Sighting& a, const Sighting& b) const;
  Result<imu::PreintegratedImu> integrate(const Track& track, const Interval& interval) const;
  template <class T>
  T current(graph::Key key) const {
    if (options_.incremental && smoother_.linearization_point().contains(key)) {
      return std::get<T>(smoother_.estimate(key));
    }
    return values_.get<T>(key);
  }
  void add_value(graph::Key key, graph::Variable value);
  // A Gauss-Newton step can throw a weakly determined unknown landmark
  // behind the cameras that saw it; projections carry no information there
  // and the system turns singular. Such a landmark (behind the camera of
  // some observation and in front of fewer than two, at the current
  // estimate) is retired: each of its projection factors is replaced by a weak prior at
  // its current estimate (kRetiredLandmarkSigma), which keeps it determined
  // and touches no state; later observations of it are ignored; counted.
  // `singular`: an unknown landmark the smoother found the system singular
  // at is retired too, wherever the estimate puts it (the step that threw it
  // behind may have been undone). Returns the replacements (already made in
  // graph_).
  std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>> retire_unconstrained(
      std::optional<graph::Key> singular = std::nullopt);
  // flush(); if the smoother refuses the update as singular, retires the
  // unconstrained landmarks and tries once more.
  Status flush_retiring();
  static constexpr double kRetiredLandmarkSigma = 1e4;  // m
  // Incremental mode: hands the factors and values added since the last
  // call to the smoother.
  Status flush(const std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>>& replaced = {});

  SmootherOptions options_;
  std::map<std::uint64_t, KnownOrInitialLandmark> landmarks_;
  std::map<std::uint32_t, Track> tracks_;
  graph::FactorGraph graph_;
  graph::Values values_;  // batch: the estimate; incremental: initial values
  graph::IncrementalSmoother smoother_;
  graph::UpdateSummary last_update_;
  std::size_t flushed_factors_ = 0;
  graph::Values pending_values_;
  std::map<std::uint64_t, std::vector<Sighting>> waiting_;  // unknown landmarks seen once
  std::set<std::uint64_t> in_graph_;
  std::set<std::uint64_t> retired_;  // marginalised landmarks
  long rejected_observations_ = 0;
  long retired_landmarks_ = 0;
  // Projection factors per unknown landmark in the graph.
  std::map<std::uint64_t, std::vector<graph::FactorPtr>> projections_;
};

}  // namespace cobsp::estimation
