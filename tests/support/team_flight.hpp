// Two robots flown through a small world with a coarse known region and
// batch-solved: a current belief to plan from (planning tests).
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <memory>

#include "cobsp_sim/sensors.hpp"
#include "planning/candidates.hpp"
#include "planning/future_belief.hpp"

namespace cobsp::test {

using graph::Key;

// How the team flies: robots 1 and 2 (and 3, 40 m beside robot 1, if
// asked); robot 2 may stop adding keyframes some before the others (robots
// whose current keyframes differ).
struct TeamFlightSpec {
  int robots = 2;  // 2 or 3
  int robot2_behind = 0;
  // Conditioning. With the defaults the normal equations have condition
  // ~1e9 (Jacobi-scaled): dead reckoning keyframe to keyframe is known to
  // ~1e-3 m while the absolute position is uncertain by metres, and the
  // calibration chain is near-rigid. A noisier IMU (its white-noise
  // densities times imu_noise_scale, the simulated IMU and the estimator's
  // model alike) and a looser calibration walk (the estimator's, per
  // second; 0: the library's default) make them well-conditioned enough for
  // double precision to show the algebra exact to ~1e-10.
  double imu_noise_scale = 1.0;
  double accel_bias_rw_cov = 0.0;  // (m/s^2)^2 / s
  double gyro_drift_rw_cov = 0.0;  // (rad/s)^2 / s
};

// A flight whose planning problems are well-conditioned (~6e4 with every
// landmark a planning landmark, against ~4e9 for the default flight): for
// tests of exactness beyond what the default's conditioning lets double
// precision show.
inline TeamFlightSpec well_conditioned() {
  return {.imu_noise_scale = 30, .accel_bias_rw_cov = 1e-6, .gyro_drift_rw_cov = 1e-10};
}

// The robots flown for `keyframes` keyframes through a small world with a
// coarse known region, batch-solved; then nominal candidate paths onward.
struct TeamFlight {
  sim::World world;
  std::map<std::uint32_t, estimation::RobotOptions> robots;
  std::unique_ptr<estimation::TeamEstimator> team;
  std::map<std::uint32_t, motion::Trajectory> truth;
  int keyframes = 8;  // robot 2's: keyframes - robot2_behind
  int robot2_behind = 0;
  int keyframes_of(std::uint32_t r) const { return r == 2 ? keyframes - robot2_behind : keyframes; }
};

inline TeamFlight make_setup(TeamFlightSpec flight = {}) {
  TeamFlight s;
  s.robot2_behind = flight.robot2_behind;
  sim::WorldSpec spec;
  spec.area = {-100, -300, 900, 300};
  spec.regions.push_back({"known", sim::RegionKind::kKnown, {400, -300, 600, -150}, 0.5});
  s.world = *sim::generate_world(spec, 3);
  sim::ImuSpec imu;
  imu.accel_noise_density *= flight.imu_noise_scale;
  imu.gyro_noise_density *= flight.imu_noise_scale;
  sim::CameraSpec camera;
  camera.intrinsics_extrinsics.R_BC = sim::CameraSpec::downward();
  estimation::SmootherOptions smoother;  // batch: marginals at the estimate
  s.team = std::make_unique<estimation::TeamEstimator>(smoother, s.world.estimator_map(9));
  for (std::uint32_t r = 1; r <= static_cast<std::uint32_t>(flight.robots); ++r) {
    motion::MotionSpec m;
    const double start_y[] = {0, -40, 40}, goal_y[] = {0, -250, 250};
    m.start_xy = Eigen::Vector2d(0, start_y[r - 1]);
    m.waypoints = {{800, goal_y[r - 1]}};
    s.truth[r] = *motion::fly(m, 40.0, 0.005);
    estimation::RobotOptions o;
    o.robot = r;
    o.imu = imu.noise_model();
    if (flight.accel_bias_rw_cov > 0) o.imu.accel_bias_rw_cov = flight.accel_bias_rw_cov;
    if (flight.gyro_drift_rw_cov > 0) o.imu.gyro_drift_rw_cov = flight.gyro_drift_rw_cov;
    o.camera = camera.intrinsics_extrinsics;
    o.calibration_prior_sigmas << 5e-5, 5e-5, 5e-5, 0.1, 0.1, 0.1;
    s.robots[r] = o;
  }
  std::map<std::uint32_t, sim::ImuRun> imu_runs;
  std::map<std::uint32_t, sim::Rng> cam;
  for (auto& [r, t] : s.truth) {
    sim::Rng rng(5, sim::Stream::kImuNoise, r);
    imu_runs[r] = sim::measure_imu(imu, t, rng);
    cam.emplace(r, sim::Rng(5, sim::Stream::kCamera, r));
  }
  for (int k = 0; k < s.keyframes; ++k) {
    for (auto& [r, t] : s.truth) {
      if (k >= s.keyframes_of(r)) continue;
      const auto& x = t.samples[static_cast<std::size_t>(k * 200)].x;
      const auto obs = sim::observe(camera, s.world, x, cam.at(r));
      if (k == 0) {
        EXPECT_TRUE(s.team->add_robot(s.robots[r], x, obs));
      } else {
        for (int n = (k - 1) * 200; n < k * 200; ++n) {
          const auto& m = imu_runs[r].samples[static_cast<std::size_t>(n)];
          EXPECT_TRUE(s.team->feed_imu(r, m.f_B, m.w_B, m.dt));
        }
        EXPECT_TRUE(s.team->add_keyframe(r, obs));
      }
    }
  }
  EXPECT_TRUE(s.team->solve().ok());
  return s;
}

// The nominal path of robot r from its current estimate along its truth's
// motion for `steps` keyframes.
inline planning::CandidatePath nominal_path(const TeamFlight& s, std::uint32_t r, int steps) {
  planning::CandidatePath p;
  p.robot = r;
  p.first_keyframe = s.keyframes_of(r) - 1;
  const auto est = s.team->estimate();
  const motion::Trajectory& t = s.truth.at(r);
  planning::NominalKeyframe k0;
  k0.x =
      est.get<geometry::NavState>(Key::nav_state(r, static_cast<std::uint64_t>(p.first_keyframe)));
  p.keyframes.push_back(k0);
  for (int k = 1; k <= steps; ++k) {
    planning::NominalKeyframe kf;
    const int end = (p.first_keyframe + k) * 200;
    kf.x = t.samples[static_cast<std::size_t>(end)].x;
    for (int n = end - 200; n < end; ++n) {
      const auto& s_n = t.samples[static_cast<std::size_t>(n)];
      Eigen::Matrix<double, 7, 1> sample;
      sample << s_n.f_B, s_n.w_B, t.dt;
      kf.imu.push_back(sample);
    }
    p.keyframes.push_back(kf);
  }
  return p;
}

// The flight's planning landmarks: mapped ones at their estimates, the
// others with a 0.5 m prior — only the known region's, or every landmark.
inline std::map<std::uint64_t, planning::PlanningLandmark> planning_landmarks(
    const TeamFlight& s, bool every_landmark = false) {
  const graph::Values current = s.team->estimate();
  std::map<std::uint64_t, planning::PlanningLandmark> out;
  for (const sim::Landmark& l : s.world.landmarks) {
    const Key k = Key::landmark(l.id);
    if (current.contains(k)) {
      out[l.id] = {current.get<graph::Point3>(k).p_W, 0.0};
    } else if (every_landmark || l.known_region >= 0) {
      out[l.id] = {l.p_W, 0.5};
    }
  }
  return out;
}

// Planning on the flight: its mapped landmarks and the known region's as
// planning landmarks (or every landmark, unmapped ones with a 0.5 m prior),
// and six candidates per robot (3 straight, 3 via the known region) to a
// goal beyond it.
struct FlightPlanning {
  planning::FutureBeliefOptions future;
  std::vector<std::vector<planning::CandidatePath>> candidates;
  Eigen::AlignedBox2d goal;
};

inline FlightPlanning flight_candidates(const TeamFlight& s, double relative_pose_distance,
                                        bool every_landmark = false) {
  FlightPlanning p;
  const graph::Values current = s.team->estimate();
  p.future.landmarks = planning_landmarks(s, every_landmark);
  p.future.relative_pose_distance = relative_pose_distance;
  p.future.max_observations_per_keyframe = 12;
  planning::RoadmapOptions ro;
  ro.bounds = Eigen::AlignedBox2d(Eigen::Vector2d(-100, -300), Eigen::Vector2d(900, 300));
  ro.milestones = 200;
  auto map = planning::Roadmap::build(ro);
  EXPECT_TRUE(map) << map.status().to_string();
  planning::CandidateOptions co;
  co.straight = 3;
  co.per_via_region = 3;
  co.straight_spacing = 40;
  const planning::ViaRegion known{
      "known", Eigen::AlignedBox2d(Eigen::Vector2d(400, -300), Eigen::Vector2d(600, -150))};
  p.goal = Eigen::AlignedBox2d(Eigen::Vector2d(560, -60), Eigen::Vector2d(660, 60));
  for (const auto& [r, options] : s.robots) {
    const int k = s.keyframes_of(r) - 1;
    const auto x = current.get<geometry::NavState>(Key::nav_state(r, k));
    const auto c = current.get<geometry::ImuCalibration>(Key::calibration(r, k));
    const Eigen::Vector2d xy = x.p_WB.head<2>();
    auto routes = planning::candidate_routes(*map, xy, p.goal.center(), {known}, co);
    EXPECT_TRUE(routes) << routes.status().to_string();
    std::vector<planning::CandidatePath> list;
    motion::MotionSpec m;
    m.max_turn_rate = 0.1;
    for (const auto& route : *routes) {
      list.push_back(*planning::discretise(route, {r, k, xy, std::atan2(x.v_WB.y(), x.v_WB.x())}, m,
                                           p.goal, c, Eigen::Vector3d(0, 0, -9.81), co));
    }
    p.candidates.push_back(std::move(list));
  }
  return p;
}

}  // namespace cobsp::test
