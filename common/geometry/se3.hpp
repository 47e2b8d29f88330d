// SE(3) exponential coordinates, tangent order [omega, nu] (rotation first,
// body frame), as GTSAM's Pose3 with full Expmap. Used where a factor must
// reproduce GTSAM's Pose3 errors exactly (the pose prior).
#pragma once

#include <Eigen/Core>

#include "geometry/so3.hpp"

namespace cobsp::geometry::se3 {

using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

// (R, t) = Exp(xi): R = Exp(omega), t = Jl(omega) nu.
void exp(const Vector6& xi, Matrix3* R, Vector3* t);
Vector6 log(const Matrix3& R, const Vector3& t);
// Exp(xi + d) ~ Exp(xi) Exp(Jr(xi) d).
Matrix6 right_jacobian(const Vector6& xi);

}  // namespace cobsp::geometry::se3
