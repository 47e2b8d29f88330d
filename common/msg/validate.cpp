#include "msg/validate.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <set>
#include <sstream>

#include "msg/limits.hpp"

namespace cobsp::msg {
namespace {

constexpr double kSymmetryTolerance = 1e-9;   // relative to max |entry|
constexpr double kPsdTolerance = 1e-9;        // relative to max diagonal
constexpr double kQuaternionNormTolerance = 1e-6;

std::string indexed(const std::string& what, std::size_t i) {
  return what + "[" + std::to_string(i) + "]";
}

Status check_finite_scalar(double x, const std::string& what) {
  if (!std::isfinite(x)) {
    return invalid_argument(what + " is not finite (" + std::to_string(x) + ")");
  }
  return Status::ok();
}

Status check_bound(std::size_t size, std::size_t bound,
                   const std::string& what) {
  if (size > bound) {
    return out_of_range(what + " has " + std::to_string(size) +
                        " elements, more than its bound " +
                        std::to_string(bound));
  }
  return Status::ok();
}

Status check_positive(double x, const std::string& what) {
  if (!(std::isfinite(x) && x > 0.0)) {
    return invalid_argument(what + " must be finite and > 0, got " +
                            std::to_string(x));
  }
  return Status::ok();
}

Status check_non_negative(double x, const std::string& what) {
  if (!(std::isfinite(x) && x >= 0.0)) {
    return invalid_argument(what + " must be finite and >= 0, got " +
                            std::to_string(x));
  }
  return Status::ok();
}

Status check_observations(const std::vector<LandmarkObservation>& obs,
                          const std::string& what) {
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (Status s = check_finite(obs[i].uv, indexed(what, i) + ".uv"); !s) {
      return s;
    }
  }
  return Status::ok();
}

Status check_name(const std::string& name, const std::string& what) {
  // The IDL bound is string<64>: 64 characters, no terminator counted.
  return check_bound(name.size(), kMaxNameLength, what);
}

}  // namespace

Status check_finite(const Eigen::Ref<const Eigen::MatrixXd>& m,
                    const std::string& what) {
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      if (!std::isfinite(m(r, c))) {
        std::ostringstream os;
        os << what << "(" << r << "," << c << ") is not finite (" << m(r, c)
           << ")";
        return invalid_argument(os.str());
      }
    }
  }
  return Status::ok();
}

Status check_unit_quaternion(const Eigen::Quaterniond& q,
                             const std::string& what) {
  if (Status s = check_finite(q.coeffs(), what); !s) return s;
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    return invalid_argument(what + " is not a unit quaternion (norm " +
                            std::to_string(norm) + ")");
  }
  return Status::ok();
}

Status check_covariance(const Eigen::Ref<const Eigen::MatrixXd>& cov,
                        const std::string& what) {
  if (cov.rows() != cov.cols()) {
    return invalid_argument(what + " is not square");
  }
  if (Status s = check_finite(cov, what); !s) return s;
  const double scale = cov.cwiseAbs().maxCoeff();
  const double asymmetry = (cov - cov.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > kSymmetryTolerance * scale) {
    std::ostringstream os;
    os << what << " is not symmetric (max |C - C^T| = " << asymmetry
       << ", max |C| = " << scale << ")";
    return invalid_argument(os.str());
  }
  const double max_diagonal = cov.diagonal().maxCoeff();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(cov);
  const double min_pivot = ldlt.vectorD().minCoeff();
  if (ldlt.info() != Eigen::Success ||
      min_pivot < -kPsdTolerance * std::max(max_diagonal, 0.0) ||
      max_diagonal < 0.0) {
    std::ostringstream os;
    os << what << " is not positive semi-definite (smallest LDLT pivot "
       << min_pivot << ", largest diagonal " << max_diagonal << ")";
    return invalid_argument(os.str());
  }
  return Status::ok();
}

