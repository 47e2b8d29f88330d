#include "io/reference_comparison.hpp"

#include <cmath>
#include <fstream>
#include <map>

namespace cobsp::io {
namespace {

using graph::Key;
using graph::NavState;

double relative_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

Result<double> newton_decrement(const graph::FactorGraph& g, const graph::Values& v) {
  const graph::LinearSystem sys = graph::linearize(g, v, graph::Ordering::of(v));
  graph::SparseCholesky c;
  if (Status s = c.factorize(sys.H); !s) return s;
  return 0.5 * sys.g.dot(c.solve(sys.g));
}

}  // namespace

graph::Values gtsam_map_values(const ReferenceCase& rc) {
  graph::Values at = rc.initial;
  for (const auto& [k, v] : rc.gtsam_map) {
    if (at.contains(k)) at.insert_or_assign(k, v);
  }
  return at;
}

Result<ReferenceComparison> compare_with_gtsam(const ReferenceCase& rc, const graph::Values& map) {
  ReferenceComparison out;
  if (rc.gtsam_map.size() == 0 || rc.summary.is_null()) {
    return invalid_argument(rc.dir + " has no GTSAM MAP estimate or map_summary.json");
  }
  const graph::Values at = gtsam_map_values(rc);
  out.cost = rc.graph.cost(map);
  out.gtsam_cost = rc.summary.value("final_error", 0.0);
  out.cost_at_gtsam_map = rc.graph.cost(at);
  auto nd = newton_decrement(rc.graph, map);
  if (!nd) return nd.status().with_context("at our MAP");
  out.newton_decrement = *nd;
  auto ndg = newton_decrement(rc.graph, at);
  if (!ndg) return ndg.status().with_context("at GTSAM's MAP");
  out.newton_decrement_at_gtsam_map = *ndg;

  const graph::Ordering o = graph::Ordering::of(map);
  Eigen::VectorXd d(o.dim());
  for (Key k : o.keys()) {
    std::visit(
        [&](const auto& a) {
          using T = std::decay_t<decltype(a)>;
          const auto diff = a.local(std::get<T>(at.at(k)));
          d.segment(o.offset(k), T::kDim) = diff;
          if constexpr (std::is_same_v<T, NavState>) {
            out.max_position_diff = std::max(out.max_position_diff, diff.template head<3>().norm());
            out.max_velocity_diff =
                std::max(out.max_velocity_diff, diff.template segment<3>(3).norm());
            out.max_rotation_diff = std::max(out.max_rotation_diff, diff.template tail<3>().norm());
          } else if constexpr (std::is_same_v<T, graph::ImuCalibration>) {
            out.max_calibration_diff =
                std::max(out.max_calibration_diff, diff.cwiseAbs().maxCoeff());
          } else {
            out.max_landmark_diff = std::max(out.max_landmark_diff, diff.norm());
          }
        },
        map.at(k));
  }
  const graph::LinearSystem sys = graph::linearize(rc.graph, map, o);
  out.whitened_distance = std::sqrt(d.dot(sys.H.selfadjointView<Eigen::Upper>() * d));

  auto marginals = graph::Marginals::compute(rc.graph, at);
  if (!marginals) return marginals.status();
  const bool multi = rc.robots.size() > 1;
  std::vector<Key> keys;
  for (std::uint32_t r : rc.robots) {
    keys.push_back(Key::nav_state(r, rc.last_keyframe));
    keys.push_back(Key::calibration(r, rc.last_keyframe));
  }
  out.joint_last = marginals->joint(keys);
  const int n = static_cast<int>(out.joint_last.rows());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n);
  for (std::size_t i = 0; i < rc.robots.size(); ++i) {
    M.block<15, 15>(15 * i, 15 * i) = gtsam_to_cobsp_state(at.get<NavState>(keys[2 * i]).R_WB);
  }
  const char* joint_name = multi ? "joint_cov_30x30_x1_29_v1_29_b1_29_x2_29_v2_29_b2_29"
                                 : "joint_cov_15x15_pose_vel_bias";
  // map_summary.json's matrix `name` of js, which must be n x n.
  const auto reference = [&](const nlohmann::json& js, const std::string& name,
                             int n) -> Result<Eigen::MatrixXd> {
    const Eigen::MatrixXd m = json_matrix(js.at(name));
    if (m.rows() != n || m.cols() != n || !m.allFinite()) {
      return invalid_argument(rc.dir + "/map_summary.json: " + name + " must be " +
                              std::to_string(n) + "x" + std::to_string(n) + " finite numbers");
    }
    return m;
  };
  if (rc.summary.contains(joint_name)) {
    auto joint = reference(rc.summary, joint_name, n);
    if (!joint) return joint.status();
    out.joint_last_gtsam = M * *joint * M.transpose();
    out.marginals.push_back({joint_name, relative_error(out.joint_last, out.joint_last_gtsam),
                             out.joint_last.trace(), out.joint_last_gtsam.trace()});
    if (multi) {
      const Eigen::VectorXd s = out.joint_last.diagonal().cwiseSqrt();
      const Eigen::MatrixXd corr =
          (out.joint_last - out.joint_last_gtsam).cwiseQuotient(s * s.transpose());
      out.max_cross_correlation_diff = corr.block<15, 15>(0, 15).cwiseAbs().maxCoeff();
    }
  }
  // Per-robot marginals in GTSAM's own frames.
  for (std::size_t i = 0; i < rc.robots.size(); ++i) {
    const std::string robot = "r" + std::to_string(rc.robots[i]);
    if (multi && !rc.summary.contains(robot)) {
      return invalid_argument(rc.dir + "/map_summary.json has no " + robot);
    }
    const nlohmann::json& js = multi ? rc.summary.at(robot) : rc.summary;
    const Eigen::MatrixXd ours = out.joint_last.block<15, 15>(15 * i, 15 * i);
    const Eigen::Matrix3d R = at.get<NavState>(keys[2 * i]).R_WB;
    const std::string prefix = multi ? "r" + std::to_string(rc.robots[i]) + "." : "";
    if (js.contains("cov_last_vel_3x3_nav")) {
      auto checked = reference(js, "cov_last_vel_3x3_nav", 3);
      if (!checked) return checked.status();
      const Eigen::MatrixXd& ref = *checked;
      out.marginals.push_back({prefix + "cov_last_vel_3x3_nav",
                               relative_error(ours.block<3, 3>(3, 3), ref),
                               ours.block<3, 3>(3, 3).trace(), ref.trace()});
    }
    if (js.contains("cov_last_pose_6x6_rot_trans_body")) {
      Eigen::MatrixXd T = Eigen::MatrixXd::Zero(6, 15);
      T.block<3, 3>(0, 6).setIdentity();
      T.block<3, 3>(3, 0) = R.transpose();
      const Eigen::MatrixXd mine = T * ours * T.transpose();
      auto checked = reference(js, "cov_last_pose_6x6_rot_trans_body", 6);
      if (!checked) return checked.status();
      const Eigen::MatrixXd& ref = *checked;
      out.marginals.push_back({prefix + "cov_last_pose_6x6_rot_trans_body",
                               relative_error(mine, ref), mine.trace(), ref.trace()});
    }
    if (js.contains("cov_last_bias_6x6_acc_gyro")) {
      Eigen::MatrixXd T = Eigen::MatrixXd::Zero(6, 15);  // [acc, gyro] from [.., d, b]
      T.block<3, 3>(0, 12).setIdentity();
      T.block<3, 3>(3, 9).setIdentity();
      const Eigen::MatrixXd mine = T * ours * T.transpose();
      auto checked = reference(js, "cov_last_bias_6x6_acc_gyro", 6);
      if (!checked) return checked.status();
      const Eigen::MatrixXd& ref = *checked;
      out.marginals.push_back({prefix + "cov_last_bias_6x6_acc_gyro", relative_error(mine, ref),
                               mine.trace(), ref.trace()});
    }
  }
  return out;
}

