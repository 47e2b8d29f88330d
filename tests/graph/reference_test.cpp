// The estimator against GTSAM's reference graphs (../shared/reference/gtsam):
// same factors, MAP estimate, graph error and marginal covariances to the
// tolerances of its README section 6. Conversions applied: GTSAM's bias
// [acc, gyro] -> our [drift, bias]; GTSAM's pose tangent [rot, trans(body)]
// and velocity -> our [dp_W, dv_W, dtheta] (io::gtsam_to_cobsp_state).
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "graph/batch_solver.hpp"
#include "graph/factors.hpp"
#include "io/reference_case.hpp"
#include "io/reference_comparison.hpp"
#include "reference_data.hpp"
#include "tight_solver.hpp"

namespace cobsp::graph {
namespace {

using geometry::Vector3;
using testing::relative_error;
using testing::to_matrix;

struct Solved {
  io::ReferenceCase rc;
  Values map;
  SolveSummary summary;
  io::ReferenceComparison cmp;
};

Solved solve_case(const std::string& name, bool gtsam_linearization = false) {
  auto rc = io::load_reference_case(testing::reference_dir() + "/" + name,
                                    {.gtsam_linearization = gtsam_linearization});
  EXPECT_TRUE(rc) << rc.status().to_string();
  Solved s{std::move(rc).value(), {}, {}, {}};
  s.map = s.rc.initial;
  s.summary = solve(s.rc.graph, s.map, testing::tight_solver());
  auto cmp = io::compare_with_gtsam(s.rc, s.map);
  EXPECT_TRUE(cmp) << cmp.status().to_string();
  if (cmp) s.cmp = std::move(cmp).value();
  std::printf(
      "%s (%s Jacobians): %d iterations, cost %.17g (GTSAM %.17g), whitened distance to "
      "GTSAM's MAP %.2e, max position difference %.2e m\n",
      s.rc.dir.c_str(), gtsam_linearization ? "GTSAM's" : "exact", s.summary.iterations, s.cmp.cost,
      s.cmp.gtsam_cost, s.cmp.whitened_distance, s.cmp.max_position_diff);
  return s;
}

double marginal_error(const io::ReferenceComparison& c, const std::string& name) {
  for (const auto& m : c.marginals) {
    if (m.name == name) return m.relative_error;
  }
  ADD_FAILURE() << "no marginal " << name;
  return 1.0;
}

// The marginals map_summary.json lists for a case: per robot ("r1." ...
// in two_robot_case) its last pose, velocity and bias, and the joint.
std::vector<std::string> listed_marginals(const std::string& name) {
  const std::vector<std::string> blocks = {"cov_last_pose_6x6_rot_trans_body",
                                           "cov_last_vel_3x3_nav", "cov_last_bias_6x6_acc_gyro"};
  if (name != "two_robot_case") {
    std::vector<std::string> out = blocks;
    out.push_back("joint_cov_15x15_pose_vel_bias");
    return out;
  }
  std::vector<std::string> out = {"joint_cov_30x30_x1_29_v1_29_b1_29_x2_29_v2_29_b2_29"};
  for (const char* r : {"r1.", "r2."}) {
    for (const std::string& b : blocks) out.push_back(r + b);
  }
  return out;
}

class ReferenceCases : public ::testing::TestWithParam<std::string> {};

// Factor by factor at GTSAM's MAP, against GTSAM's own linearisation
// (map_linearization.jsonl): every factor whose GTSAM Jacobian is the
// derivative of its error agrees to rounding; the pose prior and between
// factors agree exactly with GTSAM's shortcut when built with it and
// differ without it (the shortcut is real, README.txt section 8).
TEST_P(ReferenceCases, EveryFactorLinearisesAsGtsamDoes) {
  for (bool shortcut : {false, true}) {
    auto rc = io::load_reference_case(testing::reference_dir() + "/" + GetParam(),
                                      {.gtsam_linearization = shortcut});
    ASSERT_TRUE(rc) << rc.status().to_string();
    auto lin = io::compare_linearization(*rc);
    ASSERT_TRUE(lin) << lin.status().to_string();
    int compared = 0;
    for (const auto& c : *lin) {
      compared += c.factors;
      const bool gtsam_shortcut_type = c.type == "prior_pose" || c.type == "between_pose";
      std::printf("%s %s (%s): %d factors, information %.1e, gradient %.1e, cost %.1e\n",
                  GetParam().c_str(), c.type.c_str(), shortcut ? "GTSAM's Jacobians" : "exact",
                  c.factors, c.max_information_error, c.max_gradient_error, c.max_cost_error);
      EXPECT_LT(c.max_cost_error, 1e-9) << c.type;
      if (gtsam_shortcut_type && !shortcut) {
        EXPECT_GT(c.max_information_error, 1e-6) << c.type << ": the exact Jacobian is not I";
      } else {
        EXPECT_LT(c.max_information_error, 1e-9) << c.type << " factor " << c.worst_factor;
        EXPECT_LT(c.max_gradient_error, 1e-9) << c.type;
      }
    }
    EXPECT_EQ(compared, static_cast<int>(rc->graph.size()));
  }
}

// With GTSAM's two Jacobian shortcuts, the README's tolerances hold one by
// one (section 6; README-two-robot for r1): MAP per variable, graph error,
// and every marginal map_summary.json lists.
TEST_P(ReferenceCases, WithGtsamJacobiansEveryReadmeToleranceHolds) {
  const Solved s = solve_case(GetParam(), /*gtsam_linearization=*/true);
  ASSERT_TRUE(s.summary.ok()) << s.summary.message;
  EXPECT_EQ(s.rc.graph.size(), s.rc.summary["n_factors"].get<std::size_t>());
  const io::ReferenceComparison& c = s.cmp;
  EXPECT_LT(std::abs(c.cost - c.gtsam_cost) / c.gtsam_cost, 1e-6);
  EXPECT_LT(std::abs(c.cost_at_gtsam_map - c.gtsam_cost) / c.gtsam_cost, 1e-12);
  EXPECT_LT(c.max_position_diff, 1e-6);
  EXPECT_LT(c.max_rotation_diff, 1e-8);
  EXPECT_LT(c.max_velocity_diff, 1e-7);
  EXPECT_LT(c.max_calibration_diff, 1e-9);
  EXPECT_LT(c.max_landmark_diff, 1e-6);
  for (const std::string& name : listed_marginals(GetParam())) {
    // r1 in two_robot_case is poorly conditioned next to 1e-5 m priors:
    // GTSAM's own Cholesky and QR marginals differ by 7e-7 there, and its
    // README allows 1e-5 (measured 1.5e-6).
    const bool r1_of_two = name.rfind("r1.", 0) == 0 || name.rfind("joint_cov_30x30", 0) == 0;
    EXPECT_LT(marginal_error(c, name), r1_of_two ? 1e-5 : 1e-6) << name;
  }
  if (GetParam() == "two_robot_case") {
    EXPECT_LT(c.max_cross_correlation_diff, 1e-6);  // measured 2.9e-8
  }
}

// With exact Jacobians (cobsp's estimator) the problem and its minimum are
// the same cost function's, and the marginals differ from GTSAM's by what
// GTSAM's pose-prior shortcut moves (README.txt section 8, measured there
// by exchanging only that block, to two digits).
TEST_P(ReferenceCases, WithExactJacobiansTheOffsetIsGtsamsShortcut) {
  const Solved s = solve_case(GetParam());
  ASSERT_TRUE(s.summary.ok()) << s.summary.message;
  const io::ReferenceComparison& c = s.cmp;
  EXPECT_LT(std::abs(c.cost_at_gtsam_map - c.gtsam_cost) / c.gtsam_cost, 1e-12);
  EXPECT_LE(c.cost, c.cost_at_gtsam_map);
  EXPECT_LT(c.newton_decrement, 1e-12) << "our MAP is not a minimum";
  const std::map<std::string, std::map<std::string, double>> section8 = {
      {"small_case",
       {{"cov_last_pose_6x6_rot_trans_body", 7.2e-7},
        {"cov_last_vel_3x3_nav", 9.9e-7},
        {"cov_last_bias_6x6_acc_gyro", 6.3e-6}}},
      {"small_case_turn",
       {{"cov_last_pose_6x6_rot_trans_body", 9.1e-5},
        {"cov_last_vel_3x3_nav", 5.5e-5},
        {"cov_last_bias_6x6_acc_gyro", 1.3e-4}}}};
  const auto it = section8.find(GetParam());
  if (it == section8.end()) {
    // two_robot_case: both shortcuts act; its offsets are of the same size.
    for (const std::string& name : listed_marginals(GetParam())) {
      EXPECT_LT(marginal_error(c, name), 1e-4) << name;
    }
    return;
  }
  for (const auto& [name, offset] : it->second) {
    EXPECT_NEAR(marginal_error(c, name), offset, 0.05 * offset) << name;
  }
}

INSTANTIATE_TEST_SUITE_P(Gtsam, ReferenceCases,
                         ::testing::Values("small_case", "small_case_turn", "two_robot_case"),
                         [](const auto& info) { return info.param; });

// README-two-robot variant a: r1's kf-29 position trace, 181.810 m^2.
TEST(Reference, TwoRobotCaseRobotOnePositionTrace) {
  const Solved s = solve_case("two_robot_case", /*gtsam_linearization=*/true);
  const double trace = s.cmp.joint_last.block<3, 3>(0, 0).trace();
  const double gtsam = s.rc.summary["r1_last_pos_cov_trace_by_variant"]["a_full"].get<double>();
  EXPECT_NEAR(trace, gtsam, 1e-5 * gtsam);
}

// README-two-robot's graph variants b-g, linearised at the full graph's MAP
// with GTSAM's Jacobians: r1's last pose marginal and position trace
// against GTSAM's (`r1_last_pose_cov_6x6_at_full_graph_MAP`), within the
// README's 1e-5.
struct Variant {
  bool known = true;    // the known region's priors and r2's projections onto them
  bool between = true;  // the relative pose x1_0 - x2_0
  bool split = false;   // one landmark variable per robot
  bool robot2 = true;   // r2's factors at all
};

struct VariantMarginal {
  Eigen::MatrixXd pose;  // r1's last pose, GTSAM's [rot, trans_body]
  std::size_t factors = 0;
};

VariantMarginal robot1_pose_marginal(const io::ReferenceCase& rc, const Variant& v) {
  std::set<std::uint64_t> known;
  std::map<std::pair<std::uint64_t, std::uint32_t>, int> seen;  // (landmark, robot) -> count
  for (const FactorPtr& f : rc.graph.factors()) {
    if (dynamic_cast<const LandmarkPriorFactor*>(f.get())) known.insert(f->keys()[0].index());
    if (dynamic_cast<const ProjectionFactor*>(f.get())) {
      ++seen[{f->keys()[1].index(), f->keys()[0].robot()}];
    }
  }
  // r2's copy of landmark id (split variants), far from any real id.
  const auto copy = [](std::uint64_t id) { return Key::landmark(id + (std::uint64_t{1} << 38)); };
  const auto kept = [&](std::uint64_t id, std::uint32_t robot) {
    const auto it = seen.find({id, robot});
    const int n = it == seen.end() ? 0 : it->second;
    return n >= (known.count(id) ? 1 : 2);
  };
  const Values full_map = io::gtsam_map_values(rc);
  FactorGraph g;
  Values at;
  const auto use = [&](const FactorPtr& f, const std::vector<Key>& keys) {
    g.add(f);
    for (Key k : keys) {
      if (!at.contains(k)) {
        const Key source = k.kind() == VariableKind::kLandmark
                               ? Key::landmark(k.index() & ((std::uint64_t{1} << 38) - 1))
                               : k;
        at.insert_or_assign(k, full_map.at(source));
      }
    }
  };
  for (const FactorPtr& f : rc.graph.factors()) {
    const bool of_robot2 = std::any_of(f->keys().begin(), f->keys().end(), [](Key k) {
      return k.kind() != VariableKind::kLandmark && k.robot() == 2;
    });
    if (dynamic_cast<const RelativePoseFactor*>(f.get())) {
      if (v.between && v.robot2) use(f, f->keys());
    } else if (const auto* prior = dynamic_cast<const LandmarkPriorFactor*>(f.get())) {
      if (!v.known || !v.robot2) continue;
      const Key l = v.split ? copy(f->keys()[0].index()) : f->keys()[0];
      use(std::make_shared<LandmarkPriorFactor>(l, prior->prior(), f->noise()), {l});
    } else if (const auto* p = dynamic_cast<const ProjectionFactor*>(f.get())) {
      const std::uint64_t id = f->keys()[1].index();
      const std::uint32_t robot = f->keys()[0].robot();
      if (robot == 2 && (!v.robot2 || (!v.known && known.count(id)))) continue;
      if ((v.split || !v.robot2) && !kept(id, robot)) continue;
      const Key l = v.split && robot == 2 ? copy(id) : f->keys()[1];
      use(std::make_shared<ProjectionFactor>(f->keys()[0], l, p->measured(), p->camera(),
                                             f->noise()),
          {f->keys()[0], l});
    } else if (!of_robot2 || v.robot2) {
      use(f, f->keys());
    }
  }
  auto m = Marginals::compute(g, at);
  EXPECT_TRUE(m) << m.status().to_string();
  if (!m) return {};
  const Key x = Key::nav_state(1, rc.last_keyframe);
  const Eigen::MatrixXd ours = m->marginal(x);      // [dp_W, dv_W, dtheta]
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(6, 9);  // to GTSAM's [rot, trans_body]
  T.block<3, 3>(0, 6).setIdentity();
  T.block<3, 3>(3, 0) = at.get<NavState>(x).R_WB.transpose();
  return {T * ours * T.transpose(), g.size()};
}

TEST(Reference, TwoRobotVariantsMatchGtsamAtTheFullGraphMap) {
  auto rc = io::load_reference_case(testing::reference_dir() + "/two_robot_case",
                                    {.gtsam_linearization = true});
  ASSERT_TRUE(rc) << rc.status().to_string();
  const std::map<std::string, Variant> variants = {
      {"a_full", {}},
      {"b_no_r2_known_region", {.known = false}},
      {"c_no_known_no_between", {.known = false, .between = false}},
      {"d_no_between", {.between = false}},
      {"e_split_common_landmarks", {.split = true}},
      {"f_split_no_known", {.known = false, .split = true}},
      {"g_r1_alone", {.robot2 = false}}};
  for (const auto& [name, v] : variants) {
    const nlohmann::json& ref = rc->summary["variants"][name];
    const VariantMarginal variant = robot1_pose_marginal(*rc, v);
    const Eigen::MatrixXd& mine = variant.pose;
    ASSERT_EQ(mine.rows(), 6) << name;
    EXPECT_EQ(variant.factors, ref["n_factors"].get<std::size_t>()) << name;
    const Eigen::MatrixXd gtsam = to_matrix(ref["r1_last_pose_cov_6x6_at_full_graph_MAP"]);
    const double trace = mine.bottomRightCorner<3, 3>().trace();
    const double gtsam_trace = ref["r1_last_pos_cov_trace_at_full_graph_MAP"].get<double>();
    std::printf("variant %s: r1 position trace %.6f m^2 (GTSAM %.6f), 6x6 %.1e relative\n",
                name.c_str(), trace, gtsam_trace, relative_error(mine, gtsam));
    EXPECT_NEAR(trace, gtsam_trace, 1e-5 * gtsam_trace) << name;
    EXPECT_LT(relative_error(mine, gtsam), 1e-5) << name;
  }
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
