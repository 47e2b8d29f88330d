#include "planning/candidates.hpp"

#include <cmath>
#include <numbers>

namespace cobsp::planning {

Status CandidateOptions::validate() const {
  if (straight < 0 || per_via_region < 0 || straight + per_via_region == 0) {
    return invalid_argument(
        "CandidateOptions: straight and per_via_region must be >= 0, not both 0");
  }
  if (!(straight_spacing > 0) || !(region_margin >= 0 && region_margin < 0.5)) {
    return invalid_argument(
        "CandidateOptions: straight_spacing must be > 0 m and region_margin in [0, 0.5)");
  }
  if (!(keyframe_period > 0) || !(imu_period > 0 && imu_period <= keyframe_period) ||
      std::abs(keyframe_period / imu_period - std::round(keyframe_period / imu_period)) > 1e-6) {
    return invalid_argument(
        "CandidateOptions: keyframe_period must be a whole number of imu_period > 0");
  }
  if (!(horizon >= keyframe_period && horizon < 1e5)) {
    return invalid_argument("CandidateOptions.horizon must be in [keyframe_period, 1e5) s");
  }
  return Status::ok();
}

Result<std::vector<CandidateRoute>> candidate_routes(const Roadmap& roadmap,
                                                     const Eigen::Vector2d& start,
                                                     const Eigen::Vector2d& goal,
                                                     const std::vector<ViaRegion>& via_regions,
                                                     const CandidateOptions& options) {
  if (Status s = options.validate(); !s) return s;
  std::vector<CandidateRoute> out;
  std::string first_error;
  auto add = [&](const std::string& family, const std::vector<Eigen::Vector2d>& points) {
    auto path = roadmap.path(points);
    if (!path) {
      if (first_error.empty()) first_error = family + ": " + path.status().message();
      return;
    }
    CandidateRoute route{family, {path->begin() + 1, path->end()}};
    for (const CandidateRoute& r : out) {
      if (r.waypoints.size() == route.waypoints.size() &&
          std::equal(r.waypoints.begin(), r.waypoints.end(), route.waypoints.begin(),
                     [](const auto& a, const auto& b) { return (a - b).norm() < 1.0; })) {
        return;
      }
    }
    out.push_back(std::move(route));
  };
  // Straight: offsets 0, +s, -s, +2s, ... sideways at half-way.
  const Eigen::Vector2d mid = 0.5 * (start + goal);
  const Eigen::Vector2d dir = (goal - start).normalized();
  const Eigen::Vector2d side(-dir.y(), dir.x());
  for (int i = 0; i < options.straight; ++i) {
    const int n = (i + 1) / 2;
    const double offset = (i % 2 == 1 ? 1.0 : -1.0) * n * options.straight_spacing;
    if (i == 0) {
      add("straight", {start, goal});
    } else if (roadmap.valid(mid + offset * side)) {
      add("straight", {start, mid + offset * side, goal});
    }
  }
  // Via regions: a cols x rows grid of via points inside each region.
  for (const ViaRegion& region : via_regions) {
    const int n = options.per_via_region;
    if (n == 0) continue;
    const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
    const int rows = (n + cols - 1) / cols;
    const Eigen::Vector2d lo = region.area.min() + options.region_margin * region.area.sizes();
    const Eigen::Vector2d span = (1 - 2 * options.region_margin) * region.area.sizes();
    for (int i = 0; i < n; ++i) {
      const int c = i % cols, r = i / cols;
      const Eigen::Vector2d via =
          lo + Eigen::Vector2d(cols == 1 ? 0.5 : static_cast<double>(c) / (cols - 1),
                               rows == 1 ? 0.5 : static_cast<double>(r) / (rows - 1))
                   .cwiseProduct(span);
      if (roadmap.valid(via)) add("via " + region.name, {start, via, goal});
    }
  }
  if (out.empty()) {
    return invalid_argument("candidate routes: none found (" + first_error + ")");
  }
  return out;
}

Result<CandidatePath> discretise(const CandidateRoute& route, const PathStart& start,
                                 const motion::MotionSpec& motion,
                                 const Eigen::AlignedBox2d& goal_area,
                                 const geometry::ImuCalibration& calibration,
                                 const Eigen::Vector3d& gravity_W,
                                 const CandidateOptions& options) {
  if (Status s = options.validate(); !s) return s;
  motion::MotionSpec spec = motion;
  spec.start_xy = start.xy;
  spec.start_heading = start.heading;
  spec.waypoints = route.waypoints;
  auto flown = motion::fly(spec, options.horizon, options.imu_period, gravity_W);
  if (!flown) return flown.status().with_context("candidate route " + route.family);
  const auto per =
      static_cast<std::size_t>(std::lround(options.keyframe_period / options.imu_period));
  CandidatePath path;
  path.robot = start.robot;
  path.first_keyframe = start.keyframe;
  path.waypoints_missed = flown->waypoints_missed;
  NominalKeyframe k0;
  k0.x = flown->samples.front().x;
  path.keyframes.push_back(k0);
  for (std::size_t end = per; end < flown->samples.size(); end += per) {
    NominalKeyframe kf;
    kf.x = flown->samples[end].x;
    kf.imu.reserve(per);
    for (std::size_t n = end - per; n < end; ++n) {
      const motion::TruthSample& s = flown->samples[n];
      Eigen::Matrix<double, 7, 1> m;
      m << s.f_B + calibration.accel_bias, s.w_B + calibration.gyro_drift, options.imu_period;
      kf.imu.push_back(m);
    }
    path.keyframes.push_back(std::move(kf));
    if (goal_area.contains(Eigen::Vector2d(path.keyframes.back().x.p_WB.head<2>()))) break;
  }
  return path;
}

double heading_change(const CandidatePath& path) {
  double total = 0;
  for (std::size_t k = 1; k < path.keyframes.size(); ++k) {
    const Eigen::Matrix3d dR = path.keyframes[k - 1].x.R_WB.transpose() * path.keyframes[k].x.R_WB;
    total += std::abs(std::atan2(dR(1, 0), dR(0, 0)));
  }
  return total;
}

}  // namespace cobsp::planning