namespace {

// S with J_gtsam = J_ours S for one GTSAM variable of a cobsp variable at
// value v (first-order: GTSAM's Pose3 retract moves p by R nu).
Result<Eigen::MatrixXd> gtsam_columns(const ReferenceKey& k, const graph::Values& at) {
  switch (k.kind) {
    case 'x': {
      Eigen::MatrixXd S = Eigen::MatrixXd::Zero(9, 6);
      S.block<3, 3>(6, 0).setIdentity();                   // rot -> dtheta
      S.block<3, 3>(0, 3) = at.get<NavState>(k.key).R_WB;  // trans (body) -> dp_W
      return S;
    }
    case 'v': {
      Eigen::MatrixXd S = Eigen::MatrixXd::Zero(9, 3);
      S.block<3, 3>(3, 0).setIdentity();
      return S;
    }
    case 'b': {
      Eigen::MatrixXd S = Eigen::MatrixXd::Zero(6, 6);
      S.block<3, 3>(3, 0).setIdentity();  // acc -> bias
      S.block<3, 3>(0, 3).setIdentity();  // gyro -> drift
      return S;
    }
    default:
      return Eigen::MatrixXd(Eigen::MatrixXd::Identity(3, 3));
  }
}

double relative_norm(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const double nb = b.norm();
  return nb > 0 ? (a - b).norm() / nb : (a - b).norm();
}

}  // namespace

