// Scenario files: a world, a team of robots with their paths and sensors,
// the run length and the Monte Carlo count, in JSON (docs/scenarios.md
// documents every field; sim/scenarios/ holds the thesis's experiments).
// Variants are JSON merge patches (RFC 7386) over the base scenario, e.g.
// E1's prior sigmas or E4's three trajectories. An unknown or invalid field
// is an error naming the file, the field and why.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cobsp_sim/sensors.hpp"
#include "cobsp_sim/world.hpp"
#include "motion/heading_motion.hpp"
#include "planning/objectives.hpp"

namespace cobsp::sim {

enum class RobotRole : std::uint8_t { kStrategic, kExpendable };

struct RobotScenario {
  std::uint32_t id = 1;
  RobotRole role = RobotRole::kStrategic;
  std::string goal;  // a goal region's name, or empty
  motion::MotionSpec motion;
  // Its sensors: the scenario's, with the robot's own overrides (the rates
  // are the team's: keyframes are taken in lockstep).
  ImuSpec imu;
  CameraSpec camera;
  // Prior of the estimator at keyframe 0 (its mean is the truth perturbed
  // by these sigmas, drawn per run).
  Eigen::Matrix<double, 6, 1> pose_prior_sigmas =
      (Eigen::Matrix<double, 6, 1>() << 0.01, 0.01, 0.01, 1, 1, 1).finished();  // rad, m
  double velocity_prior_sigma = 0.1;                                            // m/s
};

struct EstimatorScenario {
  bool incremental = true;  // false: a batch solve at every keyframe (slower)
  graph::RobustLoss pixel_loss = graph::RobustLoss::kNone;  // on projection factors
  double pixel_loss_threshold = 1.345;                      // whitened
  double outlier_gate_px = 0.0;                             // 0: off
  // Re-linearisation checked at every keyframe: the online estimates and
  // covariances are what is evaluated, and with the library's default (every
  // 25th) they lag (docs/results.md).
  graph::IncrementalOptions incremental_options = [] {
    graph::IncrementalOptions o;
    o.relinearize_every = 1;
    return o;
  }();
};

// What a scenario fixes for its closed-loop runs (closed_loop_options()
// applies it over the library's defaults).
struct PlanningScenario {
  planning::ObjectiveOptions objective;
  std::optional<double> replan_period;          // s
  std::optional<double> expendable_stop_sigma;  // m
  // s, the closed loop's run length (routes through regions are longer
  // than the passive paths); the file's duration_s when unset.
  std::optional<double> duration;
};

struct Scenario {
  std::string file;  // where it was read from
  std::string name, experiment, description;
  std::uint64_t seed = 1;  // world and base of the runs' seeds
  double duration = 60.0;  // s
  WorldSpec world;
  ImuSpec imu;
  CameraSpec camera;
  MutualObservationSpec mutual;
  EstimatorScenario estimator;
  PlanningScenario planning;
  std::vector<RobotScenario> robots;
  int monte_carlo_runs = 1;           // the documented count
  int ci_runs = 1;                    // the reduced count CI runs
  std::vector<std::string> variants;  // names, in file order
  nlohmann::json source;              // the parsed file, for variants
  std::string variant;                // the variant applied, or empty

  const RobotScenario* robot(std::uint32_t id) const;
  int imu_per_keyframe() const;
  int keyframes() const;  // including keyframe 0
};

Result<Scenario> load_scenario(const std::string& path);
Result<Scenario> parse_scenario(const nlohmann::json& j, const std::string& file);
// The scenario with the named variant's patch applied (and re-validated).
Result<Scenario> with_variant(const Scenario& base, const std::string& variant);

}  // namespace cobsp::sim
