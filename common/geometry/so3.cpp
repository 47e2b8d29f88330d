#include "geometry/so3.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace cobsp::geometry::so3 {
namespace {
// Below this angle the closed forms lose accuracy to cancellation; their
// Taylor series (error O(t^4) at most) are used instead.
constexpr double kSmallAngle = 1e-4;
constexpr double kSmallAngleDerivative = 1e-3;
}  // namespace

Matrix3 hat(const Vector3& w) {
  Matrix3 W;
  W << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return W;
}

Matrix3 exp(const Vector3& w) {
  const double t2 = w.squaredNorm();
  const Matrix3 W = hat(w);
  double a, b;  // R = I + a W + b W^2
  if (t2 < kSmallAngle * kSmallAngle) {
    a = 1.0 - t2 / 6.0;
    b = 0.5 - t2 / 24.0;
  } else {
    const double t = std::sqrt(t2);
    a = std::sin(t) / t;
    b = (1.0 - std::cos(t)) / t2;
  }
  return Matrix3::Identity() + a * W + b * W * W;
}

Vector3 log(const Matrix3& R) {
  const double trace = R.trace();
  const Vector3 vee(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double cos_t = std::clamp(0.5 * (trace - 1.0), -1.0, 1.0);
  if (cos_t > 1.0 - 1e-10) {
    // Near identity: Log ~ vee/2 (1 + t^2/6).
    const double t2 = 0.25 * vee.squaredNorm();
    return 0.5 * (1.0 + t2 / 6.0) * vee;
  }
  const double t = std::acos(cos_t);
  if (cos_t < -1.0 + 1e-6) {
    // Near pi, vee = 2 sin(t) a is too small to give the axis a; the
    // symmetric part does: (R + R^T)/2 - cos(t) I = (1 - cos(t)) a a^T.
    const Matrix3 aaT = (0.5 * (R + R.transpose()) - cos_t * Matrix3::Identity()) / (1.0 - cos_t);
    int k;
    aaT.diagonal().maxCoeff(&k);
    Vector3 axis = aaT.col(k) / std::sqrt(aaT(k, k));
    axis.normalize();
    if (axis.dot(vee) < 0.0) axis = -axis;
    const double s = 0.5 * vee.norm();
    return std::atan2(s, cos_t) * axis;
  }
  return (t / (2.0 * std::sin(t))) * vee;
}

Matrix3 right_jacobian(const Vector3& w) {
  const double t2 = w.squaredNorm();
  const Matrix3 W = hat(w);
  double a, b;  // Jr = I - a W + b W^2
  if (t2 < kSmallAngle * kSmallAngle) {
    a = 0.5 - t2 / 24.0;
    b = 1.0 / 6.0 - t2 / 120.0;
  } else {
    const double t = std::sqrt(t2);
    a = (1.0 - std::cos(t)) / t2;
    b = (t - std::sin(t)) / (t2 * t);
  }
  return Matrix3::Identity() - a * W + b * W * W;
}

Matrix3 right_jacobian_inverse(const Vector3& w) {
  const double t2 = w.squaredNorm();
  const Matrix3 W = hat(w);
  double c;  // Jr^-1 = I + W/2 + c W^2
  if (t2 < kSmallAngle * kSmallAngle) {
    c = 1.0 / 12.0 + t2 / 720.0;
  } else {
    const double t = std::sqrt(t2);
    c = 1.0 / t2 - (1.0 + std::cos(t)) / (2.0 * t * std::sin(t));
  }
  return Matrix3::Identity() + 0.5 * W + c * W * W;
}

Matrix3 right_jacobian_times_derivative(const Vector3& w, const Vector3& v) {
  // Jr v = v - a(t) (w x v) + b(t) w x (w x v), t = |w|, so
  // d/dw = -(w x v) a'/t w^T + a hat(v)
  //        + b [(w.v) I + w v^T - 2 v w^T] + (w x (w x v)) b'/t w^T.
  const double t2 = w.squaredNorm();
  double a, b, da_t, db_t;  // da_t = a'(t)/t, db_t = b'(t)/t
  if (t2 < kSmallAngleDerivative * kSmallAngleDerivative) {
    a = 0.5 - t2 / 24.0;
    b = 1.0 / 6.0 - t2 / 120.0;
    da_t = -1.0 / 12.0 + t2 / 180.0;
    db_t = -1.0 / 60.0 + t2 / 1260.0;
  } else {
    const double t = std::sqrt(t2);
    const double s = std::sin(t), c = std::cos(t);
    a = (1.0 - c) / t2;
    b = (t - s) / (t2 * t);
    da_t = (s / t - 2.0 * a) / t2;
    db_t = ((1.0 - c) / t2 - 3.0 * b) / t2;
  }
  const Vector3 wxv = w.cross(v);
  const Vector3 wxwxv = w.cross(wxv);
  return -wxv * (da_t * w.transpose()) + a * hat(v) +
         b * (w.dot(v) * Matrix3::Identity() + w * v.transpose() - 2.0 * v * w.transpose()) +
         wxwxv * (db_t * w.transpose());
}

ExpAndJacobians exp_and_jacobians(const Vector3& w) {
  const double t2 = w.squaredNorm();
  const Matrix3 W = hat(w);
  const Matrix3 W2 = W * W;
  double s_t, a, b, c;  // sin(t)/t, (1-cos t)/t^2, (t-sin t)/t^3, Jr^-1's
  if (t2 < kSmallAngle * kSmallAngle) {
    s_t = 1.0 - t2 / 6.0;
    a = 0.5 - t2 / 24.0;
    b = 1.0 / 6.0 - t2 / 120.0;
    c = 1.0 / 12.0 + t2 / 720.0;
  } else {
    const double t = std::sqrt(t2);
    const double sn = std::sin(t), cs = std::cos(t);
    s_t = sn / t;
    a = (1.0 - cs) / t2;
    b = (t - sn) / (t2 * t);
    c = 1.0 / t2 - (1.0 + cs) / (2.0 * t * sn);
  }
  ExpAndJacobians out;
  out.R = Matrix3::Identity() + s_t * W + a * W2;
  out.Jr = Matrix3::Identity() - a * W + b * W2;
  out.Jr_inv = Matrix3::Identity() + 0.5 * W + c * W2;
  return out;
}

Matrix3 normalized(const Matrix3& R) {
  const Eigen::JacobiSVD<Matrix3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Matrix3 out = svd.matrixU() * svd.matrixV().transpose();
  if (out.determinant() < 0.0) {
    Matrix3 U = svd.matrixU();
    U.col(2) *= -1.0;
    out = U * svd.matrixV().transpose();
  }
  return out;
}

}  // namespace cobsp::geometry::so3
