// Future beliefs along candidate paths (thesis 4.5, 4.21-4.22): from the
// current joint belief, add the factors a path would produce — pre-integrated
// IMU from the nominal motion (with the calibration random walk), expected
// observations of mapped and a priori known landmarks visible from each
// future keyframe, relative poses where robots pass within a distance — at
// their nominal values (the maximum-likelihood observation assumption: no
// measurement values are needed, only where the factors are linearised).
//
// The current belief enters condensed onto the variables the future factors
// touch, in information form: Lambda_0 = (joint marginal)^-1 of the robots'
// current states and calibrations and of the landmarks the paths may see.
// That is exact: those variables separate the rest of the graph from the
// future ones (Schur complement). Planning code never needs the full graph.
#pragma once

#include <cstdint>
#include <limits>
#include <map>
#include <unordered_map>
#include <utility>
#include <vector>

#include "estimation/team_estimator.hpp"

namespace cobsp::planning {

using geometry::NavState;

// One future keyframe of a robot: its nominal state and the nominal IMU
// samples [f_B, w_B, dt] since the previous keyframe.
struct NominalKeyframe {
  NavState x;
  std::vector<Eigen::Matrix<double, 7, 1>> imu;
};

// A robot's candidate path, discretised into keyframes at the camera rate.
// keyframes[0] is the robot's current keyframe (no IMU samples).
struct CandidatePath {
  std::uint32_t robot = 0;
  int first_keyframe = 0;  // the current keyframe's index
  std::vector<NominalKeyframe> keyframes;
  int waypoints_missed = 0;  // its route's, given up by the flight (motion::fly)
  double length() const;     // m, along the nominal positions
  // At least two keyframes, every state finite, every keyframe after the
  // first with IMU samples, each finite with dt > 0; the message names the
  // first keyframe (and sample) that is not.
  Status validate() const;
};

// A landmark the robots can be expected to observe: a mapped one (a current
// variable, at its estimate) or an a priori known one not mapped yet (it
// enters with its prior).
struct PlanningLandmark {
  Eigen::Vector3d p_W;
  double prior_sigma = 0.0;  // m; 0: mapped (a current variable)
};

// Whether an observed planning landmark is a current variable (mapped, or
// known without a prior: linearised at its estimate in `current`) rather
// than a known one entering with its prior (at its prior position).
bool observes_current(const PlanningLandmark& lm, graph::Key l, const graph::Values& current);

struct FutureBeliefOptions {
  std::map<std::uint64_t, PlanningLandmark> landmarks;
  int image_width = 640, image_height = 480;  // pixels, for visibility
  double relative_pose_distance = 0.0;        // m; 0: no future relative poses
  // Future relative poses are predicted in the first this many future
  // keyframes of both robots only (each one keeps a keyframe on the fast
  // evaluator's boundary; robots flying side by side would keep hundreds).
  int relative_pose_keyframes = 10;
  // Expected observations per future keyframe, at most (0: every landmark in
  // view). Landmarks observed at the previous keyframe are kept first (a
  // tracker's feature budget), the rest taken in id order (ids are spread at
  // random over the world). Keeps the future belief small.
  int max_observations_per_keyframe = 0;
  Eigen::Matrix<double, 6, 1> relative_pose_sigmas =
      (Eigen::Matrix<double, 6, 1>() << 1e-3, 1e-3, 1e-3, 0.1, 0.1, 0.1).finished();
  Status validate() const;
};

// The planning landmarks binned on the ground plane, so that a keyframe's
// view is searched among those under its camera's footprint instead of
// projecting all of them (late in a flight thousands are mapped, and every
// candidate's every keyframe asks). Only a prefilter: the projection test
// stays exact, and the landmarks come back in id order, as the map gives
// them. Built once for a set of landmarks (which it points into: they must
// outlive it); safe to query from several threads.
class LandmarkIndex {
 public:
  using Entry = std::pair<std::uint64_t, const PlanningLandmark*>;
  explicit LandmarkIndex(const std::map<std::uint64_t, PlanningLandmark>& landmarks);
  // The landmarks that a camera at x may see: inside the pyramid from the
  // camera centre through the image corners, cut at the lowest landmark's
  // height; all of them when a corner ray does not point down. Either all
  // of them or `scratch`, filled.
  const std::vector<Entry>& near(const graph::PinholeCamera& cam, const NavState& x, int width,
                                 int height, std::vector<Entry>& scratch) const;

