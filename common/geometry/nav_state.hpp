// Navigation state of one robot at one keyframe, and its calibration.
//
// NavState x = (R_WB, p_WB, v_WB), tangent (9) [dp_W, dv_W, dtheta_B]:
//   retract(x, d) = (R Exp(dtheta), p + dp, v + dv)
// Calibration c = [gyro drift d (rad/s), accel bias b (m/s^2)], tangent (6)
// additive. Together they are the 15-state of idl/cobsp_messages.idl,
// [dp_W, dv_W, dtheta_B, d, b].
#pragma once

#include <Eigen/Core>

#include "geometry/so3.hpp"

namespace cobsp::geometry {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector9 = Eigen::Matrix<double, 9, 1>;

struct NavState {
  static constexpr int kDim = 9;
  using Tangent = Vector9;

  Matrix3 R_WB = Matrix3::Identity();
  Vector3 p_WB = Vector3::Zero();
  Vector3 v_WB = Vector3::Zero();

  NavState retract(const Vector9& d) const {
    return {R_WB * so3::exp(d.tail<3>()), p_WB + d.head<3>(), v_WB + d.segment<3>(3)};
  }
  Vector9 local(const NavState& other) const {
    Vector9 d;
    d << other.p_WB - p_WB, other.v_WB - v_WB, so3::log(R_WB.transpose() * other.R_WB);
    return d;
  }
};

struct ImuCalibration {
  static constexpr int kDim = 6;
  using Tangent = Vector6;

  Vector3 gyro_drift = Vector3::Zero();  // rad/s
  Vector3 accel_bias = Vector3::Zero();  // m/s^2

  Vector6 vector() const {
    Vector6 v;
    v << gyro_drift, accel_bias;
    return v;
  }
  static ImuCalibration from_vector(const Vector6& v) { return {v.head<3>(), v.tail<3>()}; }
  ImuCalibration retract(const Vector6& d) const { return from_vector(vector() + d); }
  Vector6 local(const ImuCalibration& other) const { return other.vector() - vector(); }
};

// A landmark position in W, additive.
struct Point3 {
  static constexpr int kDim = 3;
  using Tangent = Vector3;
  Vector3 p_W = Vector3::Zero();
  Point3 retract(const Vector3& d) const { return {p_W + d}; }
  Vector3 local(const Point3& other) const { return other.p_W - p_W; }
};

}  // namespace cobsp::geometry
