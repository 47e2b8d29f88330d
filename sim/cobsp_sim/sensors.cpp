#include "cobsp_sim/sensors.hpp"

#include <cmath>

#include "geometry/so3.hpp"

namespace cobsp::sim {

Status ImuSpec::validate() const {
  if (!(rate_hz >= 1 && rate_hz <= 10000))
    return invalid_argument("imu.rate_hz must be in [1, 10000]");
  for (double v : {accel_bias_sigma, gyro_drift_sigma, accel_noise_density, gyro_noise_density,
                   accel_bias_random_walk, gyro_drift_random_walk}) {
    if (!(v >= 0 && std::isfinite(v)))
      return invalid_argument("imu: sigmas and densities must be >= 0");
  }
  if (!(accel_noise_density > 0 && gyro_noise_density > 0)) {
    return invalid_argument("imu: noise densities must be > 0 (the estimator weights by them)");
  }
  return Status::ok();
}

imu::ImuNoise ImuSpec::noise_model() const {
  imu::ImuNoise n;
  n.accel_cov = accel_noise_density * accel_noise_density;
  n.gyro_cov = gyro_noise_density * gyro_noise_density;
  // A random constant still gets the library's small process noise (the
  // reference's values): a proper between factor, without making the
  // calibration chain so stiff that covariances lose digits.
  const imu::ImuNoise defaults;
  n.accel_bias_rw_cov =
      std::max(accel_bias_random_walk * accel_bias_random_walk, defaults.accel_bias_rw_cov);
  n.gyro_drift_rw_cov =
      std::max(gyro_drift_random_walk * gyro_drift_random_walk, defaults.gyro_drift_rw_cov);
  return n;
}

ImuRun measure_imu(const ImuSpec& spec, const motion::Trajectory& trajectory, Rng& rng) {
  geometry::ImuCalibration truth;
  for (int i = 0; i < 3; ++i) truth.gyro_drift(i) = spec.gyro_drift_sigma * rng.normal();
  for (int i = 0; i < 3; ++i) truth.accel_bias(i) = spec.accel_bias_sigma * rng.normal();
  return measure_imu(spec, trajectory, truth, rng);
}

ImuRun measure_imu(const ImuSpec& spec, const motion::Trajectory& trajectory,
                   const geometry::ImuCalibration& truth, Rng& rng) {
  ImuRun run;
  run.truth = truth;
  const double dt = trajectory.dt;
  const double sa = spec.accel_noise_density / std::sqrt(dt);
  const double sg = spec.gyro_noise_density / std::sqrt(dt);
  const bool walk = spec.accel_bias_random_walk > 0 || spec.gyro_drift_random_walk > 0;
  geometry::ImuCalibration c = run.truth;
  const std::size_t n = trajectory.samples.size() - 1;  // the last is the end state
  run.samples.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    const motion::TruthSample& s = trajectory.samples[k];
    ImuSample m;
    m.dt = dt;
    m.f_B = s.f_B + c.accel_bias + sa * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
    m.w_B = s.w_B + c.gyro_drift + sg * Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal());
    run.samples.push_back(m);
    if (walk) {
      run.truth_per_sample.push_back(c);
      const double qa = spec.accel_bias_random_walk * std::sqrt(dt);
      const double qg = spec.gyro_drift_random_walk * std::sqrt(dt);
      for (int i = 0; i < 3; ++i) c.accel_bias(i) += qa * rng.normal();
      for (int i = 0; i < 3; ++i) c.gyro_drift(i) += qg * rng.normal();
    }
  }
  return run;
}

Status CameraSpec::validate() const {
  const auto& c = intrinsics_extrinsics;
  if (!(c.fx > 0 && c.fy > 0) || !std::isfinite(c.cx) || !std::isfinite(c.cy)) {
    return invalid_argument("camera: fx, fy must be > 0 and cx, cy finite");
  }
  if (width < 1 || height < 1) return invalid_argument("camera: width and height must be >= 1");
  if (!((c.R_BC.transpose() * c.R_BC - geometry::Matrix3::Identity()).norm() < 1e-9 &&
        c.R_BC.determinant() > 0)) {
    return invalid_argument("camera: R_BC must be a rotation");
  }
  if (!(keyframe_rate_hz > 0 && keyframe_rate_hz <= 100)) {
    return invalid_argument("camera.keyframe_rate_hz must be in (0, 100]");
  }
  if (!(pixel_sigma > 0)) return invalid_argument("camera.pixel_sigma must be > 0");
  if (!(outlier_fraction >= 0 && outlier_fraction < 1)) {
    return invalid_argument("camera.outlier_fraction must be in [0, 1)");
  }
  return Status::ok();
}

geometry::Matrix3 CameraSpec::downward() {
  geometry::Matrix3 R;
  R << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  return R;
}

std::vector<estimation::Observation> observe(const CameraSpec& camera, const World& world,
                                             const geometry::NavState& x, Rng& rng) {
  const auto& c = camera.intrinsics_extrinsics;
  std::vector<estimation::Observation> out;
  for (const Landmark& l : world.landmarks) {
    const Eigen::Vector3d p_C = c.point_in_camera(x.R_WB, x.p_WB, l.p_W);
    if (p_C.z() <= 0) continue;
    const Eigen::Vector2d uv = c.pixel(p_C);
    const double u = uv.x(), v = uv.y();
    if (u < 0 || u >= camera.width || v < 0 || v >= camera.height) continue;
    estimation::Observation o;
    o.landmark_id = l.id;
    o.uv = Eigen::Vector2d(u + camera.pixel_sigma * rng.normal(),
                           v + camera.pixel_sigma * rng.normal());
    if (camera.outlier_fraction > 0 && rng.uniform(0, 1) < camera.outlier_fraction) {
      o.uv = Eigen::Vector2d(rng.uniform(0, camera.width), rng.uniform(0, camera.height));
    }
    out.push_back(o);
  }
  return out;
}

Status MutualObservationSpec::validate() const {
  if (!(max_distance >= 0 && std::isfinite(max_distance))) {
    return invalid_argument("mutual_observation.max_distance_m must be >= 0");
  }
  if (!(sigmas.array() > 0).all()) return invalid_argument("mutual_observation.sigmas must be > 0");
  return Status::ok();
}

RelativePose measure_relative_pose(const MutualObservationSpec& spec, const geometry::NavState& a,
                                   const geometry::NavState& b, Rng& rng) {
  RelativePose m;
  const geometry::Matrix3 R_AB = a.R_WB.transpose() * b.R_WB;
  const Eigen::Vector3d p_AB = a.R_WB.transpose() * (b.p_WB - a.p_WB);
  const Eigen::Vector3d dth(spec.sigmas(0) * rng.normal(), spec.sigmas(1) * rng.normal(),
                            spec.sigmas(2) * rng.normal());
  const Eigen::Vector3d dp(spec.sigmas(3) * rng.normal(), spec.sigmas(4) * rng.normal(),
                           spec.sigmas(5) * rng.normal());
  m.R_AB = R_AB * geometry::so3::exp(dth);
  m.p_AB = p_AB + R_AB * dp;
  return m;
}

}  // namespace cobsp::sim
