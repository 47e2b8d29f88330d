#include "io/reference_case.hpp"

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "graph/factors.hpp"

namespace cobsp::io {
namespace {

using graph::Key;
using graph::NoiseModel;
using json = nlohmann::json;
namespace fs = std::filesystem;

Status file_error(const std::string& path, int line, const std::string& what) {
  return invalid_argument(path + ":" + std::to_string(line) + ": " + what);
}

// Rows of numbers from a whitespace table with '#' comments.
Result<std::vector<std::vector<double>>> read_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) return invalid_argument("cannot read " + path);
  std::vector<std::vector<double>> rows;
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::vector<double> row;
    for (double x; ls >> x;) row.push_back(x);
    if (!ls.eof()) return file_error(path, n, "not a number");
    rows.push_back(std::move(row));
  }
  return rows;
}

Eigen::Matrix3d rotation_wxyz(double w, double x, double y, double z) {
  return Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
}

// kf px py pz qw qx qy qz vx vy vz bax bay baz bgx bgy bgz
struct StateRow {
  geometry::NavState x;
  geometry::ImuCalibration c;
};
Result<std::map<int, StateRow>> read_states(const std::string& path) {
  auto rows = read_table(path);
  if (!rows) return rows.status();
  std::map<int, StateRow> out;
  for (const auto& r : *rows) {
    if (r.size() < 17) return invalid_argument(path + ": a state row needs 17 columns");
    StateRow s;
    s.x.p_WB = {r[1], r[2], r[3]};
    s.x.R_WB = rotation_wxyz(r[4], r[5], r[6], r[7]);
    s.x.v_WB = {r[8], r[9], r[10]};
    s.c.accel_bias = {r[11], r[12], r[13]};
    s.c.gyro_drift = {r[14], r[15], r[16]};
    out[static_cast<int>(r[0])] = s;
  }
  return out;
}

// Swaps GTSAM's [acc, gyro] blocks (or indices) into [drift, bias].
Eigen::VectorXd bias_sigmas(const std::vector<double>& s) {
  Eigen::VectorXd out(6);
  out << s[3], s[4], s[5], s[0], s[1], s[2];
  return out;
}

Eigen::MatrixXd swap_bias_blocks15(const Eigen::MatrixXd& c) {
  Eigen::VectorXi p(15);
  for (int i = 0; i < 9; ++i) p(i) = i;
  for (int i = 0; i < 3; ++i) {
    p(9 + i) = 12 + i;
    p(12 + i) = 9 + i;
  }
  Eigen::MatrixXd out(15, 15);
  for (int r = 0; r < 15; ++r)
    for (int k = 0; k < 15; ++k) out(r, k) = c(p(r), p(k));
  return out;
}

Result<std::vector<imu::PreintegratedImu>> read_preintegrated(const std::string& path,
                                                              const imu::ImuNoise& noise) {
  std::ifstream in(path);
  if (!in) return invalid_argument("cannot read " + path);
  std::vector<imu::PreintegratedImu> out;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    const json j = json::parse(line);
    const Eigen::VectorXd b = json_matrix(j["biasHat_acc_gyro"]);
    const geometry::ImuCalibration bias_hat{b.segment<3>(3), b.head<3>()};
    imu::Vector9 delta;
    delta << json_matrix(j["theta"]), json_matrix(j["deltaP"]), json_matrix(j["deltaV"]);
    imu::Matrix9x6 H;
    H << json_matrix(j["H_biasOmega_9x3"]), json_matrix(j["H_biasAcc_9x3"]);
    out.push_back(imu::PreintegratedImu::from_measurement(
        noise, bias_hat, j["deltaTij"].get<double>(), delta, H, json_matrix(j["cov9_ImuFactor"]),
        swap_bias_blocks15(json_matrix(j["cov15_CombinedImuFactor"]))));
  }
  return out;
}