 private:
  static constexpr double kCell = 50.0;  // m
  static long cell_of(double v);
  static std::int64_t cell_key(long i, long j);
  std::vector<Entry> all_;
  std::unordered_map<std::int64_t, std::vector<Entry>> cells_;
  double z_min_ = std::numeric_limits<double>::infinity();
};

// The landmarks each keyframe of a path is expected to observe, with their
// pixels (index k: keyframe k; none at 0): those in view, within the
// options' budget per keyframe. What future_factors projects; computed once
// per candidate where several need it.
using ExpectedObservations = std::vector<std::vector<std::pair<std::uint64_t, Eigen::Vector2d>>>;
ExpectedObservations expected_observations(const CandidatePath& path,
                                           const graph::PinholeCamera& camera,
                                           const LandmarkIndex& index,
                                           const FutureBeliefOptions& options);

// The future factors of a set of candidates (one per robot, or fewer), with
// the nominal values of the new variables.
struct FutureFactors {
  std::vector<graph::FactorPtr> factors;
  graph::Values nominal;                    // future states, calibrations (landmarks are current)
  std::vector<graph::Key> touched_current;  // current variables the factors touch
};

// Robot options give the IMU noise, camera and pixel noise of each robot.
// Known landmarks not mapped yet get their prior factor once, however many
// paths see them. An error when a path's IMU samples do not pre-integrate
// into a factor (CandidatePath::validate passed, yet e.g. samples so large
// that the covariance overflows), naming the robot and keyframe.
// `observations` (one per path, from expected_observations with the
// path's robot's camera and these options): what the paths see, instead of
// finding it again.
Result<FutureFactors> future_factors(
    const std::vector<const CandidatePath*>& paths,
    const std::map<std::uint32_t, estimation::RobotOptions>& robots, const graph::Values& current,
    const FutureBeliefOptions& options,
    const std::vector<const ExpectedObservations*>& observations = {});

// Its touched_current for one path alone from what it is expected to
// observe, without the factors (no IMU pre-integrated, no Jacobian): the
// same keys, from the same rule.
std::vector<graph::Key> future_touched_current(const CandidatePath& path,
                                               const ExpectedObservations& observations,
                                               const graph::Values& current,
                                               const FutureBeliefOptions& options);

// How a path's future states move with its current state and calibration
// when its IMU is noiseless: the future IMU factors held at zero residual
// (every future state then follows from x_0 and the calibration, which
// stays constant). Entry k is d x_k / d [x_0 (9), c_0 (6)] in tangent
// layouts (entry 0: [I 0]), from the factors' own Jacobians at their
// linearisation point: x_0 at `x0` (the current estimate), the later states
// at their nominal values, every calibration at `calibration`. What a lower
// bound that only adds information propagates with (the limit of shrinking
// IMU noise). An error when a keyframe's samples do not pre-integrate,
// naming it.
Result<std::vector<Eigen::Matrix<double, 9, 15>>> noiseless_state_jacobians(
    const CandidatePath& path, const NavState& x0, const geometry::ImuCalibration& calibration,
    const imu::ImuNoise& noise);

// The relative poses alone (a subset of future_factors' output): between
// robots at the same keyframe index, within both candidates' first
// options.relative_pose_keyframes future keyframes, where their nominal
// positions are within options.relative_pose_distance.
std::vector<graph::FactorPtr> future_relative_poses(const std::vector<const CandidatePath*>& paths,
                                                    const FutureBeliefOptions& options);

// The current belief condensed onto `keys`: information matrix of their
// joint marginal, and the linearisation point.
struct CondensedBelief {
  std::vector<graph::Key> keys;
  Eigen::MatrixXd information;  // tangent layouts, in key order
  graph::Values values;
  static Result<CondensedBelief> from_marginal(std::vector<graph::Key> keys,
                                               const Eigen::MatrixXd& covariance,
                                               const graph::Values& values);
};

// Joint covariance of `targets` after adding `future` to `prior` (dense
// Cholesky of the condensed information matrix: the reference evaluator).
Result<Eigen::MatrixXd> future_covariance(const CondensedBelief& prior, const FutureFactors& future,
                                          const std::vector<graph::Key>& targets);

// The same joint covariance from the whitened Jacobians, in extended
// precision (long double) and square-root form, never forming normal
// equations: the prior enters as a square root of its covariance's inverse
// (Jacobi-scaled Cholesky of `prior_covariance` on `prior_keys`, tangent
// layouts in key order), each future factor as its Jacobian rows whitened in
// long double; the future states are eliminated by Householder QR from the
// last keyframe back, then the landmarks and the current keys. `values`
// holds the prior keys' linearisation point. What double-precision
// evaluators are measured against: its own error follows the Jacobian's
// condition number times long double's unit roundoff (5.4e-20).
Result<Eigen::MatrixXd> extended_precision_future_covariance(
    const std::vector<graph::Key>& prior_keys, const Eigen::MatrixXd& prior_covariance,
    const graph::Values& values, const FutureFactors& future,
    const std::vector<graph::Key>& targets);

}  // namespace cobsp::planning
