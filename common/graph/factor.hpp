// A factor: keys, a measurement, a Gaussian noise model (optionally with a
// robust loss), and one evaluate_error(values, optional Jacobians) that
// returns the unwhitened residual. Jacobians are with respect to each key's
// tangent (retract) at its current value.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "core/status.hpp"
#include "graph/values.hpp"

namespace cobsp::graph {

enum class RobustLoss : std::uint8_t { kNone, kHuber, kCauchy };

// Gaussian noise: sqrt-information R with R^T R = Sigma^-1 (upper
// triangular), and an optional robust loss on the whitened error norm.
class NoiseModel {
 public:
  static Result<NoiseModel> from_covariance(const Eigen::MatrixXd& covariance);
  static NoiseModel from_sigmas(const Eigen::VectorXd& sigmas);
  static NoiseModel isotropic(int dim, double sigma);
  NoiseModel with_robust_loss(RobustLoss loss, double threshold) const;

  int dim() const { return static_cast<int>(sqrt_information_.rows()); }
  const Eigen::MatrixXd& sqrt_information() const { return sqrt_information_; }
  RobustLoss loss() const { return loss_; }
  double loss_threshold() const { return threshold_; }
  // In-place R * x for a residual or a Jacobian block (rows scaled when R is
  // diagonal).
  void whiten(Eigen::Ref<Eigen::MatrixXd> x) const;
  // The same on a fixed-size block, the product by the dispatched dense
  // kernels (graph/dense_kernels.hpp: 2x faster than Eigen's triangular
  // product at 15 x 30 in the baseline build; the planner whitens thousands
  // of IMU Jacobians). Rows must be dim().
  template <int Rows, int Cols>
  requires(Rows > 0 && Cols > 0) void whiten(Eigen::Matrix<double, Rows, Cols>& x) const {
    COBSP_CHECK(dim() == Rows, "a fixed-size block to whiten has the noise's rows");
    if (diagonal_.size() > 0) {
      x = Eigen::Map<const Eigen::Matrix<double, Rows, 1>>(diagonal_.data()).asDiagonal() * x;
      return;
    }
    Eigen::Matrix<double, Rows, Cols> product;
    multiply_by_root(Rows, Cols, x.data(), product.data());
    x = product;
  }
  // IRLS weight sqrt(w(|e_w|)) that scales whitened residual and Jacobian.
  double robust_sqrt_weight(double whitened_norm) const;
  // The loss rho(|e_w|) (0.5 |e_w|^2 without a robust loss).
  double loss_value(double whitened_norm) const;

 private:
  // out = R x for x (rows x cols, column-major), R's strict lower triangle
  // being zero (from_covariance).
  void multiply_by_root(int rows, int cols, const double* x, double* out) const;
  Eigen::MatrixXd sqrt_information_;
  Eigen::VectorXd diagonal_;  // R's diagonal when R is diagonal, else empty
  RobustLoss loss_ = RobustLoss::kNone;
  double threshold_ = 0.0;
};

class Factor {
 public:
  Factor(std::vector<Key> keys, NoiseModel noise)
      : keys_(std::move(keys)), noise_(std::move(noise)) {}
  virtual ~Factor() = default;

  const std::vector<Key>& keys() const { return keys_; }
  const NoiseModel& noise() const { return noise_; }
  int residual_dim() const { return noise_.dim(); }

  // Unwhitened residual; with jacobians, one block per key (residual_dim x
  // dim of the key), resized by the factor.
  virtual Eigen::VectorXd evaluate_error(const Values& values,
                                         std::vector<Eigen::MatrixXd>* jacobians) const = 0;

  // The factor's contribution to the cost: rho(|R e|), 0.5 |R e|^2 when
  // not robust.
  double cost(const Values& values) const;

 private:
  std::vector<Key> keys_;
  NoiseModel noise_;
};

using FactorPtr = std::shared_ptr<const Factor>;

}  // namespace cobsp::graph
