#include "io/raw_case.hpp"

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

namespace cobsp::io {
namespace {
using json = nlohmann::json;

Status bad(const std::string& path, int line, const std::string& what) {
  return invalid_argument(path + ":" + std::to_string(line) + ": " + what);
}

// Calls parse(stream, line number) for every non-comment line of a table.
template <class Parse>
Status for_each_row(const std::string& path, Parse&& parse) {
  std::ifstream in(path);
  if (!in) return invalid_argument("cannot read " + path);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    if (Status s = parse(ls, n); !s) return s;
  }
  return Status::ok();
}
}  // namespace

Result<RawCase> load_raw_case(const std::string& dir) {
  RawCase rc;
  rc.dir = dir;
  std::ifstream pin(dir + "/params.json");
  if (!pin) return invalid_argument("cannot read " + dir + "/params.json");
  json p;
  try {
    p = json::parse(pin);
    auto& o = rc.options;
    o.imu.accel_cov = p.at("gtsam_accelerometerCovariance").get<double>();
    o.imu.gyro_cov = p.at("gtsam_gyroscopeCovariance").get<double>();
    o.imu.integration_cov = p.at("gtsam_integrationCovariance").get<double>();
    o.imu.accel_bias_rw_cov = p.at("gtsam_biasAccCovariance").get<double>();
    o.imu.gyro_drift_rw_cov = p.at("gtsam_biasOmegaCovariance").get<double>();
    const json& cam = p.at("camera");
    o.camera.fx = cam.at("fx").get<double>();
    o.camera.fy = cam.at("fy").get<double>();
    o.camera.cx = cam.at("cx").get<double>();
    o.camera.cy = cam.at("cy").get<double>();
    const json& R = cam.at("body_P_cam").at("R");
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) o.camera.R_BC(r, c) = R.at(r).at(c).get<double>();
    const json& t = cam.at("body_P_cam").at("t");
    o.camera.p_BC = {t.at(0).get<double>(), t.at(1).get<double>(), t.at(2).get<double>()};
    o.pixel_sigma = p.at("pixel_sigma").get<double>();
    o.known_landmark_sigma = p.at("known_landmark_prior_sigma_m").get<double>();
    // The sigma lists must have their 6 entries (the error names the field).
    for (const char* key :
         {"prior_pose_sigmas_rot_rad_then_pos_m", "prior_bias_sigmas_acc_then_gyro"}) {
      if (!p.contains(key) || !p[key].is_array() || p[key].size() != 6) {
        return invalid_argument(dir + "/params.json: " + key + " needs 6 numbers");
      }
    }
    const json& ps = p.at("prior_pose_sigmas_rot_rad_then_pos_m");
    for (int i = 0; i < 6; ++i) o.pose_prior_sigmas(i) = ps.at(i).get<double>();
    o.velocity_prior_sigma = p.at("prior_vel_sigma_m_s").get<double>();
    const json& bs = p.at("prior_bias_sigmas_acc_then_gyro");
    for (int i = 0; i < 3; ++i) {
      o.calibration_prior_sigmas(i) = bs.at(3 + i).get<double>();  // drift = gyro
      o.calibration_prior_sigmas(3 + i) = bs.at(i).get<double>();  // bias = acc
    }
    rc.imu_dt = p.at("imu_dt_s").get<double>();
    rc.imu_per_keyframe = p.at("imu_per_keyframe").get<int>();
    const double speed = p.at("speed_m_s").get<double>();
    const double altitude = p.at("altitude_m").get<double>();
    // README section 2: p(0) = (0, 0, altitude), heading 0, v = speed along x.
    rc.x0.p_WB = {0, 0, altitude};
    rc.x0.v_WB = {speed, 0, 0};
    if (!(rc.imu_dt > 0) || !std::isfinite(rc.imu_dt) || rc.imu_per_keyframe < 1 ||
        !std::isfinite(speed) || !std::isfinite(altitude)) {
      return invalid_argument(dir +
                              "/params.json: imu_dt_s must be > 0, imu_per_keyframe >= 1, "
                              "speed_m_s and altitude_m finite");
    }
    if (!o.camera.R_BC.allFinite() || !o.camera.p_BC.allFinite() ||
        !(o.camera.R_BC * o.camera.R_BC.transpose()).isIdentity(1e-9) ||
        !(o.camera.fx > 0 && o.camera.fy > 0 && o.camera.cx > 0 && o.camera.cy > 0)) {
      return invalid_argument(dir +
                              "/params.json: camera needs fx, fy, cx, cy > 0 and a rotation "
                              "body_P_cam.R");
    }
    if (Status s = o.validate(); !s) return invalid_argument(dir + "/params.json: " + s.message());
  } catch (const std::exception& e) {
    return invalid_argument(dir + "/params.json: " + e.what());
  }
  const std::string imu_path = dir + "/imu.txt";
  if (Status s =
          for_each_row(imu_path,
                       [&](std::istringstream& ls, int n) {
                         double k, t;
                         Eigen::Matrix<double, 6, 1> x;
                         if (!(ls >> k >> t >> x(0) >> x(1) >> x(2) >> x(3) >> x(4) >> x(5))) {
                           return bad(imu_path, n, "expected k t fx fy fz wx wy wz");
                         }
                         rc.imu.push_back(x);
                         return Status::ok();
                       });
      !s) {
    return s;
  }
  const std::size_t max_keyframe = rc.imu.size() / static_cast<std::size_t>(rc.imu_per_keyframe);
  const std::string pixels_path = dir + "/pixels.txt";
  if (Status s = for_each_row(pixels_path,
                              [&](std::istringstream& ls, int n) {
                                int kf;
                                estimation::Observation o;
                                if (!(ls >> kf >> o.landmark_id >> o.uv(0) >> o.uv(1)) || kf < 0) {
                                  return bad(pixels_path, n, "expected kf lm_id u v");
                                }
                                if (static_cast<std::size_t>(kf) > max_keyframe) {
                                  return bad(pixels_path, n,
                                             "keyframe " + std::to_string(kf) +
                                                 " is after the last one imu.txt covers");
                                }
                                if (static_cast<std::size_t>(kf) >= rc.pixels.size())
                                  rc.pixels.resize(kf + 1);
                                rc.pixels[kf].push_back(o);
                                return Status::ok();
                              });
      !s) {
    return s;
  }
  const std::string landmarks_path = dir + "/landmarks.txt";
  if (Status s = for_each_row(
          landmarks_path,
          [&](std::istringstream& ls, int n) {
            double id, x, y, z, known, ix, iy, iz;
            if (!(ls >> id >> x >> y >> z >> known >> ix >> iy >> iz)) {
              return bad(landmarks_path, n, "expected id x y z known init_x init_y init_z");
            }
            if (!(id >= 0 && id < 1e12 && id == std::floor(id))) {
              return bad(landmarks_path, n, "id must be a non-negative integer");
            }
            estimation::KnownOrInitialLandmark l;
            l.known = known != 0;
            l.p_W = l.known ? Eigen::Vector3d(x, y, z) : Eigen::Vector3d(ix, iy, iz);
            rc.landmarks[static_cast<std::uint64_t>(id)] = l;
            return Status::ok();
          });
      !s) {
    return s;
  }
  const std::size_t keyframes = rc.imu.size() / rc.imu_per_keyframe + 1;
  if (rc.pixels.size() < keyframes) rc.pixels.resize(keyframes);
  return rc;
}

