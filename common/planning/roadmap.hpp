// A probabilistic roadmap over the plane the robots fly in (thesis §5.2.2).
// OMPL's PRM samples collision-free milestones and connects each to its
// nearest neighbours by collision-free segments; the milestones come from a
// Halton sequence, so the same options give the same roadmap. We copy its
// graph and answer our own queries on it: OMPL's PRM cannot add query states
// to a built roadmap nor enumerate paths, and its solve() grows the roadmap
// until a time limit. A query connects its points to their nearest visible
// milestones, runs Dijkstra leg by leg through the via points, and shortens
// the result by shortcuts (the robot flies straight between waypoints).
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "core/status.hpp"

namespace cobsp::planning {

struct RoadmapOptions {
  Eigen::AlignedBox2d bounds;                  // m, where the robots may fly
  std::vector<Eigen::AlignedBox2d> obstacles;  // m, no-fly boxes
  int milestones = 500;                        // roadmap size
  double check_resolution = 5.0;               // m, segment collision-check step
  int connect_nearest = 10;                    // query points: nearest visible milestones tried
  Status validate() const;
};

class Roadmap {
 public:
  static Result<Roadmap> build(const RoadmapOptions& options);

  std::size_t milestone_count() const { return milestones_.size(); }
  std::size_t edge_count() const;
  const std::vector<Eigen::Vector2d>& milestones() const { return milestones_; }
  bool valid(const Eigen::Vector2d& p) const;
  bool valid_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;

  // The shortest roadmap path through points[0], points[1], ... (start, via
  // points, end), shortcut leg by leg; the via points stay waypoints.
  // Error if a point is invalid or a leg is unreachable.
  Result<std::vector<Eigen::Vector2d>> path(const std::vector<Eigen::Vector2d>& points) const;

 private:
  Result<std::vector<Eigen::Vector2d>> leg(const Eigen::Vector2d& a,
                                           const Eigen::Vector2d& b) const;
  RoadmapOptions options_;
  std::vector<Eigen::Vector2d> milestones_;
  std::vector<std::vector<std::pair<int, double>>> adjacency_;  // (milestone, length m)
};

}  // namespace cobsp::planning
