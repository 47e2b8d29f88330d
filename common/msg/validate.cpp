#include "msg/validate.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <sstream>

#include "msg/limits.hpp"

namespace cobsp::msg {
namespace {

constexpr double kSymmetryTolerance = 1e-9;  // relative to max |entry|
constexpr double kPsdTolerance = 1e-9;       // relative to max diagonal
constexpr double kQuaternionNormTolerance = 1e-6;

// The name of a field, e.g. "Belief(robot 4).cross[2].block", built only
// when a check fails: valid messages (the hot path) allocate nothing.
class Field {
 public:
  Field(const char* message, std::uint32_t key, const char* key_kind = "robot")
      : message_(message), key_(key), key_kind_(key_kind) {}
  Field operator/(const char* name) const { return Field(this, name, kNoIndex); }
  Field operator[](std::size_t index) const { return Field(this, nullptr, index); }

  std::string str() const {
    if (parent_ == nullptr) {
      if (message_ == nullptr) return what_;
      return std::string(message_) + "(" + key_kind_ + " " + std::to_string(key_) + ")";
    }
    if (name_ != nullptr) return parent_->str() + "." + name_;
    return parent_->str() + "[" + std::to_string(index_) + "]";
  }
  // A root that is already a full name (the public check_* functions).
  static Field named(std::string what) {
    Field f(nullptr, 0);
    f.what_ = std::move(what);
    return f;
  }

 private:
  static constexpr std::size_t kNoIndex = static_cast<std::size_t>(-1);
  Field(const Field* parent, const char* name, std::size_t index)
      : parent_(parent), name_(name), index_(index) {}

  const Field* parent_ = nullptr;
  const char* name_ = nullptr;
  std::size_t index_ = kNoIndex;
  const char* message_ = nullptr;
  std::uint32_t key_ = 0;
  const char* key_kind_ = "";
  std::string what_;
};

Status finite(double x, const Field& f) {
  if (std::isfinite(x)) return Status::ok();
  return invalid_argument(f.str() + " is not finite (" + std::to_string(x) + ")");
}

template <class Derived>
Status finite(const Eigen::DenseBase<Derived>& m, const Field& f) {
  if (m.allFinite()) return Status::ok();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      if (!std::isfinite(m(r, c))) {
        std::ostringstream os;
        os << f.str() << "(" << r << "," << c << ") is not finite (" << m(r, c) << ")";
        return invalid_argument(os.str());
      }
    }
  }
  return Status::ok();
}

Status unit_quaternion(const Eigen::Quaterniond& q, const Field& f) {
  if (Status s = finite(q.coeffs(), f); !s) return s;
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    return invalid_argument(f.str() + " is not a unit quaternion (norm " + std::to_string(norm) +
                            ")");
  }
  return Status::ok();
}

// A rotation matrix: orthonormal with determinant +1, to 1e-6 (as quaternions).
Status rotation(const Matrix3& R, const Field& f) {
  if (Status s = finite(R, f); !s) return s;
  const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (off > kQuaternionNormTolerance || std::abs(det - 1.0) > kQuaternionNormTolerance) {
    std::ostringstream os;
    os << f.str() << " is not a rotation matrix (max |R^T R - I| = " << off << ", det " << det
       << ")";
    return invalid_argument(os.str());
  }
  return Status::ok();
}