Result<RawCaseRun> run_raw_case(const RawCase& rc, const RawRunOptions& ro) {
  const auto start = std::chrono::steady_clock::now();
  const int available = static_cast<int>(rc.imu.size()) / rc.imu_per_keyframe + 1;
  const int n = ro.max_keyframes > 0 ? std::min(ro.max_keyframes, available) : available;
  estimation::EstimatorOptions options = rc.options;
  options.solve_every = ro.solve_every;
  options.lag_keyframes = ro.lag_keyframes;
  options.incremental = ro.incremental;
  options.incremental_options = ro.incremental_options;
  estimation::VisualInertialEstimator est(options, rc.landmarks);
  RawCaseRun run;
  if (Status s = est.initialize(rc.x0, rc.pixels[0]); !s) return s;
  for (int kf = 1; kf < n; ++kf) {
    const auto t_kf = std::chrono::steady_clock::now();
    for (int k = rc.imu_per_keyframe * (kf - 1); k < rc.imu_per_keyframe * kf; ++k) {
      if (Status s = est.feed_imu(rc.imu[k].head<3>(), rc.imu[k].tail<3>(), rc.imu_dt); !s) {
        return s.with_context("IMU sample " + std::to_string(k));
      }
    }
    if (Status s = est.add_keyframe(rc.pixels[kf]); !s) {
      return s.with_context("keyframe " + std::to_string(kf));
    }
    std::optional<estimation::VisualInertialEstimator::Newest> newest;
    if (ro.incremental) {  // what a Belief message needs, every keyframe
      auto got = est.newest();
      if (!got) return got.status().with_context("keyframe " + std::to_string(kf));
      newest = *got;
      run.newest_position_trace_m2.push_back(newest->covariance.topLeftCorner<3, 3>().trace());
    }
    run.keyframe_seconds.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_kf).count());
    if (newest && ro.accuracy_every > 0 && kf % ro.accuracy_every == 0) {
      RawCaseRun::AccuracySample a;
      a.keyframe = kf;
      graph::Values values = est.estimate();
      a.online_cost = est.graph().cost(values);
      const graph::SolveSummary batch = graph::solve(est.graph(), values);
      if (!batch.ok()) {
        return invalid_argument("batch solve for accuracy at keyframe " + std::to_string(kf) +
                                ": " + batch.message);
      }
      a.batch_cost = batch.final_cost;
      a.newest_position_error_m =
          (values.get<graph::NavState>(est.nav_key(kf)).p_WB - newest->x.p_WB).norm();
      const Eigen::Matrix3d P = newest->covariance.topLeftCorner<3, 3>();
      a.newest_position_sigma_m =
          std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(P).eigenvalues().maxCoeff());
      run.accuracy.push_back(a);
    }
    if (ro.incremental && !est.last_update().batch_step) ++run.incremental_keyframes;
    run.swapped_factors += est.last_update().swapped_factors;
  }
  run.cost_before_final_solve = est.graph().cost(est.estimate());
  run.final_solve = est.solve();
  if (!run.final_solve.ok()) return invalid_argument("final solve: " + run.final_solve.message);
  auto refined = est.refine();
  if (!refined) return refined.status().with_context("final refinement");
  run.reintegrated_intervals = *refined;
  run.final_solve.final_cost = est.graph().cost(est.estimate());
  run.keyframes = est.keyframes();
  run.estimate = est.estimate();
  run.factors = est.graph().size();
  run.graph = est.graph();
  for (const auto& [k, v] : run.estimate) {
    if (k.kind() == graph::VariableKind::kLandmark) ++run.landmarks;
  }
  auto marginals = graph::Marginals::compute(est.graph(), est.estimate());
  if (marginals) {
    run.last_covariance = marginals->joint({est.nav_key(n - 1), est.calibration_key(n - 1)});
  }
  run.total_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return run;
}

}  // namespace cobsp::io
