// Rotations. Conventions for all of cobsp (stated once, here and in
// docs/estimation.md):
//   R_WB maps body vectors into the world frame W (z up).
//   Exp/Log are the SO(3) exponential and logarithm; perturbations are on
//   the right, in the body frame: R = R_hat * Exp(dtheta).
//   Jr is the right Jacobian: Exp(w + d) ~ Exp(w) Exp(Jr(w) d).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cobsp::geometry {

using Vector3 = Eigen::Vector3d;
using Matrix3 = Eigen::Matrix3d;

namespace so3 {

// Skew-symmetric matrix: hat(w) v = w x v.
Matrix3 hat(const Vector3& w);
Matrix3 exp(const Vector3& w);
// Rotation vector of R, angle in [0, pi].
Vector3 log(const Matrix3& R);
Matrix3 right_jacobian(const Vector3& w);
Matrix3 right_jacobian_inverse(const Vector3& w);
// d/dw [Jr(w) v], with v held fixed.
Matrix3 right_jacobian_times_derivative(const Vector3& w, const Vector3& v);
// Exp(w), Jr(w), Jr(w)^-1 and d/dw [Jr(w) v] at once, sharing one
// sin/cos (the pre-integration hot path).
struct ExpAndJacobians {
  Matrix3 R, Jr, Jr_inv;
};
ExpAndJacobians exp_and_jacobians(const Vector3& w);
// Orthonormalises a nearly orthonormal matrix (accumulated round-off).
Matrix3 normalized(const Matrix3& R);

}  // namespace so3

// A rotation as a manifold element (R_WB, or a relative rotation).
class Rot3 {
 public:
  static constexpr int kDim = 3;
  using Tangent = Vector3;

  Rot3() = default;
  explicit Rot3(const Matrix3& R) : R_(R) {}
  static Rot3 exp(const Vector3& w) { return Rot3(so3::exp(w)); }
  Vector3 log() const { return so3::log(R_); }

  const Matrix3& matrix() const { return R_; }
  Rot3 inverse() const { return Rot3(R_.transpose()); }
  Rot3 operator*(const Rot3& other) const { return Rot3(R_ * other.R_); }
  Vector3 operator*(const Vector3& v) const { return R_ * v; }

  // Right perturbation: this * Exp(d), and its inverse.
  Rot3 retract(const Vector3& d) const { return Rot3(R_ * so3::exp(d)); }
  Vector3 local(const Rot3& other) const { return so3::log(R_.transpose() * other.R_); }

 private:
  Matrix3 R_ = Matrix3::Identity();
};

}  // namespace cobsp::geometry