// Symmetric and positive semi-definite, both to 1e-9 relative. Fixed-size
// inputs factor on the stack.
template <class Derived>
Status covariance(const Eigen::MatrixBase<Derived>& cov, const Field& f) {
  if (cov.rows() != cov.cols()) return invalid_argument(f.str() + " is not square");
  if (Status s = finite(cov, f); !s) return s;
  const double scale = cov.cwiseAbs().maxCoeff();
  double asymmetry = 0.0;
  for (Eigen::Index r = 0; r < cov.rows(); ++r) {
    for (Eigen::Index c = r + 1; c < cov.cols(); ++c) {
      asymmetry = std::max(asymmetry, std::abs(cov(r, c) - cov(c, r)));
    }
  }
  if (asymmetry > kSymmetryTolerance * scale) {
    std::ostringstream os;
    os << f.str() << " is not symmetric (max |C - C^T| = " << asymmetry << ", max |C| = " << scale
       << ")";
    return invalid_argument(os.str());
  }
  using Plain =
      Eigen::Matrix<double, Derived::RowsAtCompileTime, Derived::ColsAtCompileTime, Eigen::ColMajor,
                    Derived::MaxRowsAtCompileTime, Derived::MaxColsAtCompileTime>;
  const double max_diagonal = cov.diagonal().maxCoeff();
  if (max_diagonal == 0.0 && scale == 0.0) return Status::ok();  // the zero matrix
  // PSD to the tolerance <=> C + tol I is positive definite: one Cholesky
  // (the hot path); the pivoted LDLT only to explain a refusal.
  Plain shifted(cov);
  shifted.diagonal().array() += kPsdTolerance * std::max(max_diagonal, 0.0);
  const Eigen::LLT<Plain> llt(shifted);
  if (max_diagonal > 0.0 && llt.info() == Eigen::Success) return Status::ok();
  const Eigen::LDLT<Plain> ldlt{Plain(cov)};
  std::ostringstream os;
  os << f.str() << " is not positive semi-definite (smallest LDLT pivot "
     << ldlt.vectorD().minCoeff() << ", largest diagonal " << max_diagonal << ")";
  return invalid_argument(os.str());
}

Status bound(std::size_t size, std::size_t limit, const Field& f) {
  if (size <= limit) return Status::ok();
  return out_of_range(f.str() + " has " + std::to_string(size) + " elements, more than its bound " +
                      std::to_string(limit));
}

Status positive(double x, const Field& f) {
  if (std::isfinite(x) && x > 0.0) return Status::ok();
  return invalid_argument(f.str() + " must be finite and > 0, got " + std::to_string(x));
}

Status non_negative(double x, const Field& f) {
  if (std::isfinite(x) && x >= 0.0) return Status::ok();
  return invalid_argument(f.str() + " must be finite and >= 0, got " + std::to_string(x));
}

Status observations(const std::vector<LandmarkObservation>& obs, const Field& f) {
  for (std::size_t i = 0; i < obs.size(); ++i) {
    if (Status s = finite(obs[i].uv, f[i] / "uv"); !s) return s;
  }
  return Status::ok();
}

// The IDL bound is string<64>: 64 characters, no terminator counted.
Status name(const std::string& n, const Field& f) { return bound(n.size(), kMaxNameLength, f); }

// Runs checks in order and stops at the first failure.
template <class... Checks>
Status first_failure(Checks&&... checks) {
  Status result;
  ((result = checks(), result.is_ok()) && ...);
  return result;
}

}  // namespace

Status check_finite(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& what) {
  return finite(m, Field::named(what));
}

Status check_unit_quaternion(const Eigen::Quaterniond& q, const std::string& what) {
  return unit_quaternion(q, Field::named(what));
}

Status check_covariance(const Eigen::Ref<const Eigen::MatrixXd>& cov, const std::string& what) {
  return covariance(cov, Field::named(what));
}

Status validate(const Belief& b) {
  const Field w("Belief", b.robot_id);
  if (Status s = first_failure([&] { return finite(b.stamp, w / "stamp"); },
                               [&] { return finite(b.p_WB, w / "p_WB"); },
                               [&] { return finite(b.v_WB, w / "v_WB"); },
                               [&] { return unit_quaternion(b.q_WB, w / "q_WB"); },
                               [&] { return finite(b.gyro_drift, w / "gyro_drift"); },
                               [&] { return finite(b.accel_bias, w / "accel_bias"); },
                               [&] { return covariance(b.covariance, w / "covariance"); },
                               [&] { return bound(b.cross.size(), kMaxOtherRobots, w / "cross"); });
      !s) {
    return s;
  }
  const Field cross = w / "cross";
  for (std::size_t i = 0; i < b.cross.size(); ++i) {
    const CrossCovariance& c = b.cross[i];
    if (c.other_robot_id == b.robot_id) {
      return invalid_argument(cross[i].str() + " names the belief's own robot");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (b.cross[j].other_robot_id == c.other_robot_id) {
        return invalid_argument(cross[i].str() + " repeats robot " +
                                std::to_string(c.other_robot_id));
      }
    }
    if (Status s = finite(c.block, cross[i] / "block"); !s) return s;
  }
  return Status::ok();
}