Result<std::vector<FactorLinearizationComparison>> compare_linearization(const ReferenceCase& rc) {
  const std::string path = rc.dir + "/map_linearization.jsonl";
  std::ifstream in(path);
  if (!in) return invalid_argument("cannot read " + path);
  const graph::Values at = gtsam_map_values(rc);
  std::map<std::string, FactorLinearizationComparison> by_type;
  int line = 0;
  for (std::string text; std::getline(in, text);) {
    if (text.empty()) continue;
    ++line;
    const auto where = [&](const std::string& what) {
      return invalid_argument(path + ":" + std::to_string(line) + ": " + what);
    };
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      return where(std::string("not JSON: ") + e.what());
    }
    if (!j["i"].is_number_unsigned() || !j["type"].is_string() || !j["keys"].is_array() ||
        !j["A"].is_object()) {
      return where("a factor needs i (index), type (string), keys (array) and A (object)");
    }
    for (const auto& name : j["keys"]) {
      if (!name.is_string() || !j["A"].contains(name.get<std::string>())) {
        return where("every key must be a string with a block in A");
      }
    }
    if (!j.contains("i") || !j.contains("type") || !j.contains("keys") || !j.contains("A") ||
        !j.contains("b")) {
      return where("a factor needs i, type, keys, A and b");
    }
    const auto i = j["i"].get<std::size_t>();
    if (i >= rc.graph.size()) return where("factor " + std::to_string(i) + " is not in the graph");
    const graph::Factor& f = *rc.graph.factors()[i];
    // Ours, whitened, in our variables' tangents.
    std::vector<Eigen::MatrixXd> J;
    Eigen::MatrixXd r = f.evaluate_error(at, &J);
    f.noise().whiten(r);
    for (auto& block : J) f.noise().whiten(block);
    // Both in GTSAM's variables, stacked in the file's key order.
    const Eigen::MatrixXd b_gtsam = json_matrix(j["b"]);
    int cols = 0;
    std::vector<Eigen::MatrixXd> A_blocks, ours_blocks;
    for (const auto& name : j["keys"]) {
      auto k = parse_reference_key(name.get<std::string>());
      if (!k) return where(k.status().message());
      const auto it = std::find(f.keys().begin(), f.keys().end(), k->key);
      if (it == f.keys().end()) return where("our factor has no variable " + k->key.str());
      auto S = gtsam_columns(*k, at);
      if (!S) return where(S.status().message());
      ours_blocks.push_back(J[static_cast<std::size_t>(it - f.keys().begin())] * *S);
      A_blocks.push_back(json_matrix(j["A"][name.get<std::string>()]));
      if (A_blocks.back().rows() != b_gtsam.rows() || A_blocks.back().cols() != S->cols()) {
        return where("block " + name.get<std::string>() + " has the wrong size");
      }
      cols += static_cast<int>(S->cols());
    }
    if (b_gtsam.rows() != r.rows()) return where("residual size differs from ours");
    Eigen::MatrixXd A(b_gtsam.rows(), cols), ours(r.rows(), cols);
    for (std::size_t n = 0, c = 0; n < A_blocks.size(); c += A_blocks[n].cols(), ++n) {
      A.middleCols(static_cast<Eigen::Index>(c), A_blocks[n].cols()) = A_blocks[n];
      ours.middleCols(static_cast<Eigen::Index>(c), ours_blocks[n].cols()) = ours_blocks[n];
    }
    FactorLinearizationComparison& c = by_type[j["type"].get<std::string>()];
    c.type = j["type"].get<std::string>();
    ++c.factors;
    const double info = relative_norm(ours.transpose() * ours, A.transpose() * A);
    if (info > c.max_information_error || c.worst_factor < 0) {
      c.max_information_error = info;
      c.worst_factor = static_cast<int>(i);
    }
    // Relative where the whitened residual is above one sigma, in sigmas
    // below (residuals of 1e-11 sigma are rounding on both sides).
    const double scale = std::max(1.0, b_gtsam.norm());
    c.max_gradient_error =
        std::max(c.max_gradient_error, (-(ours.transpose() * r) - A.transpose() * b_gtsam).norm() /
                                           (std::max(A.norm(), 1e-300) * scale));
    c.max_cost_error = std::max(
        c.max_cost_error, std::abs(r.squaredNorm() - b_gtsam.squaredNorm()) / (scale * scale));
  }
  if (line != static_cast<int>(rc.graph.size())) {
    return invalid_argument(path + " has " + std::to_string(line) + " factors, the graph " +
                            std::to_string(rc.graph.size()));
  }
  std::vector<FactorLinearizationComparison> out;
  for (auto& [type, c] : by_type) out.push_back(std::move(c));
  return out;
}

}  // namespace cobsp::io
