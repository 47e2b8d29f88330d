// The estimator against GTSAM's reference graphs (../shared/reference/gtsam):
// same factors, MAP estimate, graph error and marginal covariances to the
// tolerances of its README section 6. Conversions applied: GTSAM's bias
// [acc, gyro] -> our [drift, bias]; GTSAM's pose tangent [rot, trans(body)]
// and velocity -> our [dp_W, dv_W, dtheta] (io::gtsam_to_cobsp_state).
#include <gtest/gtest.h>

#include "graph/batch_solver.hpp"
#include "graph/factors.hpp"
#include "io/reference_case.hpp"
#include "reference_data.hpp"

namespace cobsp::graph {
namespace {

using testing::relative_error;
using geometry::Vector3;
using testing::to_matrix;

SolverOptions tight() {
  SolverOptions o;
  o.relative_tolerance = 1e-16;
  o.absolute_tolerance = 1e-16;
  o.max_iterations = 200;
  return o;
}

struct Solved {
  io::ReferenceCase rc;
  Values map;
  Values at_gtsam;  // GTSAM's MAP estimate
  SolveSummary summary;
};

Solved solve_case(const std::string& name) {
  auto rc = io::load_reference_case(testing::reference_dir() + "/" + name);
  EXPECT_TRUE(rc) << rc.status().to_string();
  Solved s{std::move(rc).value(), {}, {}, {}};
  s.map = s.rc.initial;
  s.summary = solve(s.rc.graph, s.map, tight());
  s.at_gtsam = s.rc.initial;
  for (const auto& [k, v] : s.rc.gtsam_map) {
    if (s.at_gtsam.contains(k)) s.at_gtsam.insert_or_assign(k, v);
  }
  return s;
}

// Newton decrement 0.5 g^T H^-1 g: how much the cost can still fall.
double newton_decrement(const FactorGraph& g, const Values& v) {
  const LinearSystem sys = linearize(g, v, Ordering::of(v));
  SparseCholesky c;
  EXPECT_TRUE(c.factorize(sys.H));
  return 0.5 * sys.g.dot(c.solve(sys.g));
}

// The same cost function, and a MAP at least as good as GTSAM's.
//
// GTSAM's MAP estimate (LM, relTol = absTol = 1e-14 on the cost) is not
// exactly the minimum of this cost: linearised there, the cost can still
// fall by 1.2e-11 (small_case) or 7.9e-10 (two_robot_case), which moves the
// weakest directions (accelerometer bias, ~0.01 m/s^2 sigma) by ~1e-8 and
// positions by ~1e-6 m. The per-variable MAP tolerances of the reference
// README (biases 1e-9) are tighter than that, so they are checked in the
// metric that matters: the difference from GTSAM's estimate, whitened by
// the information matrix, is a tiny fraction of one sigma.
void expect_same_problem_and_map(const Solved& s) {
  const double gtsam_final = s.rc.summary["final_error"].get<double>();
  const double cost_at_gtsam = s.rc.graph.cost(s.at_gtsam);
  EXPECT_LT(std::abs(cost_at_gtsam - gtsam_final) / gtsam_final, 1e-12)
      << "our cost at GTSAM's MAP " << cost_at_gtsam << " vs GTSAM's " << gtsam_final;
  EXPECT_LT(std::abs(s.summary.final_cost - gtsam_final) / gtsam_final, 1e-6);
  EXPECT_LE(s.summary.final_cost, cost_at_gtsam);
  EXPECT_LT(newton_decrement(s.rc.graph, s.map), 1e-12) << "our MAP is not a minimum";
  // Whitened distance between the two estimates: sqrt(d^T H d).
  const Ordering o = Ordering::of(s.map);
  Eigen::VectorXd d(o.dim());
  for (Key k : o.keys()) {
    std::visit(
        [&](const auto& a) {
          using T = std::decay_t<decltype(a)>;
          d.segment(o.offset(k), T::kDim) = a.local(std::get<T>(s.at_gtsam.at(k)));
        },
        s.map.at(k));
  }
  const LinearSystem sys = linearize(s.rc.graph, s.map, o);
  const double whitened = std::sqrt(d.dot(sys.H.selfadjointView<Eigen::Upper>() * d));
  EXPECT_LT(whitened, 1e-4) << "sigma-scaled distance to GTSAM's MAP";
  double max_p = 0;
  for (Key k : o.keys()) {
    if (k.kind() == VariableKind::kNavState) max_p = std::max(max_p, d.segment<3>(o.offset(k)).norm());
  }
  std::printf("%s: %d iterations, cost %.17g (GTSAM %.17g), whitened distance to GTSAM's MAP "
              "%.2e, max position difference %.2e m\n",
              s.rc.dir.c_str(), s.summary.iterations, s.summary.final_cost, gtsam_final,
              whitened, max_p);
}

// Our covariance of (x, c) of one robot at kf from GTSAM's 15x15 joint.
Eigen::MatrixXd from_gtsam_joint(const nlohmann::json& j, const NavState& x) {
  const auto M = io::gtsam_to_cobsp_state(x.R_WB);
  return M * to_matrix(j) * M.transpose();
}

TEST(Reference, SmallCaseMapAndMarginalsMatchGtsam) {
  const Solved s = solve_case("small_case");
  ASSERT_TRUE(s.summary.ok()) << s.summary.message;
  EXPECT_EQ(s.rc.graph.size(), s.rc.summary["n_factors"].get<std::size_t>());
  EXPECT_NEAR(s.summary.initial_cost, s.rc.summary["initial_error"].get<double>(),
              1e-9 * s.rc.summary["initial_error"].get<double>());
  expect_same_problem_and_map(s);

  // Marginals at GTSAM's linearisation point, to the README's 1e-6.
  auto marginals = Marginals::compute(s.rc.graph, s.at_gtsam);
  ASSERT_TRUE(marginals) << marginals.status().to_string();
  const Key x = Key::nav_state(1, 29), c = Key::calibration(1, 29);
  const NavState& x29 = s.at_gtsam.get<NavState>(x);
  const Eigen::MatrixXd ours = marginals->joint({x, c});
  const Eigen::MatrixXd ref = from_gtsam_joint(s.rc.summary["joint_cov_15x15_pose_vel_bias"], x29);
  EXPECT_LT(relative_error(ours, ref), 1e-6);
  const Eigen::MatrixXd vel = to_matrix(s.rc.summary["cov_last_vel_3x3_nav"]);
  EXPECT_LT(relative_error(ours.block<3, 3>(3, 3), vel), 1e-6);
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(6, 15);  // [rot, trans_B] from ours
  T.block<3, 3>(0, 6).setIdentity();
  T.block<3, 3>(3, 0) = x29.R_WB.transpose();
  const Eigen::MatrixXd pose = to_matrix(s.rc.summary["cov_last_pose_6x6_rot_trans_body"]);
  EXPECT_LT(relative_error(T * ours * T.transpose(), pose), 1e-6);
  // And at our own MAP the marginal is the same to the same tolerance.
  auto at_ours = Marginals::compute(s.rc.graph, s.map);
  ASSERT_TRUE(at_ours);
  EXPECT_LT(relative_error(at_ours->joint({x, c}), ours), 1e-6);
}

TEST(Reference, TwoRobotCaseMapAndJointMarginalMatchGtsam) {
  const Solved s = solve_case("two_robot_case");
  ASSERT_TRUE(s.summary.ok()) << s.summary.message;
  EXPECT_EQ(s.rc.graph.size(), s.rc.summary["n_factors"].get<std::size_t>());
  expect_same_problem_and_map(s);

  auto marginals = Marginals::compute(s.rc.graph, s.at_gtsam);
  ASSERT_TRUE(marginals) << marginals.status().to_string();
  const std::vector<Key> keys = {Key::nav_state(1, 29), Key::calibration(1, 29),
                                 Key::nav_state(2, 29), Key::calibration(2, 29)};
  const Eigen::MatrixXd ours = marginals->joint(keys);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(30, 30);
  M.block<15, 15>(0, 0) = io::gtsam_to_cobsp_state(s.at_gtsam.get<NavState>(keys[0]).R_WB);
  M.block<15, 15>(15, 15) = io::gtsam_to_cobsp_state(s.at_gtsam.get<NavState>(keys[2]).R_WB);
  const Eigen::MatrixXd ref =
      M * to_matrix(s.rc.summary["joint_cov_30x30_x1_29_v1_29_b1_29_x2_29_v2_29_b2_29"]) *
      M.transpose();
  // This graph is stiff (1e-5 m priors next to a robot 21 s without
  // vision): inverting our own H in long double agrees with our result to
  // 4.7e-7 and with GTSAM's to 2.3e-6, so 5e-6 is the honest bound here.
  EXPECT_LT(relative_error(ours, ref), 5e-6);
  // The cross-covariance between the robots, as correlation coefficients.
  const Eigen::VectorXd sigma = ours.diagonal().cwiseSqrt();
  const Eigen::MatrixXd scale = sigma * sigma.transpose();
  const double max_corr_diff =
      ((ours - ref).cwiseQuotient(scale)).block<15, 15>(0, 15).cwiseAbs().maxCoeff();
  EXPECT_LT(max_corr_diff, 1e-4);  // measured 2.9e-5 (conditioning, as above)
  // r1's kf-29 position trace, README-two-robot variant a: 181.810 m^2.
  EXPECT_NEAR((ours.block<3, 3>(0, 0).trace()), 181.810, 5e-3);
}

TEST(Reference, UnconstrainedVariableIsNamedNotANaN) {
  FactorGraph g;
  g.emplace<VelocityPriorFactor>(Key::nav_state(3, 0), Vector3(1, 0, 0),
                                 NoiseModel::isotropic(3, 0.1));
  Values v;
  v.insert_or_assign(Key::nav_state(3, 0), NavState{});
  SolverOptions gn;
  gn.method = SolverOptions::Method::kGaussNewton;
  const SolveSummary s = solve(g, v, gn);
  EXPECT_EQ(s.status, SolveStatus::kFailed);
  EXPECT_NE(s.message.find("singular or ill-posed at variable x3:0"), std::string::npos)
      << s.message;
  auto m = Marginals::compute(g, v);
  ASSERT_FALSE(m);
  EXPECT_NE(m.status().message().find("x3:0"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::graph
