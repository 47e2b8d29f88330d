// A passive run: every robot flies its fixed waypoint path (no planning),
// the synthetic IMU and camera data go to the team estimator keyframe by
// keyframe, and each keyframe's online estimate is recorded against the
// truth: error, marginal covariance, NEES, calibration and its covariance,
// and the cross-covariance between robots.
#pragma once

#include <functional>
#include <memory>
#include <set>
#include <vector>

#include "cobsp_sim/scenario.hpp"

namespace cobsp::sim {

struct KeyframeRecord {
  std::uint32_t robot = 0;
  int keyframe = 0;
  double t = 0.0;  // s
  Eigen::Vector3d p_true, p_est, v_true, v_est;
  double rotation_error = 0.0;  // rad, |Log(R_true^T R_est)|
  Eigen::Matrix3d P_position;   // m^2
  Eigen::Vector3d bias_true, bias_est, drift_true, drift_est;
  Eigen::Matrix3d P_bias, P_drift;
  double nees_position = 0.0, nees_bias = 0.0, nees_drift = 0.0;  // each chi-square(3)
  // Frobenius norm of the position cross-covariance with the first other
  // robot (m^2), 0 for a single robot.
  double cross_position = 0.0;
  int observations = 0, known_observations = 0;
};

struct RobotPath {
  std::uint32_t robot = 0;
  std::vector<Eigen::Vector3d> truth;     // per keyframe
  std::vector<Eigen::Vector3d> estimate;  // per keyframe (online)
  double length = 0.0;                    // m, true path flown
  // For a robot with a goal: the first keyframe inside the goal region and
  // the path flown until then (-1 if never reached).
  int goal_keyframe = -1;
  double length_to_goal = -1.0;
};

struct RunResult {
  std::uint64_t seed = 0;
  std::vector<KeyframeRecord> records;  // by keyframe, then robot
  std::vector<RobotPath> paths;
  double seconds = 0.0;
  long retired_landmarks = 0;  // the estimator's, at the end (TeamEstimator)
};

// Progress: (keyframes done, total).
using Progress = std::function<void(int, int)>;

Result<RunResult> run_passive(const Scenario& scenario, const World& world, std::uint64_t seed,
                              const Progress& progress = {});

// The team's estimator after the same passive flight through keyframe
// `last_keyframe` (0-based): a mid-flight belief to plan from, for
// benchmarks and tests.
Result<std::unique_ptr<estimation::TeamEstimator>> team_after_passive(const Scenario& scenario,
                                                                      const World& world,
                                                                      std::uint64_t seed,
                                                                      int last_keyframe);

// Shared by passive and closed-loop runs: a robot's estimator options from
// the scenario, its prior mean at keyframe 0 (the truth perturbed by the
// prior, drawn from the seed), and its record at a keyframe (slot: its
// place in the joint marginal of every robot's [x, c], 15 each).
estimation::RobotOptions robot_options(const Scenario& scenario, const RobotScenario& robot);
geometry::NavState prior_mean(const estimation::RobotOptions& options,
                              const geometry::NavState& truth, std::uint64_t seed);
KeyframeRecord make_record(std::uint32_t robot, int keyframe, double t,
                           const geometry::NavState& truth, const geometry::ImuCalibration& true_c,
                           const geometry::NavState& estimate,
                           const geometry::ImuCalibration& calibration,
                           const Eigen::MatrixXd& joint, std::size_t slot, std::size_t slots);

// One robot's keyframe into the team: at keyframe 0 the robot with its
// prior (prior_mean) and observations; later, the IMU samples since its last
// keyframe (imu[0, count)) and the observations.
Status add_robot_keyframe(estimation::TeamEstimator& team, const estimation::RobotOptions& robot,
                          int keyframe, const geometry::NavState& truth, const ImuSample* imu,
                          std::size_t count, const std::vector<estimation::Observation>& obs,
                          std::uint64_t seed);

// Relative poses between every pair of robots within the scenario's mutual
// observation distance (true states, in the order of `robots`).
Status add_mutual_observations(const Scenario& scenario, const std::vector<std::uint32_t>& robots,
                               const std::vector<const geometry::NavState*>& truth,
                               estimation::TeamEstimator& team, Rng& rng, int keyframe);

// One robot's part of a team keyframe.
struct RobotKeyframeInput {
  const RobotScenario* spec = nullptr;
  const geometry::NavState* truth = nullptr;  // its true state at the keyframe
  const ImuSample* imu = nullptr;             // samples since its last keyframe
  std::size_t imu_count = 0;
  Rng* camera_rng = nullptr;
  const estimation::RobotOptions* options = nullptr;
};
// What each robot's camera saw at the keyframe (in input order).
struct TeamKeyframeObservations {
  std::vector<int> observed, observed_known;
};
// Ids of the landmarks in known regions.
std::set<std::uint64_t> known_landmark_ids(const World& world);
// Keyframe k of the whole team: each robot's observations of the world from
// its true state and its keyframe (add_robot_keyframe), the mutual
// observations (add_mutual_observations) and, in batch mode, the solve
// (TeamEstimator::solve_keyframe).
Result<TeamKeyframeObservations> add_team_keyframe(estimation::TeamEstimator& team,
                                                   const Scenario& scenario, const World& world,
                                                   const std::set<std::uint64_t>& known_ids,
                                                   const std::vector<RobotKeyframeInput>& robots,
                                                   Rng& mutual_rng, int keyframe,
                                                   std::uint64_t seed);

// The run seed of Monte Carlo run i.
std::uint64_t run_seed(const Scenario& scenario, int run);

}  // namespace cobsp::sim
