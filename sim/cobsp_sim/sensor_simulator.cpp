#include "cobsp_sim/sensor_simulator.hpp"

#include <cmath>

#include "cobsp_sim/passive_run.hpp"

namespace cobsp::sim {

namespace {
double heading_of(const geometry::NavState& x) { return std::atan2(x.R_WB(1, 0), x.R_WB(0, 0)); }
}  // namespace

SensorSimulator::SensorSimulator(const Scenario& scenario, const World& world, std::uint64_t seed,
                                 double segment)
    : scenario_(&scenario),
      world_(&world),
      seed_(seed),
      segment_(segment),
      dt_(1.0 / scenario.imu.rate_hz),
      per_keyframe_(static_cast<std::size_t>(scenario.imu_per_keyframe())),
      known_ids_(known_landmark_ids(world)),
      mutual_rng_(seed, Stream::kRelativePose) {}

Result<SensorSimulator> SensorSimulator::create(const Scenario& scenario, const World& world,
                                                std::uint64_t seed, double segment) {
  if (!(segment > 0 && std::isfinite(segment))) {
    return invalid_argument("sensor simulator: segment must be > 0 s");
  }
  SensorSimulator sim(scenario, world, seed, segment);
  for (const RobotScenario& r : scenario.robots) {
    RobotFlight f{&r,
                  robot_options(scenario, r),
                  r.motion.waypoints,
                  {},
                  0,
                  {},
                  {},
                  {},
                  Rng(seed, Stream::kImuNoise, r.id),
                  Rng(seed, Stream::kCamera, r.id)};
    for (int i = 0; i < 3; ++i)
      f.calibration.gyro_drift(i) = r.imu.gyro_drift_sigma * f.imu_rng.normal();
    for (int i = 0; i < 3; ++i)
      f.calibration.accel_bias(i) = r.imu.accel_bias_sigma * f.imu_rng.normal();
    f.truth.dt = sim.dt_;
    f.truth.gravity_W = scenario.imu.noise_model().gravity_W;
    sim.robots_.push_back(std::move(f));
  }
  for (RobotFlight& f : sim.robots_) {
    if (Status s = sim.extend(f, 0); !s)
      return s.with_context("robot " + std::to_string(f.spec->id));
  }
  return sim;
}

// Flies robot r from sample `from` along its route for a segment, replacing
// what followed; measures the new segment.
Status SensorSimulator::extend(RobotFlight& r, std::size_t from) const {
  motion::MotionSpec m = r.spec->motion;
  if (from > 0 || !r.truth.samples.empty()) {
    const geometry::NavState& x = r.truth.samples[from].x;
    m.start_xy = x.p_WB.head<2>();
    m.start_heading = heading_of(x);
  }
  // The waypoints the flight left behind by `from` are not flown again: a
  // flight carried on past its segment goes on along its route from where
  // it was on it, with what it has turned towards the next one since it
  // became the next (motion::fly gives it up after a full turn), summed as
  // fly sums it.
  std::size_t left = 0;
  while (left < r.route_left_at.size() && r.route_left_at[left] <= from) ++left;
  if (left > 0) r.next_since = r.route_left_at[left - 1];
  r.route.erase(r.route.begin(), r.route.begin() + static_cast<long>(left));
  m.waypoints = r.route;
  m.turned = 0.0;
  for (std::size_t n = r.next_since; n < from; ++n) m.turned += r.truth.samples[n].w_B.z() * dt_;
  auto seg = motion::fly(m, segment_, dt_, r.truth.gravity_W);
  if (!seg) return seg.status();
  r.route_left_at.clear();
  for (std::size_t n : seg->waypoints_left_at) r.route_left_at.push_back(from + n);
  const ImuRun imu = measure_imu(r.spec->imu, *seg, r.calibration, r.imu_rng);
  r.truth.samples.resize(from);
  r.imu.resize(from);
  for (std::size_t n = 0; n < seg->samples.size(); ++n) {
    motion::TruthSample s = seg->samples[n];
    s.t = static_cast<double>(from + n) * dt_;
    r.truth.samples.push_back(s);
  }
  r.imu.insert(r.imu.end(), imu.samples.begin(), imu.samples.end());
  return Status::ok();
}

Result<SensorSimulator::RobotFlight*> SensorSimulator::flight(std::uint32_t robot) {
  for (RobotFlight& f : robots_) {
    if (f.spec->id == robot) return &f;
  }
  return invalid_argument("sensor simulator: robot " + std::to_string(robot) + " is not flying");
}

Result<SimulatedKeyframe> SensorSimulator::sense(int keyframe) {
  if (keyframe != next_keyframe_) {
    return invalid_argument("sensor simulator: keyframe " + std::to_string(keyframe) + " asked, " +
                            std::to_string(next_keyframe_) + " is next");
  }
  const std::size_t sample = static_cast<std::size_t>(keyframe) * per_keyframe_;
  for (RobotFlight& r : robots_) {
    if (r.truth.samples.size() <= sample + per_keyframe_) {
      if (Status s = extend(r, sample); !s) return s;
    }
  }
  SimulatedKeyframe out;
  for (RobotFlight& r : robots_) {
    const geometry::NavState& x = r.truth.samples[sample].x;
    estimation::RobotSensorInput in;
    in.keyframe = keyframe;
    in.stamp = static_cast<double>(sample) * dt_;
    if (keyframe == 0) {
      in.initial_state = prior_mean(r.options, x, seed_);
    } else {
      for (std::size_t n = sample - per_keyframe_; n < sample; ++n) {
        Eigen::Matrix<double, 7, 1> v;
        v << r.imu[n].f_B, r.imu[n].w_B, r.imu[n].dt;
        in.imu.push_back(v);
      }
    }
    in.observations = observe(r.spec->camera, *world_, x, r.camera_rng);
    RobotTruth t{r.spec->id, keyframe,      in.stamp,
                 x,          r.calibration, static_cast<int>(in.observations.size()),
                 0};
    for (const auto& o : in.observations)
      t.known_observations += known_ids_.count(o.landmark_id) ? 1 : 0;
    out.sensors.push_back(std::move(in));
    out.truth.push_back(t);
  }
  if (scenario_->mutual.max_distance > 0) {
    for (std::size_t a = 0; a < robots_.size(); ++a) {
      for (std::size_t b = a + 1; b < robots_.size(); ++b) {
        const geometry::NavState& xa = out.truth[a].x;
        const geometry::NavState& xb = out.truth[b].x;
        if ((xa.p_WB - xb.p_WB).norm() > scenario_->mutual.max_distance) continue;
        const RelativePose m = measure_relative_pose(scenario_->mutual, xa, xb, mutual_rng_);
        out.sensors[a].mutual.push_back(
            {robots_[b].spec->id, m.p_AB, m.R_AB, scenario_->mutual.sigmas});
      }
    }
  }
  ++next_keyframe_;
  return out;
}

Status SensorSimulator::steer(const RouteCommand& command, bool from_now) {
  auto f = flight(command.robot);
  if (!f) return f.status();
  RobotFlight& r = **f;
  if (command.keyframe < 0 || command.keyframe >= next_keyframe_) {
    return invalid_argument("sensor simulator: a route for robot " + std::to_string(command.robot) +
                            " from keyframe " + std::to_string(command.keyframe) +
                            ", not one already sensed");
  }
  const std::size_t sample = static_cast<std::size_t>(command.keyframe) * per_keyframe_;
  const Eigen::Vector2d shift = (r.truth.samples[sample].x.p_WB - command.p_estimate).head<2>();
  r.route.clear();
  r.route_left_at.clear();
  for (const Eigen::Vector2d& w : command.waypoints) r.route.push_back(w + shift);
  const std::size_t last_sensed = static_cast<std::size_t>(next_keyframe_ - 1) * per_keyframe_;
  r.next_since = from_now ? last_sensed : sample;
  return extend(r, r.next_since);
}

}  // namespace cobsp::sim