// "x0" (robot 1), "x2_17", "v1_3", "b0", "l4758".
struct ParsedKey {
  char kind;
  std::uint32_t robot;
  std::uint64_t index;
};
Result<ParsedKey> parse_key(const std::string& s) {
  if (s.size() < 2) return invalid_argument("bad key '" + s + "'");
  ParsedKey k{s[0], 1, 0};
  const std::string rest = s.substr(1);
  try {
    if (k.kind == 'l') {
      k.index = std::stoull(rest);
    } else if (auto u = rest.find('_'); u != std::string::npos) {
      k.robot = static_cast<std::uint32_t>(std::stoul(rest.substr(0, u)));
      k.index = std::stoull(rest.substr(u + 1));
    } else {
      k.index = std::stoull(rest);
    }
  } catch (const std::exception&) {
    return invalid_argument("bad key '" + s + "'");
  }
  if (k.kind != 'x' && k.kind != 'v' && k.kind != 'b' && k.kind != 'l') {
    return invalid_argument("unknown key kind in '" + s + "'");
  }
  return k;
}

Key to_key(const ParsedKey& k) {
  switch (k.kind) {
    case 'x':
    case 'v':
      return Key::nav_state(k.robot, k.index);
    case 'b':
      return Key::calibration(k.robot, k.index);
    default:
      return Key::landmark(k.index);
  }
}

std::map<std::string, std::string> attributes(std::istringstream& ls) {
  std::map<std::string, std::string> a;
  for (std::string tok; ls >> tok;) {
    const auto eq = tok.find('=');
    if (eq != std::string::npos) a[tok.substr(0, eq)] = tok.substr(eq + 1);
  }
  return a;
}

std::vector<double> numbers(const std::string& csv) {
  std::vector<double> out;
  std::stringstream ss(csv);
  for (std::string t; std::getline(ss, t, ',');) out.push_back(std::stod(t));
  return out;
}

std::string robot_suffix(bool multi, std::uint32_t r) {
  return multi ? "_r" + std::to_string(r) : "";
}

}  // namespace

Result<ReferenceKey> parse_reference_key(const std::string& name) {
  auto k = parse_key(name);
  if (!k) return k.status();
  return ReferenceKey{k->kind, to_key(*k)};
}

Eigen::MatrixXd json_matrix(const json& j) {
  Eigen::MatrixXd m(j.size(), j[0].is_array() ? j[0].size() : 1);
  for (std::size_t r = 0; r < j.size(); ++r) {
    if (j[r].is_array()) {
      for (std::size_t c = 0; c < j[r].size(); ++c) m(r, c) = j[r][c].get<double>();
    } else {
      m(r, 0) = j[r].get<double>();
    }
  }
  return m;
}

Eigen::Matrix<double, 15, 15> gtsam_to_cobsp_state(const Eigen::Matrix3d& R_WB) {
  Eigen::Matrix<double, 15, 15> M = Eigen::Matrix<double, 15, 15>::Zero();
  M.block<3, 3>(0, 3) = R_WB;          // dp_W = R dt_B
  M.block<3, 3>(3, 6).setIdentity();   // dv
  M.block<3, 3>(6, 0).setIdentity();   // dtheta
  M.block<3, 3>(9, 12).setIdentity();  // drift = gyro
  M.block<3, 3>(12, 9).setIdentity();  // bias = acc
  return M;
}