Status validate(const Belief& b) {
  const std::string w = "Belief(robot " + std::to_string(b.robot_id) + ")";
  if (Status s = check_finite_scalar(b.stamp, w + ".stamp"); !s) return s;
  if (Status s = check_finite(b.p_WB, w + ".p_WB"); !s) return s;
  if (Status s = check_finite(b.v_WB, w + ".v_WB"); !s) return s;
  if (Status s = check_unit_quaternion(b.q_WB, w + ".q_WB"); !s) return s;
  if (Status s = check_finite(b.gyro_drift, w + ".gyro_drift"); !s) return s;
  if (Status s = check_finite(b.accel_bias, w + ".accel_bias"); !s) return s;
  if (Status s = check_covariance(b.covariance, w + ".covariance"); !s) {
    return s;
  }
  if (Status s = check_bound(b.cross.size(), kMaxOtherRobots, w + ".cross");
      !s) {
    return s;
  }
  std::set<std::uint32_t> others;
  for (std::size_t i = 0; i < b.cross.size(); ++i) {
    const CrossCovariance& c = b.cross[i];
    const std::string where = indexed(w + ".cross", i);
    if (c.other_robot_id == b.robot_id) {
      return invalid_argument(where + " names the belief's own robot");
    }
    if (!others.insert(c.other_robot_id).second) {
      return invalid_argument(where + " repeats robot " +
                              std::to_string(c.other_robot_id));
    }
    if (Status s = check_finite(c.block, where + ".block"); !s) return s;
  }
  return Status::ok();
}

Status validate(const MeasurementBatch& m) {
  const std::string w =
      "MeasurementBatch(robot " + std::to_string(m.robot_id) + ")";
  if (Status s = check_finite_scalar(m.stamp, w + ".stamp"); !s) return s;
  if (m.has_imu) {
    const PreintegratedImu& imu = m.imu;
    if (Status s = check_positive(imu.delta_t, w + ".imu.delta_t"); !s) {
      return s;
    }
    if (Status s = check_unit_quaternion(imu.delta_q, w + ".imu.delta_q"); !s) {
      return s;
    }
    if (Status s = check_finite(imu.delta_p, w + ".imu.delta_p"); !s) return s;
    if (Status s = check_finite(imu.delta_v, w + ".imu.delta_v"); !s) return s;
    if (Status s = check_covariance(imu.covariance, w + ".imu.covariance");
        !s) {
      return s;
    }
    if (Status s = check_finite(imu.lin_gyro_drift, w + ".imu.lin_gyro_drift");
        !s) {
      return s;
    }
    if (Status s = check_finite(imu.lin_accel_bias, w + ".imu.lin_accel_bias");
        !s) {
      return s;
    }
    if (Status s = check_finite(imu.bias_jacobian, w + ".imu.bias_jacobian");
        !s) {
      return s;
    }
  }
  if (Status s = check_bound(m.observations.size(), kMaxObservations,
                             w + ".observations");
      !s) {
    return s;
  }
  if (Status s = check_observations(m.observations, w + ".observations"); !s) {
    return s;
  }
  if (Status s = check_bound(m.relative_poses.size(), kMaxRelativePoses,
                             w + ".relative_poses");
      !s) {
    return s;
  }
  for (std::size_t i = 0; i < m.relative_poses.size(); ++i) {
    const RelativePose& r = m.relative_poses[i];
    const std::string where = indexed(w + ".relative_poses", i);
    if (r.other_robot_id == m.robot_id) {
      return invalid_argument(where + " names the batch's own robot");
    }
    if (Status s = check_finite(r.p_AB, where + ".p_AB"); !s) return s;
    if (Status s = check_unit_quaternion(r.q_AB, where + ".q_AB"); !s) return s;
    if (Status s = check_covariance(r.covariance, where + ".covariance"); !s) {
      return s;
    }
  }
  return Status::ok();
}

Status validate(const Plan& p) {
  const std::string w = "Plan(robot " + std::to_string(p.robot_id) + ")";
  if (Status s = check_finite_scalar(p.stamp, w + ".stamp"); !s) return s;
  if (Status s = check_bound(p.waypoints.size(), kMaxWaypoints,
                             w + ".waypoints");
      !s) {
    return s;
  }
  for (std::size_t i = 0; i < p.waypoints.size(); ++i) {
    const std::string where = indexed(w + ".waypoints", i);
    if (Status s = check_finite(p.waypoints[i].p_W, where + ".p_W"); !s) {
      return s;
    }
    if (Status s = check_finite_scalar(p.waypoints[i].stamp, where + ".stamp");
        !s) {
      return s;
    }
    if (i > 0 && !(p.waypoints[i].stamp >= p.waypoints[i - 1].stamp)) {
      return invalid_argument(where + ".stamp goes back in time");
    }
  }
  if (Status s = check_finite_scalar(p.expected_cost, w + ".expected_cost");
      !s) {
    return s;
  }
  if (Status s = check_non_negative(p.expected_position_cov_trace,
                                    w + ".expected_position_cov_trace");
      !s) {
    return s;
  }
  return check_non_negative(p.expected_calibration_cov_trace,
                            w + ".expected_calibration_cov_trace");
}

