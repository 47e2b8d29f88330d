#include "geometry/se3.hpp"

#include <cmath>

namespace cobsp::geometry::se3 {
namespace {

// Barfoot's Q for the left Jacobian, with xi = [rho (translation), phi].
Matrix3 q_left(const Vector3& rho, const Vector3& phi) {
  const Matrix3 P = so3::hat(phi);
  const Matrix3 Rh = so3::hat(rho);
  const double t2 = phi.squaredNorm();
  double c1, c2, c3;
  if (t2 < 1e-6) {
    c1 = 1.0 / 6.0 - t2 / 120.0;
    c2 = 1.0 / 24.0 - t2 / 720.0;
    c3 = 1.0 / 120.0 - t2 / 2520.0;
  } else {
    const double t = std::sqrt(t2);
    const double s = std::sin(t), c = std::cos(t);
    c1 = (t - s) / (t2 * t);
    c2 = (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2);
    c3 = (2.0 * t - 3.0 * s + t * c) / (2.0 * t2 * t2 * t);
  }
  return 0.5 * Rh + c1 * (P * Rh + Rh * P + P * Rh * P) +
         c2 * (P * P * Rh + Rh * P * P - 3.0 * P * Rh * P) + c3 * (P * Rh * P * P + P * P * Rh * P);
}

}  // namespace

void exp(const Vector6& xi, Matrix3* R, Vector3* t) {
  const Vector3 w = xi.head<3>();
  *R = so3::exp(w);
  *t = so3::right_jacobian(-w) * xi.tail<3>();  // Jl(w) = Jr(-w)
}

Vector6 log(const Matrix3& R, const Vector3& t) {
  Vector6 xi;
  const Vector3 w = so3::log(R);
  xi.head<3>() = w;
  xi.tail<3>() = so3::right_jacobian_inverse(-w) * t;
  return xi;
}

Matrix6 right_jacobian(const Vector6& xi) {
  // Jr(xi) = Jl(-xi); in [omega, nu] order Jl = [[Jl(w), 0], [Q(nu, w), Jl(w)]].
  const Vector3 w = -xi.head<3>();
  const Vector3 nu = -xi.tail<3>();
  const Matrix3 Jl = so3::right_jacobian(-w);
  Matrix6 J = Matrix6::Zero();
  J.block<3, 3>(0, 0) = Jl;
  J.block<3, 3>(3, 3) = Jl;
  J.block<3, 3>(3, 0) = q_left(nu, w);
  return J;
}

}  // namespace cobsp::geometry::se3
