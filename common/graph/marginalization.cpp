#include "graph/marginalization.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "geometry/so3.hpp"

namespace cobsp::graph {

namespace so3 = geometry::so3;

LinearizedPriorFactor::LinearizedPriorFactor(std::vector<Key> keys, Values x0, Eigen::MatrixXd R,
                                             Eigen::VectorXd r)
    : Factor(keys, NoiseModel::isotropic(static_cast<int>(R.rows()), 1.0)),
      x0_(std::move(x0)),
      R_(std::move(R)),
      r_(std::move(r)) {
  int offset = 0;
  for (Key k : this->keys()) {
    offsets_.push_back(offset);
    offset += dim_of(k.kind());
  }
  COBSP_CHECK(offset == R_.cols(), "prior matrix columns match the keys");
}

Eigen::VectorXd LinearizedPriorFactor::evaluate_error(const Values& v,
                                                      std::vector<Eigen::MatrixXd>* J) const {
  Eigen::VectorXd d(R_.cols());
  // d local(x0, x) / d(retract perturbation of x): identity but for the
  // rotation, Jr^-1 of the local rotation.
  std::vector<Eigen::MatrixXd> D(keys().size());
  for (std::size_t i = 0; i < keys().size(); ++i) {
    const Key k = keys()[i];
    std::visit(
        [&](const auto& x) {
          using T = std::decay_t<decltype(x)>;
          const auto& a = std::get<T>(x0_.at(k));
          const auto delta = a.local(x);
          d.segment(offsets_[i], T::kDim) = delta;
          if (J) {
            D[i] = Eigen::MatrixXd::Identity(T::kDim, T::kDim);
            if constexpr (std::is_same_v<T, NavState>) {
              D[i].template bottomRightCorner<3, 3>() =
                  so3::right_jacobian_inverse(delta.template tail<3>());
            }
          }
        },
        v.at(k));
  }
  if (J) {
    J->resize(keys().size());
    for (std::size_t i = 0; i < keys().size(); ++i) {
      (*J)[i] = R_.middleCols(offsets_[i], D[i].rows()) * D[i];
    }
  }
  return R_ * d + r_;
}

Result<MarginalizationResult> marginalize(const FactorGraph& graph, const Values& values,
                                          const std::set<Key>& keys) {
  MarginalizationResult out;
  FactorGraph removed;
  std::set<Key> separator;
  for (const FactorPtr& f : graph.factors()) {
    bool touches = false;
    for (Key k : f->keys()) touches = touches || keys.count(k);
    if (!touches) {
      out.graph.add(f);
      continue;
    }
    removed.add(f);
    for (Key k : f->keys()) {
      if (!keys.count(k)) separator.insert(k);
    }
  }
  out.removed_factors = removed.size();
  out.separator.assign(separator.begin(), separator.end());
  for (const auto& [k, v] : values) {
    if (!keys.count(k)) out.values.insert_or_assign(k, v);
  }
  if (removed.size() == 0) return out;

  // Linearise the removed factors over [removed keys, separator] in this
  // order, and take the Schur complement onto the separator.
  Values local;
  for (Key k : keys) local.insert_or_assign(k, values.at(k));
  for (Key k : separator) local.insert_or_assign(k, values.at(k));
  const Ordering o = Ordering::of(local);
  const LinearSystem sys = linearize(removed, local, o);
  const Eigen::MatrixXd H = Eigen::MatrixXd(sys.H).selfadjointView<Eigen::Upper>();
  std::vector<int> rm, sp;
  for (Key k : o.keys()) {
    auto& list = keys.count(k) ? rm : sp;
    for (int i = 0; i < dim_of(k.kind()); ++i) list.push_back(o.offset(k) + i);
  }
  const auto take = [&](const std::vector<int>& r, const std::vector<int>& c) {
    Eigen::MatrixXd M(r.size(), c.size());
    for (std::size_t i = 0; i < r.size(); ++i)
      for (std::size_t j = 0; j < c.size(); ++j) M(i, j) = H(r[i], c[j]);
    return M;
  };
  const Eigen::MatrixXd Hrr = take(rm, rm), Hrs = take(rm, sp), Hss = take(sp, sp);
  Eigen::VectorXd gr(rm.size()), gs(sp.size());
  for (std::size_t i = 0; i < rm.size(); ++i) gr(i) = sys.g(rm[i]);
  for (std::size_t i = 0; i < sp.size(); ++i) gs(i) = sys.g(sp[i]);
  const Eigen::LLT<Eigen::MatrixXd> llt(Hrr);
  if (llt.info() != Eigen::Success) {
    return invalid_argument(
        "cannot marginalise: the removed variables are not constrained "
        "by their factors (singular block)");
  }
  if (sp.empty()) return out;
  Eigen::MatrixXd S = Hss - Hrs.transpose() * llt.solve(Hrs);
  const Eigen::VectorXd gS = gs - Hrs.transpose() * llt.solve(gr);
  S = 0.5 * (S + S.transpose());
  // S = R^T R, and R^T r = g: the prior reproduces gradient and Hessian.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(S);
  const Eigen::VectorXd ev = eig.eigenvalues().cwiseMax(0.0);
  const Eigen::MatrixXd R = ev.cwiseSqrt().asDiagonal() * eig.eigenvectors().transpose();
  Eigen::VectorXd inv_sqrt = ev.cwiseSqrt();
  for (Eigen::Index i = 0; i < inv_sqrt.size(); ++i) {
    inv_sqrt(i) = inv_sqrt(i) > 1e-12 * ev.maxCoeff() ? 1.0 / inv_sqrt(i) : 0.0;
  }
  const Eigen::VectorXd r = inv_sqrt.asDiagonal() * (eig.eigenvectors().transpose() * gS);
  Values x0;
  std::vector<Key> sep_keys;
  for (Key k : o.keys()) {
    if (!keys.count(k)) {
      x0.insert_or_assign(k, values.at(k));
      sep_keys.push_back(k);
    }
  }
  out.graph.add(std::make_shared<LinearizedPriorFactor>(sep_keys, std::move(x0), R, r));
  return out;
}

}  // namespace cobsp::graph