namespace {

Status validate_imu(const PreintegratedImu& imu, const Field& f) {
  return first_failure([&] { return positive(imu.delta_t, f / "delta_t"); },
                       [&] { return finite(imu.delta_theta, f / "delta_theta"); },
                       [&] { return finite(imu.delta_p, f / "delta_p"); },
                       [&] { return finite(imu.delta_v, f / "delta_v"); },
                       [&] { return covariance(imu.covariance, f / "covariance"); },
                       [&] { return finite(imu.lin_gyro_drift, f / "lin_gyro_drift"); },
                       [&] { return finite(imu.lin_accel_bias, f / "lin_accel_bias"); },
                       [&] { return finite(imu.bias_jacobian, f / "bias_jacobian"); });
}

Status validate_raw_imu(const std::vector<ImuIncrement>& raw, const Field& f) {
  if (Status s = bound(raw.size(), kMaxImuSamples, f); !s) return s;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    if (Status s = first_failure([&] { return positive(raw[i].dt, f[i] / "dt"); },
                                 [&] { return finite(raw[i].specific_force_B, f[i] / "f_B"); },
                                 [&] { return finite(raw[i].angular_rate_B, f[i] / "w_B"); });
        !s) {
      return s;
    }
  }
  return Status::ok();
}

}  // namespace

Status validate(const MeasurementBatch& m) {
  const Field w("MeasurementBatch", m.robot_id);
  if (Status s = finite(m.stamp, w / "stamp"); !s) return s;
  // The first keyframe carries the prior mean, every later one the IMU.
  if (m.has_initial_state == m.has_imu || m.has_initial_state != (m.keyframe == 0)) {
    return invalid_argument(w.str() + ": keyframe " + std::to_string(m.keyframe) +
                            (m.has_initial_state ? " has" : " has no") + " initial state and" +
                            (m.has_imu ? " has" : " has no") +
                            " IMU (keyframe 0: the initial state alone; later: the IMU alone)");
  }
  if (m.has_initial_state) {
    const Field f = w / "initial_state";
    if (Status s = first_failure([&] { return rotation(m.initial_state.R_WB, f / "R_WB"); },
                                 [&] { return finite(m.initial_state.p_WB, f / "p_WB"); },
                                 [&] { return finite(m.initial_state.v_WB, f / "v_WB"); });
        !s) {
      return s;
    }
  }
  if (m.has_imu) {
    if (Status s = validate_imu(m.imu, w / "imu"); !s) return s;
  }
  if (!m.has_imu && !m.raw_imu.empty()) {
    return invalid_argument((w / "raw_imu").str() + " is not empty in a batch without IMU");
  }
  if (Status s = first_failure(
          [&] { return validate_raw_imu(m.raw_imu, w / "raw_imu"); },
          [&] { return bound(m.observations.size(), kMaxObservations, w / "observations"); },
          [&] { return observations(m.observations, w / "observations"); },
          [&] { return bound(m.relative_poses.size(), kMaxRelativePoses, w / "relative_poses"); });
      !s) {
    return s;
  }
  const Field rel = w / "relative_poses";
  for (std::size_t i = 0; i < m.relative_poses.size(); ++i) {
    const RelativePose& r = m.relative_poses[i];
    if (r.other_robot_id == m.robot_id) {
      return invalid_argument(rel[i].str() + " names the batch's own robot");
    }
    if (Status s = first_failure([&] { return finite(r.p_AB, rel[i] / "p_AB"); },
                                 [&] { return rotation(r.R_AB, rel[i] / "R_AB"); },
                                 [&] { return covariance(r.covariance, rel[i] / "covariance"); });
        !s) {
      return s;
    }
  }
  return Status::ok();
}

Status validate(const Plan& p) {
  const Field w("Plan", p.robot_id);
  if (Status s =
          first_failure([&] { return finite(p.stamp, w / "stamp"); },
                        [&] { return bound(p.waypoints.size(), kMaxWaypoints, w / "waypoints"); });
      !s) {
    return s;
  }
  const Field wp = w / "waypoints";
  for (std::size_t i = 0; i < p.waypoints.size(); ++i) {
    if (Status s = first_failure([&] { return finite(p.waypoints[i].p_W, wp[i] / "p_W"); },
                                 [&] { return finite(p.waypoints[i].stamp, wp[i] / "stamp"); });
        !s) {
      return s;
    }
    if (i > 0 && !(p.waypoints[i].stamp >= p.waypoints[i - 1].stamp)) {
      return invalid_argument((wp[i] / "stamp").str() + " goes back in time");
    }
  }
  return first_failure(
      [&] { return finite(p.expected_cost, w / "expected_cost"); },
      [&] {
        return non_negative(p.expected_position_cov_trace, w / "expected_position_cov_trace");
      },
      [&] {
        return non_negative(p.expected_calibration_cov_trace, w / "expected_calibration_cov_trace");
      });
}

