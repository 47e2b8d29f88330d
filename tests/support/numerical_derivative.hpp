// The one shared Jacobian checker: central differences of a function of a
// manifold element, taken in its tangent space (retract), compared with an
// analytic Jacobian. Every factor's and every geometry derivative's test
// calls it (GTSAM's factorTesting, Ceres' GradientChecker).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <functional>
#include <string>

namespace cobsp::testing {

// d f(x.retract(d)) / dd at d = 0, for f : manifold -> R^m.
template <class X, class F>
Eigen::MatrixXd numerical_jacobian(const F& f, const X& x, double h = 1e-6) {
  constexpr int n = X::kDim;
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), n);
  for (int i = 0; i < n; ++i) {
    typename X::Tangent d = X::Tangent::Zero();
    d(i) = h;
    const Eigen::VectorXd fp = f(x.retract(d));
    d(i) = -h;
    const Eigen::VectorXd fm = f(x.retract(d));
    J.col(i) = (fp - fm) / (2.0 * h);
  }
  return J;
}

// For f : R^n -> R^m on plain vectors.
template <class F>
Eigen::MatrixXd numerical_jacobian_vector(const F& f, const Eigen::VectorXd& x, double h = 1e-6) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    Eigen::VectorXd xp = x, xm = x;
    xp(i) += h;
    xm(i) -= h;
    J.col(i) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return J;
}

// Max |analytic - numerical| relative to max(1, max |numerical|).
inline ::testing::AssertionResult jacobians_match(const Eigen::MatrixXd& analytic,
                                                  const Eigen::MatrixXd& numerical,
                                                  double tolerance = 1e-6) {
  if (analytic.rows() != numerical.rows() || analytic.cols() != numerical.cols()) {
    return ::testing::AssertionFailure()
           << "size " << analytic.rows() << "x" << analytic.cols() << " vs numerical "
           << numerical.rows() << "x" << numerical.cols();
  }
  const double scale = std::max(1.0, numerical.cwiseAbs().maxCoeff());
  const double err = (analytic - numerical).cwiseAbs().maxCoeff() / scale;
  if (err <= tolerance) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "max relative difference " << err << " > " << tolerance << "\nanalytic:\n"
         << analytic << "\nnumerical:\n"
         << numerical;
}

}  // namespace cobsp::testing
