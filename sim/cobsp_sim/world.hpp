// Synthetic worlds (thesis §5): ground landmarks scattered at a density
// over an area, and named regions. Frames: W is ENU, z up, ground at z = 0.
//
// Regions: known (their landmarks come with a prior of the region's sigma:
// the a priori known regions, thesis 4.22), dark (texture-less: no
// landmarks), goal, obstacle (for the roadmap).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "estimation/team_estimator.hpp"

namespace cobsp::sim {

struct Rect {
  double x_min = 0, y_min = 0, x_max = 0, y_max = 0;  // m
  bool contains(double x, double y) const {
    return x >= x_min && x <= x_max && y >= y_min && y <= y_max;
  }
  double area() const { return (x_max - x_min) * (y_max - y_min); }
  Eigen::Vector2d center() const { return {(x_min + x_max) / 2, (y_min + y_max) / 2}; }
  bool valid() const { return x_max > x_min && y_max > y_min; }
};

enum class RegionKind : std::uint8_t { kKnown, kDark, kGoal, kObstacle };
const char* to_string(RegionKind kind);

struct Region {
  std::string name;
  RegionKind kind = RegionKind::kKnown;
  Rect area;
  double prior_sigma = 0.0;  // m, known regions: sigma of their landmarks' priors
};

struct WorldSpec {
  Rect area;                          // where landmarks are scattered
  double landmark_density = 0.00234;  // landmarks per m^2
  double landmark_init_sigma = 1.0;   // m, error of unknown landmarks' initial guesses
  std::vector<Region> regions;
  Status validate() const;
  const Region* region(const std::string& name) const;
};

struct Landmark {
  std::uint64_t id = 0;
  Eigen::Vector3d p_W;
  int known_region = -1;  // index in WorldSpec::regions of the known region it lies in, or -1
};

struct World {
  WorldSpec spec;
  std::vector<Landmark> landmarks;

  // The map the estimator gets: known landmarks at their true position with
  // their region's prior; unknown ones with an initial guess off by
  // landmark_init_sigma (drawn from the seed), as triangulation would give.
  std::map<std::uint64_t, estimation::KnownOrInitialLandmark> estimator_map(
      std::uint64_t seed) const;
};

// Landmark count = density x area (rounded), uniform over the area, none in
// dark regions. Deterministic in (spec, seed).
Result<World> generate_world(const WorldSpec& spec, std::uint64_t seed);

}  // namespace cobsp::sim