Status validate(const TeamMember& t) {
  const Field w("TeamMember", t.robot_id);
  const Field cam = w / "camera";
  const Field imu = w / "imu";
  const CameraModel& c = t.camera;
  return first_failure(
      [&] { return name(t.name, w / "name"); }, [&] { return finite(t.goal_W, w / "goal_W"); },
      [&] { return positive(t.speed, w / "speed"); }, [&] { return positive(c.fx, cam / "fx"); },
      [&] { return positive(c.fy, cam / "fy"); }, [&] { return finite(c.cx, cam / "cx"); },
      [&] { return finite(c.cy, cam / "cy"); },
      [&] {
        return c.width > 0 && c.height > 0
                   ? Status::ok()
                   : invalid_argument(cam.str() + " has an empty image size");
      },
      [&] { return positive(c.pixel_sigma, cam / "pixel_sigma"); },
      [&] { return unit_quaternion(c.q_BC, cam / "q_BC"); },
      [&] { return finite(c.p_BC, cam / "p_BC"); },
      [&] { return positive(t.imu.rate, imu / "rate"); },
      [&] { return non_negative(t.imu.accel_noise_density, imu / "accel_noise_density"); },
      [&] { return non_negative(t.imu.gyro_noise_density, imu / "gyro_noise_density"); },
      [&] { return non_negative(t.imu.accel_bias_random_walk, imu / "accel_bias_random_walk"); },
      [&] { return non_negative(t.imu.gyro_drift_random_walk, imu / "gyro_drift_random_walk"); });
}

Status validate(const KnownRegion& r) {
  const Field w("KnownRegion", r.region_id, "region");
  if (Status s = first_failure(
          [&] { return name(r.name, w / "name"); },
          [&] { return positive(r.prior_sigma, w / "prior_sigma"); },
          [&] { return bound(r.landmarks.size(), kMaxKnownLandmarks, w / "landmarks"); });
      !s) {
    return s;
  }
  const Field lm = w / "landmarks";
  for (std::size_t i = 0; i < r.landmarks.size(); ++i) {
    if (Status s = finite(r.landmarks[i].p_W, lm[i] / "p_W"); !s) return s;
  }
  return Status::ok();
}

Status validate(const ImuSamples& m) {
  const Field w("ImuSamples", m.robot_id);
  if (Status s = bound(m.samples.size(), kMaxImuSamples, w / "samples"); !s) {
    return s;
  }
  const Field samples = w / "samples";
  for (std::size_t i = 0; i < m.samples.size(); ++i) {
    const ImuSample& s = m.samples[i];
    const Field f = samples[i];
    if (Status st =
            first_failure([&] { return finite(s.stamp, f / "stamp"); },
                          [&] { return finite(s.specific_force_B, f / "specific_force_B"); },
                          [&] { return finite(s.angular_rate_B, f / "angular_rate_B"); });
        !st) {
      return st;
    }
    if (i > 0 && !(s.stamp > m.samples[i - 1].stamp)) {
      return invalid_argument((f / "stamp").str() + " is not after the previous one");
    }
  }
  return Status::ok();
}

Status validate(const CameraFrame& f) {
  const Field w("CameraFrame", f.robot_id);
  return first_failure([&] { return finite(f.stamp, w / "stamp"); },
                       [&] { return bound(f.features.size(), kMaxFeatures, w / "features"); },
                       [&] { return observations(f.features, w / "features"); });
}

