#include "graph/factor.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <optional>

#include "graph/dense_kernels.hpp"
#include "graph/lower_inverse.hpp"

namespace cobsp::graph {

namespace {
// Sigma^-1 = R^T R with R upper triangular (unique with a positive
// diagonal): R = U^-1 for Sigma = U U^T with U upper triangular, the
// Cholesky factor of Sigma in reversed order (U = L reversed, so R = L^-1
// reversed). Sigma^-1 is never formed. N fixed at the IMU factors' sizes
// (9, 15: every keyframe has one), else Eigen::Dynamic. Empty when Sigma is
// not positive definite.
template <int N>
std::optional<Eigen::MatrixXd> sqrt_information_of(const Eigen::MatrixXd& covariance) {
  using Matrix = Eigen::Matrix<double, N, N>;
  const Matrix reversed = covariance.reverse();
  const Eigen::LLT<Matrix> llt(reversed);
  if (llt.info() != Eigen::Success) return std::nullopt;
  Matrix inverse;
  invert_lower_small<N>(llt.matrixLLT(), inverse);
  return Eigen::MatrixXd(inverse.reverse());
}
}  // namespace

Result<NoiseModel> NoiseModel::from_covariance(const Eigen::MatrixXd& covariance) {
  if (covariance.rows() != covariance.cols() || covariance.rows() == 0) {
    return invalid_argument("noise covariance must be square and non-empty");
  }
  if (!covariance.allFinite()) return invalid_argument("noise covariance is not finite");
  std::optional<Eigen::MatrixXd> R = covariance.rows() == 15 ? sqrt_information_of<15>(covariance)
                                     : covariance.rows() == 9
                                         ? sqrt_information_of<9>(covariance)
                                         : sqrt_information_of<Eigen::Dynamic>(covariance);
  if (!R) return invalid_argument("noise covariance is not positive definite");
  if (!R->allFinite()) {
    return invalid_argument("noise covariance is not positive definite (its inverse overflows)");
  }
  // Exactly upper triangular (whiten multiplies by its upper triangle).
  R->triangularView<Eigen::StrictlyLower>().setZero();
  NoiseModel model;
  model.sqrt_information_ = std::move(*R);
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

void NoiseModel::multiply_by_root(int rows, int cols, const double* x, double* out) const {
  dense_kernels().multiply(rows, rows, cols, sqrt_information_.data(), x, out);
}

void NoiseModel::whiten(Eigen::Ref<Eigen::MatrixXd> x) const {
  if (diagonal_.size() > 0) {
    x = diagonal_.asDiagonal() * x;
  } else {
    x = sqrt_information_.triangularView<Eigen::Upper>() * x;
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