Result<ReferenceCase> load_reference_case(const std::string& dir,
                                          const ReferenceCaseOptions& options) {
  const graph::PoseJacobian pose_jacobian = options.gtsam_linearization
                                                ? graph::PoseJacobian::kGtsamShortcut
                                                : graph::PoseJacobian::kExact;
  ReferenceCase rc;
  rc.dir = dir;
  const bool multi = fs::exists(dir + "/params_r1.json");
  if (!fs::exists(dir + "/factors.txt")) {
    return invalid_argument(dir + " has no factors.txt (not a factor-graph case)");
  }
  rc.robots = multi ? std::vector<std::uint32_t>{1, 2} : std::vector<std::uint32_t>{1};
  std::map<std::uint32_t, std::vector<imu::PreintegratedImu>> pims;
  std::map<std::uint32_t, std::map<int, StateRow>> truth;
  graph::PinholeCamera camera;
  for (std::uint32_t r : rc.robots) {
    const std::string sfx = robot_suffix(multi, r);
    std::ifstream pin(dir + "/params" + sfx + ".json");
    if (!pin) return invalid_argument("cannot read " + dir + "/params" + sfx + ".json");
    const json params = json::parse(pin);
    imu::ImuNoise noise;
    noise.accel_cov = params["gtsam_accelerometerCovariance"].get<double>();
    noise.gyro_cov = params["gtsam_gyroscopeCovariance"].get<double>();
    noise.integration_cov = params["gtsam_integrationCovariance"].get<double>();
    noise.accel_bias_rw_cov = params["gtsam_biasAccCovariance"].get<double>();
    noise.gyro_drift_rw_cov = params["gtsam_biasOmegaCovariance"].get<double>();
    const json& cam = params["camera"];
    camera.fx = cam["fx"].get<double>();
    camera.fy = cam["fy"].get<double>();
    camera.cx = cam["cx"].get<double>();
    camera.cy = cam["cy"].get<double>();
    camera.R_BC = json_matrix(cam["body_P_cam"]["R"]);
    camera.p_BC = json_matrix(cam["body_P_cam"]["t"]);
    auto p = read_preintegrated(dir + "/preintegrated" + sfx + ".jsonl", noise);
    if (!p) return p.status();
    pims[r] = std::move(p).value();
    auto t = read_states(dir + "/truth_keyframes" + sfx + ".txt");
    if (!t) return t.status();
    truth[r] = std::move(t).value();
    auto init = read_states(dir + "/initial_values" + sfx + ".txt");
    if (!init) return init.status();
    for (const auto& [kf, s] : *init) {
      rc.initial.insert_or_assign(Key::nav_state(r, kf), s.x);
      rc.initial.insert_or_assign(Key::calibration(r, kf), s.c);
      rc.last_keyframe = std::max(rc.last_keyframe, static_cast<std::uint32_t>(kf));
    }
    if (auto map = read_states(dir + "/map_estimate" + sfx + ".txt"); map) {
      for (const auto& [kf, s] : *map) {
        rc.gtsam_map.insert_or_assign(Key::nav_state(r, kf), s.x);
        rc.gtsam_map.insert_or_assign(Key::calibration(r, kf), s.c);
      }
    }
  }
  // landmarks.txt: id x y z known init_x init_y init_z
  auto lm = read_table(dir + "/landmarks.txt");
  if (!lm) return lm.status();
  std::map<std::uint64_t, Eigen::Vector3d> landmark_truth;
  for (const auto& r : *lm) {
    if (r.size() < 8) return invalid_argument(dir + "/landmarks.txt: rows need 8 columns");
    const auto id = static_cast<std::uint64_t>(r[0]);
    landmark_truth[id] = {r[1], r[2], r[3]};
    rc.initial.insert_or_assign(Key::landmark(id), graph::Point3{{r[5], r[6], r[7]}});
  }
  if (auto map = read_table(dir + "/map_landmarks.txt"); map) {
    for (const auto& r : *map) {
      rc.gtsam_map.insert_or_assign(Key::landmark(static_cast<std::uint64_t>(r[0])),
                                    graph::Point3{{r[1], r[2], r[3]}});
    }
  }
  if (std::ifstream s(dir + "/map_summary.json"); s) rc.summary = json::parse(s);

  const std::string path = dir + "/factors.txt";
  std::ifstream in(path);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string type;
    ls >> type;
    ++rc.factor_counts[type];
    auto key_arg = [&]() -> Result<ParsedKey> {
      std::string s;
      ls >> s;
      return parse_key(s);
    };
    try {
      if (type == "prior_pose" || type == "prior_vel" || type == "prior_bias") {
        auto k = key_arg();
        if (!k) return file_error(path, n, k.status().message());
        const auto a = attributes(ls);
        const StateRow& t = truth.at(k->robot).at(static_cast<int>(k->index));
        if (type == "prior_pose") {
          const auto s = numbers(a.at("sigmas"));
          rc.graph.emplace<graph::PosePriorFactor>(
              to_key(*k), t.x.R_WB, t.x.p_WB,
              NoiseModel::from_sigmas(Eigen::Map<const Eigen::VectorXd>(s.data(), 6)),
              pose_jacobian);
        } else if (type == "prior_vel") {
          rc.graph.emplace<graph::VelocityPriorFactor>(
              to_key(*k), t.x.v_WB, NoiseModel::isotropic(3, std::stod(a.at("sigma"))));
        } else {
          if (a.at("mean") != "0") return file_error(path, n, "prior_bias mean must be 0");
          rc.graph.emplace<graph::CalibrationPriorFactor>(
              to_key(*k), geometry::ImuCalibration{},
              NoiseModel::from_sigmas(bias_sigmas(numbers(a.at("sigmas")))));
        }
      } else if (type == "combined_imu") {
        ParsedKey k[6];
        for (auto& kk : k) {
          auto p = key_arg();
          if (!p) return file_error(path, n, p.status().message());
          kk = *p;
        }
        std::string ref;
        ls >> ref;  // preintegrated*.jsonl[i=<i>]
        const auto lb = ref.find("[i="), rb = ref.find(']');
        if (lb == std::string::npos || rb == std::string::npos) {
          return file_error(path, n, "bad pre-integration reference '" + ref + "'");
        }
        const auto i = std::stoul(ref.substr(lb + 3, rb - lb - 3));
        const auto& list = pims.at(k[0].robot);
        if (i >= list.size()) return file_error(path, n, "pre-integration index out of range");
        rc.graph.emplace<graph::CombinedImuFactor>(to_key(k[0]), to_key(k[2]), to_key(k[4]),
                                                   to_key(k[5]), list[i]);
      } else if (type == "prior_point") {
        auto k = key_arg();
        if (!k) return file_error(path, n, k.status().message());
        const auto a = attributes(ls);
        rc.graph.emplace<graph::LandmarkPriorFactor>(
            to_key(*k), landmark_truth.at(k->index),
            NoiseModel::isotropic(3, std::stod(a.at("sigma"))));
      } else if (type == "projection") {
        auto kx = key_arg();
        auto kl = key_arg();
        if (!kx || !kl) return file_error(path, n, "bad keys");
        double u, v;
        ls >> u >> v;
        const auto a = attributes(ls);
        rc.graph.emplace<graph::ProjectionFactor>(
            to_key(*kx), to_key(*kl), Eigen::Vector2d(u, v), camera,
            NoiseModel::isotropic(2, std::stod(a.at("sigma"))));
      } else if (type == "between_pose") {
        auto ka = key_arg();
        auto kb = key_arg();
        if (!ka || !kb) return file_error(path, n, "bad keys");
        const auto a = attributes(ls);
        const auto t = numbers(a.at("measured_t"));
        const auto q = numbers(a.at("measured_q_wxyz"));
        const auto s = numbers(a.at("sigmas"));
        rc.graph.emplace<graph::RelativePoseFactor>(
            to_key(*ka), to_key(*kb), Eigen::Vector3d(t[0], t[1], t[2]),
            rotation_wxyz(q[0], q[1], q[2], q[3]),
            NoiseModel::from_sigmas(Eigen::Map<const Eigen::VectorXd>(s.data(), 6)),
            pose_jacobian);
      } else {
        return file_error(path, n, "unknown factor type '" + type + "'");
      }
    } catch (const std::exception& e) {
      return file_error(path, n, std::string("malformed line: ") + e.what());
    }
  }
  // Landmarks that no factor uses would make the system singular: drop them
  // from the initial values (they are not in GTSAM's graph either).
  std::set<Key> used;
  for (const auto& f : rc.graph.factors())
    for (Key k : f->keys()) used.insert(k);
  graph::Values pruned;
  for (const auto& [k, v] : rc.initial) {
    if (used.count(k)) pruned.insert_or_assign(k, v);
  }
  rc.initial = std::move(pruned);
  return rc;
}

}  // namespace cobsp::io