Status validate(const SensorFrame& f) {
  const Field w("SensorFrame", f.robot_id);
  if (f.has_initial_state != (f.keyframe == 0) || f.imu.empty() != (f.keyframe == 0)) {
    return invalid_argument(w.str() + ": keyframe " + std::to_string(f.keyframe) +
                            (f.has_initial_state ? " has" : " has no") + " initial state and " +
                            std::to_string(f.imu.size()) +
                            " IMU samples (keyframe 0: the initial state alone; later: IMU)");
  }
  if (Status s = first_failure(
          [&] { return finite(f.stamp, w / "stamp"); },
          [&] {
            return f.has_initial_state ? rotation(f.initial_state.R_WB, w / "initial_state" / "R_WB")
                                       : Status::ok();
          },
          [&] { return finite(f.initial_state.p_WB, w / "initial_state" / "p_WB"); },
          [&] { return finite(f.initial_state.v_WB, w / "initial_state" / "v_WB"); },
          [&] { return validate_raw_imu(f.imu, w / "imu"); },
          [&] { return bound(f.observations.size(), kMaxFeatures, w / "observations"); },
          [&] { return observations(f.observations, w / "observations"); },
          [&] { return bound(f.mutual.size(), kMaxRelativePoses, w / "mutual"); });
      !s) {
    return s;
  }
  const Field mu = w / "mutual";
  for (std::size_t i = 0; i < f.mutual.size(); ++i) {
    const MutualObservation& m = f.mutual[i];
    if (m.other_robot_id == f.robot_id) {
      return invalid_argument(mu[i].str() + " names the frame's own robot");
    }
    if (Status s = first_failure([&] { return finite(m.p_AB, mu[i] / "p_AB"); },
                                 [&] { return rotation(m.R_AB, mu[i] / "R_AB"); },
                                 [&] { return finite(m.sigmas, mu[i] / "sigmas"); });
        !s) {
      return s;
    }
    if (!(m.sigmas.array() > 0).all()) {
      return invalid_argument((mu[i] / "sigmas").str() + " must be > 0");
    }
  }
  return Status::ok();
}

Status validate(const TeamDecision& d) {
  const Field w("TeamDecision", d.planner_id, "planner");
  if (Status s = first_failure(
          [&] { return bound(d.arrived.size(), kMaxTeamSize, w / "arrived"); },
          [&] { return bound(d.routes.size(), kMaxTeamSize, w / "routes"); },
          [&] { return bound(d.plan_record.size(), kMaxPlanRecord, w / "plan_record"); });
      !s) {
    return s;
  }
  if (d.has_plan == d.plan_record.empty()) {
    return invalid_argument(w.str() + ": has_plan is " + (d.has_plan ? "true" : "false") +
                            " and the plan record is " + (d.plan_record.empty() ? "" : "not ") +
                            "empty");
  }
  const Field r = w / "routes";
  for (std::size_t i = 0; i < d.routes.size(); ++i) {
    const RouteCommand& c = d.routes[i];
    if (Status s = first_failure(
            [&] { return bound(c.waypoints.size(), kMaxRouteWaypoints, r[i] / "waypoints"); },
            [&] { return finite(c.p_estimate, r[i] / "p_estimate"); });
        !s) {
      return s;
    }
    for (std::size_t n = 0; n < c.waypoints.size(); ++n) {
      if (Status s = finite(c.waypoints[n], (r[i] / "waypoints")[n]); !s) return s;
    }
  }
  return Status::ok();
}

Status validate(const GroundTruth& t) {
  const Field w("GroundTruth", t.robot_id);
  return first_failure([&] { return finite(t.stamp, w / "stamp"); },
                       [&] { return rotation(t.state.R_WB, w / "state" / "R_WB"); },
                       [&] { return finite(t.state.p_WB, w / "state" / "p_WB"); },
                       [&] { return finite(t.state.v_WB, w / "state" / "v_WB"); },
                       [&] { return finite(t.gyro_drift, w / "gyro_drift"); },
                       [&] { return finite(t.accel_bias, w / "accel_bias"); });
}

Status validate(const RepairRequest& r) {
  const Field w("RepairRequest", r.requester_id, "requester");
  if (Status s = name(r.requester, w / "requester"); !s) return s;
  if (r.first_keyframe > r.last_keyframe) {
    return invalid_argument(w.str() + ": first_keyframe " + std::to_string(r.first_keyframe) +
                            " is after last_keyframe " + std::to_string(r.last_keyframe));
  }
  if (r.last_keyframe - r.first_keyframe >= kMaxRepairKeyframes) {
    return invalid_argument(w.str() + ": asks for " +
                            std::to_string(std::uint64_t{r.last_keyframe} - r.first_keyframe + 1) +
                            " keyframes at once; at most " + std::to_string(kMaxRepairKeyframes));
  }
  return Status::ok();
}

}  // namespace cobsp::msg
