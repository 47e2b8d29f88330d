// The indirect update of thesis (4.19)/(7.9): robot 1 alone observes
// something; robot 2's covariance changes only through the prior
// cross-covariance Sigma_21:
//   Sigma_22+ = Sigma_22 - Sigma_21 H1^T (H1 Sigma_11 H1^T + R)^-1 H1 Sigma_12
// Checked on the factor graph: marginals before and after adding robot 1's
// factor, at the same linearisation point, against the closed form.
#include <gtest/gtest.h>

#include "graph/batch_solver.hpp"
#include "graph/factors.hpp"

namespace cobsp::graph {
namespace {

using geometry::Vector3;
using geometry::so3::exp;

const Key x1 = Key::nav_state(1, 0), x2 = Key::nav_state(2, 0);

Values two_robots() {
  Values v;
  v.insert_or_assign(x1, NavState{exp(Vector3(0, 0, 0.3)), Vector3(0, 0, 100), Vector3(15, 0, 0)});
  v.insert_or_assign(x2,
                     NavState{exp(Vector3(0, 0, -0.2)), Vector3(5, -30, 100), Vector3(14, 2, 0)});
  return v;
}

FactorGraph priors(const Values& v, bool correlated) {
  FactorGraph g;
  for (Key k : {x1, x2}) {
    const NavState& s = v.get<NavState>(k);
    g.emplace<PosePriorFactor>(
        k, s.R_WB, s.p_WB + Vector3(0.3, -0.2, 0.1),
        NoiseModel::from_sigmas((Eigen::VectorXd(6) << 0.05, 0.05, 0.1, 10, 10, 5).finished()));
    g.emplace<VelocityPriorFactor>(k, s.v_WB, NoiseModel::isotropic(3, 1.0));
  }
  if (correlated) {
    // A mutual observation (thesis 4.22) correlates the robots.
    const NavState& a = v.get<NavState>(x1);
    const NavState& b = v.get<NavState>(x2);
    g.emplace<RelativePoseFactor>(
        x1, x2, a.R_WB.transpose() * (b.p_WB - a.p_WB), a.R_WB.transpose() * b.R_WB,
        NoiseModel::from_sigmas(
            (Eigen::VectorXd(6) << 0.01, 0.01, 0.01, 0.5, 0.5, 0.5).finished()));
  }
  return g;
}

// Robot 1 alone sees a known landmark (prior sigma 1e-5 m), twice.
void add_observation(FactorGraph& g, Values& v, std::vector<std::pair<FactorPtr, Key>>* obs) {
  PinholeCamera cam;
  cam.R_BC << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  const Key l = Key::landmark(1);
  const NavState& a = v.get<NavState>(x1);
  v.insert_or_assign(l, Point3{a.p_WB + Vector3(8, 3, -100)});
  auto prior = std::make_shared<LandmarkPriorFactor>(l, v.get<Point3>(l).p_W,
                                                     NoiseModel::isotropic(3, 1e-5));
  // Measurement equal to the prediction: the linearisation point stays put.
  std::vector<Eigen::MatrixXd> J;
  ProjectionFactor probe(x1, l, Eigen::Vector2d::Zero(), cam, NoiseModel::isotropic(2, 0.5));
  const Eigen::Vector2d uv = probe.evaluate_error(v, nullptr);
  auto proj = std::make_shared<ProjectionFactor>(x1, l, uv, cam, NoiseModel::isotropic(2, 0.5));
  g.add(prior);
  g.add(proj);
  if (obs) obs->push_back({proj, l});
}

TEST(IndirectUpdate, MatchesTheClosedFormWhenCorrelated) {
  Values v = two_robots();
  FactorGraph before = priors(v, /*correlated=*/true);
  const Eigen::MatrixXd S = Marginals::compute(before, v)->joint({x1, x2});
  const Eigen::MatrixXd S11 = S.topLeftCorner(9, 9), S12 = S.topRightCorner(9, 9),
                        S21 = S.bottomLeftCorner(9, 9), S22 = S.bottomRightCorner(9, 9);
  ASSERT_GT(S12.norm(), 1e-3 * S11.norm()) << "the robots should be correlated";

  FactorGraph after = before;
  std::vector<std::pair<FactorPtr, Key>> obs;
  add_observation(after, v, &obs);
  const Eigen::MatrixXd S22_after = Marginals::compute(after, v)->marginal(x2);

  // Closed form: the observation of x1 through a landmark with a 1e-5 m
  // prior is z = H1 x1 + v with H1 = J_x and R = J_l P_l J_l^T + sigma^2 I.
  std::vector<Eigen::MatrixXd> J;
  obs[0].first->evaluate_error(v, &J);
  const Eigen::MatrixXd H1 = J[0];
  const Eigen::MatrixXd R = J[1] * (1e-10 * Eigen::Matrix3d::Identity()) * J[1].transpose() +
                            0.25 * Eigen::Matrix2d::Identity();
  const Eigen::MatrixXd closed =
      S22 - S21 * H1.transpose() * (H1 * S11 * H1.transpose() + R).inverse() * H1 * S12;
  EXPECT_LT((S22_after - closed).norm() / closed.norm(), 1e-9);
  EXPECT_LT(S22_after.trace(), S22.trace() - 1e-6) << "robot 2 should have gained";
}

TEST(IndirectUpdate, UncorrelatedRobotIsUnchanged) {
  Values v = two_robots();
  FactorGraph before = priors(v, /*correlated=*/false);
  const Eigen::MatrixXd S22 = Marginals::compute(before, v)->marginal(x2);
  const double S11_trace = Marginals::compute(before, v)->marginal(x1).trace();
  FactorGraph after = before;
  add_observation(after, v, nullptr);
  const Eigen::MatrixXd S22_after = Marginals::compute(after, v)->marginal(x2);
  EXPECT_LT((S22_after - S22).norm() / S22.norm(), 1e-12);
  // ...while robot 1 itself did gain.
  EXPECT_LT(Marginals::compute(after, v)->marginal(x1).trace(), S11_trace - 1e-6);
}

}  // namespace
}  // namespace cobsp::graph
