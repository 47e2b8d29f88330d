#include "motion/heading_motion.hpp"

#include <cmath>
#include <numbers>

#include "geometry/so3.hpp"

namespace cobsp::motion {

namespace {

double wrap(double a) {
  while (a > std::numbers::pi) a -= 2 * std::numbers::pi;
  while (a < -std::numbers::pi) a += 2 * std::numbers::pi;
  return a;
}

Eigen::Matrix3d rz(double heading) {
  Eigen::Matrix3d R;
  R << std::cos(heading), -std::sin(heading), 0, std::sin(heading), std::cos(heading), 0, 0, 0, 1;
  return R;
}

}  // namespace

Status MotionSpec::validate() const {
  if (!start_xy.allFinite() || !std::isfinite(start_heading) || !std::isfinite(turned)) {
    return invalid_argument("motion: start, heading and turn so far must be finite");
  }
  if (!(speed > 0 && speed < 1000))
    return invalid_argument("motion: speed_m_s must be in (0, 1000)");
  if (!(altitude > 0 && std::isfinite(altitude))) {
    return invalid_argument("motion: altitude_m must be > 0");
  }
  if (!(max_turn_rate > 0 && max_turn_rate < 10)) {
    return invalid_argument("motion: max_turn_rate must be in (0, 10) rad/s");
  }
  if (!(heading_gain > 0) || !(waypoint_radius > 0)) {
    return invalid_argument("motion: heading_gain and waypoint_radius_m must be > 0");
  }
  for (const auto& w : waypoints) {
    if (!w.allFinite()) return invalid_argument("motion: waypoints must be finite");
  }
  return Status::ok();
}

double Trajectory::length() const {
  double len = 0.0;
  for (std::size_t k = 1; k < samples.size(); ++k) {
    len += (samples[k].x.p_WB - samples[k - 1].x.p_WB).norm();
  }
  return len;
}

geometry::NavState Trajectory::state_at(double t) const {
  COBSP_CHECK(!samples.empty() && t >= 0 && t <= samples.back().t + 1e-9, "state_at: t in range");
  const auto k = std::min(static_cast<std::size_t>(t / dt), samples.size() - 1);
  const TruthSample& s = samples[k];
  const double tau = t - s.t;
  geometry::NavState x = s.x;
  const Eigen::Vector3d acc = s.x.R_WB * s.f_B + gravity_W;
  x.p_WB += s.x.v_WB * tau + 0.5 * acc * tau * tau;
  x.v_WB += acc * tau;
  x.R_WB = s.x.R_WB * geometry::so3::exp(s.w_B * tau);
  return x;
}

Result<Trajectory> fly(const MotionSpec& spec, double duration, double dt,
                       const Eigen::Vector3d& gravity_W) {
  if (Status s = spec.validate(); !s) return s;
  if (!(dt > 0 && dt <= 0.1) || !(duration > 0 && duration < 1e6)) {
    return invalid_argument("fly: need 0 < dt <= 0.1 s and 0 < duration < 1e6 s");
  }
  const long n = std::lround(duration / dt);
  Trajectory traj;
  traj.dt = dt;
  traj.gravity_W = gravity_W;
  traj.samples.reserve(static_cast<std::size_t>(n + 1));
  double heading = spec.start_heading;
  geometry::NavState x;
  x.R_WB = rz(heading);
  x.p_WB = Eigen::Vector3d(spec.start_xy.x(), spec.start_xy.y(), spec.altitude);
  x.v_WB = spec.speed * Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0);
  std::size_t next = 0;
  double turned = spec.turned;  // rad, net heading change since `next` became the next
  for (long k = 0; k < n; ++k) {
    while (next < spec.waypoints.size()) {
      if ((spec.waypoints[next] - x.p_WB.head<2>()).norm() <= spec.waypoint_radius) {
        ++traj.waypoints_reached;
      } else if (std::abs(turned) > 2 * std::numbers::pi) {
        ++traj.waypoints_missed;
      } else {
        break;
      }
      traj.waypoints_left_at.push_back(static_cast<std::size_t>(k));
      ++next;
      turned = 0.0;
    }
    double rate = 0.0;
    if (next < spec.waypoints.size()) {
      const Eigen::Vector2d to = spec.waypoints[next] - x.p_WB.head<2>();
      const double error = wrap(std::atan2(to.y(), to.x()) - heading);
      rate = std::clamp(spec.heading_gain * error, -spec.max_turn_rate, spec.max_turn_rate);
    }
    const double new_heading = heading + rate * dt;
    turned += rate * dt;
    const Eigen::Vector3d v_next =
        spec.speed * Eigen::Vector3d(std::cos(new_heading), std::sin(new_heading), 0.0);
    const Eigen::Vector3d a_W = (v_next - x.v_WB) / dt;  // total acceleration
    TruthSample s;
    s.t = static_cast<double>(k) * dt;
    s.x = x;
    s.w_B = Eigen::Vector3d(0.0, 0.0, rate);
    s.f_B = x.R_WB.transpose() * (a_W - gravity_W);
    traj.samples.push_back(s);
    // The discrete strapdown step (see the header).
    const Eigen::Vector3d acc = x.R_WB * s.f_B + gravity_W;
    x.p_WB += x.v_WB * dt + 0.5 * acc * dt * dt;
    x.v_WB += acc * dt;
    x.R_WB = x.R_WB * geometry::so3::exp(s.w_B * dt);
    heading = new_heading;
  }
  TruthSample last;
  last.t = static_cast<double>(n) * dt;
  last.x = x;
  traj.samples.push_back(last);
  return traj;
}

}  // namespace cobsp::motion