Status validate(const TeamMember& t) {
  const std::string w = "TeamMember(robot " + std::to_string(t.robot_id) + ")";
  if (Status s = check_name(t.name, w + ".name"); !s) return s;
  if (Status s = check_finite(t.goal_W, w + ".goal_W"); !s) return s;
  if (Status s = check_positive(t.speed, w + ".speed"); !s) return s;
  const CameraModel& c = t.camera;
  for (const auto& [value, field] :
       {std::pair{c.fx, ".camera.fx"}, std::pair{c.fy, ".camera.fy"},
        std::pair{c.pixel_sigma, ".camera.pixel_sigma"}}) {
    if (Status s = check_positive(value, w + field); !s) return s;
  }
  if (Status s = check_finite_scalar(c.cx, w + ".camera.cx"); !s) return s;
  if (Status s = check_finite_scalar(c.cy, w + ".camera.cy"); !s) return s;
  if (c.width == 0 || c.height == 0) {
    return invalid_argument(w + ".camera has an empty image size");
  }
  if (Status s = check_unit_quaternion(c.q_BC, w + ".camera.q_BC"); !s) {
    return s;
  }
  if (Status s = check_finite(c.p_BC, w + ".camera.p_BC"); !s) return s;
  if (Status s = check_positive(t.imu.rate, w + ".imu.rate"); !s) return s;
  for (const auto& [value, field] :
       {std::pair{t.imu.accel_noise_density, ".imu.accel_noise_density"},
        std::pair{t.imu.gyro_noise_density, ".imu.gyro_noise_density"},
        std::pair{t.imu.accel_bias_random_walk, ".imu.accel_bias_random_walk"},
        std::pair{t.imu.gyro_drift_random_walk, ".imu.gyro_drift_random_walk"}}) {
    if (Status s = check_non_negative(value, w + field); !s) return s;
  }
  return Status::ok();
}

Status validate(const KnownRegion& r) {
  const std::string w = "KnownRegion(" + std::to_string(r.region_id) + ")";
  if (Status s = check_name(r.name, w + ".name"); !s) return s;
  if (Status s = check_positive(r.prior_sigma, w + ".prior_sigma"); !s) {
    return s;
  }
  if (Status s = check_bound(r.landmarks.size(), kMaxKnownLandmarks,
                             w + ".landmarks");
      !s) {
    return s;
  }
  for (std::size_t i = 0; i < r.landmarks.size(); ++i) {
    if (Status s = check_finite(r.landmarks[i].p_W,
                                indexed(w + ".landmarks", i) + ".p_W");
        !s) {
      return s;
    }
  }
  return Status::ok();
}

Status validate(const ImuSamples& m) {
  const std::string w = "ImuSamples(robot " + std::to_string(m.robot_id) + ")";
  if (Status s = check_bound(m.samples.size(), kMaxImuSamples, w + ".samples");
      !s) {
    return s;
  }
  for (std::size_t i = 0; i < m.samples.size(); ++i) {
    const ImuSample& s = m.samples[i];
    const std::string where = indexed(w + ".samples", i);
    if (Status st = check_finite_scalar(s.stamp, where + ".stamp"); !st) {
      return st;
    }
    if (i > 0 && !(s.stamp > m.samples[i - 1].stamp)) {
      return invalid_argument(where + ".stamp is not after the previous one");
    }
    if (Status st = check_finite(s.specific_force_B, where + ".specific_force_B");
        !st) {
      return st;
    }
    if (Status st = check_finite(s.angular_rate_B, where + ".angular_rate_B");
        !st) {
      return st;
    }
  }
  return Status::ok();
}

Status validate(const CameraFrame& f) {
  const std::string w = "CameraFrame(robot " + std::to_string(f.robot_id) + ")";
  if (Status s = check_finite_scalar(f.stamp, w + ".stamp"); !s) return s;
  if (Status s = check_bound(f.features.size(), kMaxFeatures, w + ".features");
      !s) {
    return s;
  }
  return check_observations(f.features, w + ".features");
}

}  // namespace cobsp::msg
