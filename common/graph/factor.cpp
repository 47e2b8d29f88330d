#include "graph/factor.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace cobsp::graph {

Result<NoiseModel> NoiseModel::from_covariance(const Eigen::MatrixXd& covariance) {
  if (covariance.rows() != covariance.cols() || covariance.rows() == 0) {
    return invalid_argument("noise covariance must be square and non-empty");
  }
  if (!covariance.allFinite()) return invalid_argument("noise covariance is not finite");
  // Sigma^-1 = R^T R with R upper triangular (unique with a positive
  // diagonal): R = U^-1 for Sigma = U U^T with U upper triangular, the
  // Cholesky factor of Sigma in reversed order. Sigma^-1 is never formed.
  const auto n = covariance.rows();
  const Eigen::LLT<Eigen::MatrixXd> llt(covariance.reverse());
  if (llt.info() != Eigen::Success) {
    return invalid_argument("noise covariance is not positive definite");
  }
  const Eigen::MatrixXd U = llt.matrixL().toDenseMatrix().reverse();
  // R = U^-1 by back substitution, column by column (R is upper triangular
  // too: a general solve against I would spend 3x the flops on its zeros).
  NoiseModel model;
  Eigen::MatrixXd& R = model.sqrt_information_;
  R.setZero(n, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    R(j, j) = 1.0 / U(j, j);
    for (Eigen::Index i = j - 1; i >= 0; --i) {
      const Eigen::Index m = j - i;
      R(i, j) = -U.row(i).segment(i + 1, m).dot(R.col(j).segment(i + 1, m)) / U(i, i);
    }
  }
  if (!R.allFinite()) {
    return invalid_argument("noise covariance is not positive definite (its inverse overflows)");
  }
  return model;
}

NoiseModel NoiseModel::from_sigmas(const Eigen::VectorXd& sigmas) {
  COBSP_CHECK((sigmas.array() > 0.0).all() && sigmas.allFinite(),
              "noise sigmas must be finite and > 0");
  NoiseModel n;
  n.sqrt_information_ = sigmas.cwiseInverse().asDiagonal();
  n.diagonal_ = sigmas.cwiseInverse();
  return n;
}

NoiseModel NoiseModel::isotropic(int dim, double sigma) {
  return from_sigmas(Eigen::VectorXd::Constant(dim, sigma));
}

NoiseModel NoiseModel::with_robust_loss(RobustLoss loss, double threshold) const {
  COBSP_CHECK(loss == RobustLoss::kNone || (std::isfinite(threshold) && threshold > 0.0),
              "robust loss threshold must be finite and > 0");
  NoiseModel n = *this;
  n.loss_ = loss;
  n.threshold_ = threshold;
  return n;
}

void NoiseModel::whiten(Eigen::Ref<Eigen::MatrixXd> x) const {
  if (diagonal_.size() > 0) {
    x = diagonal_.asDiagonal() * x;
  } else {
    x = (sqrt_information_ * x).eval();
  }
}

double NoiseModel::robust_sqrt_weight(double e) const {
  switch (loss_) {
    case RobustLoss::kNone:
      return 1.0;
    case RobustLoss::kHuber:
      return e <= threshold_ ? 1.0 : std::sqrt(threshold_ / e);
    case RobustLoss::kCauchy: {
      const double r = e / threshold_;
      return 1.0 / std::sqrt(1.0 + r * r);
    }
  }
  return 1.0;
}

double NoiseModel::loss_value(double e) const {
  switch (loss_) {
    case RobustLoss::kNone:
      return 0.5 * e * e;
    case RobustLoss::kHuber:
      return e <= threshold_ ? 0.5 * e * e : threshold_ * (e - 0.5 * threshold_);
    case RobustLoss::kCauchy: {
      const double c2 = threshold_ * threshold_;
      return 0.5 * c2 * std::log1p(e * e / c2);
    }
  }
  return 0.5 * e * e;
}

double Factor::cost(const Values& values) const {
  const Eigen::VectorXd e = evaluate_error(values, nullptr);
  return noise_.loss_value((noise_.sqrt_information() * e).norm());
}

}  // namespace cobsp::graph
