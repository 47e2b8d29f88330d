#include "geometry/so3.hpp"

#include <gtest/gtest.h>

#include <random>

#include "geometry/nav_state.hpp"
#include "numerical_derivative.hpp"

namespace cobsp::geometry {
namespace {

std::vector<Vector3> test_vectors() {
  std::mt19937 g(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Vector3> v = {
      Vector3::Zero(),         Vector3(1e-9, -2e-9, 3e-9), Vector3(2e-5, 1e-5, -3e-5),
      Vector3(0.3, -0.2, 0.1), Vector3(0, 0, 3.14159),     Vector3(1.0, 2.0, -0.5)};
  for (int i = 0; i < 20; ++i) v.emplace_back(n(g), n(g), n(g));
  for (Vector3& w : v) {
    if (w.norm() > 3.1) w *= 3.1 / w.norm();  // inside the Log's range
  }
  return v;
}

TEST(So3, ExpIsARotationAndLogInvertsIt) {
  for (const Vector3& w : test_vectors()) {
    const Matrix3 R = so3::exp(w);
    EXPECT_LT((R.transpose() * R - Matrix3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    EXPECT_LT((so3::log(R) - w).norm(), 1e-10 * std::max(1.0, w.norm())) << w.transpose();
  }
}

TEST(So3, LogNearPi) {
  const Vector3 axis = Vector3(1, 2, 3).normalized();
  for (double t : {M_PI - 1e-3, M_PI - 1e-7, M_PI}) {
    const Vector3 w = so3::log(so3::exp(t * axis));
    EXPECT_NEAR(w.norm(), t, 1e-7);
    EXPECT_LT((so3::exp(w) - so3::exp(t * axis)).norm(), 1e-9);
  }
}

TEST(So3, RightJacobianMatchesNumericalDerivative) {
  for (const Vector3& w : test_vectors()) {
    // Exp(w + d) = Exp(w) Exp(Jr d): Jr = d Log(Exp(w)^T Exp(w + d)) / dd.
    const auto f = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return so3::log(so3::exp(w).transpose() * so3::exp(w + Vector3(d)));
    };
    EXPECT_TRUE(testing::jacobians_match(
        so3::right_jacobian(w), testing::numerical_jacobian_vector(f, Vector3::Zero()), 1e-8))
        << w.transpose();
    EXPECT_LT(
        (so3::right_jacobian(w) * so3::right_jacobian_inverse(w) - Matrix3::Identity()).norm(),
        1e-12);
  }
}

TEST(So3, RightJacobianTimesVectorDerivative) {
  const Vector3 v(0.3, -1.2, 0.7);
  for (const Vector3& w : test_vectors()) {
    const auto f = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
      return so3::right_jacobian(Vector3(x)) * v;
    };
    EXPECT_TRUE(testing::jacobians_match(so3::right_jacobian_times_derivative(w, v),
                                         testing::numerical_jacobian_vector(f, w), 1e-8))
        << w.transpose();
  }
}

// Contract test: every manifold type's retract and local are inverse, and
// local's Jacobian at zero is the identity.
template <class M>
class Manifold : public ::testing::Test {};

template <class M>
M sample_element(int i);
template <>
Rot3 sample_element<Rot3>(int i) {
  return Rot3::exp(Vector3(0.1 * i, -0.2, 0.3 + 0.05 * i));
}
template <>
NavState sample_element<NavState>(int i) {
  return {so3::exp(Vector3(0.2, 0.1 * i, -0.4)), Vector3(10.0 * i, -3, 100),
          Vector3(15, 0.5 * i, -0.1)};
}
template <>
ImuCalibration sample_element<ImuCalibration>(int i) {
  return {Vector3(1e-5 * i, -2e-5, 3e-5), Vector3(0.1, -0.05 * i, 0.02)};
}
template <>
Point3 sample_element<Point3>(int i) {
  return {Vector3(3.0 * i, 4, -2)};
}

using ManifoldTypes = ::testing::Types<Rot3, NavState, ImuCalibration, Point3>;
TYPED_TEST_SUITE(Manifold, ManifoldTypes);

TYPED_TEST(Manifold, RetractAndLocalAreInverse) {
  using M = TypeParam;
  for (int i = 0; i < 5; ++i) {
    const M x = sample_element<M>(i);
    const M y = sample_element<M>(i + 1);
    const auto d = x.local(y);
    EXPECT_LT((x.retract(d).local(y)).norm(), 1e-12);
    typename M::Tangent small;
    for (int k = 0; k < M::kDim; ++k) small(k) = 1e-3 * (k + 1);
    EXPECT_LT((x.local(x.retract(small)) - small).norm(), 1e-12);
    EXPECT_LT(x.local(x).norm(), 1e-15);
  }
}

TYPED_TEST(Manifold, LocalJacobianAtZeroIsIdentity) {
  using M = TypeParam;
  const M x = sample_element<M>(2);
  const auto f = [&](const M& y) -> Eigen::VectorXd { return x.local(y); };
  EXPECT_TRUE(testing::jacobians_match(Eigen::MatrixXd::Identity(M::kDim, M::kDim),
                                       testing::numerical_jacobian(f, x), 1e-8));
}

}  // namespace
}  // namespace cobsp::geometry
