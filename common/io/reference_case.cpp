#include "io/reference_case.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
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

// Rows of numbers from a whitespace table with '#' comments, with their
// line numbers; every number finite.
struct TableRow {
  int line = 0;
  std::vector<double> v;
};
Result<std::vector<TableRow>> read_table(const std::string& path) {
  std::ifstream in(path);
  if (!in) return invalid_argument("cannot read " + path);
  std::vector<TableRow> rows;
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    TableRow row{n, {}};
    for (double x; ls >> x;) row.v.push_back(x);
    if (!ls.eof()) return file_error(path, n, "not a number");
    for (std::size_t c = 0; c < row.v.size(); ++c) {
      if (!std::isfinite(row.v[c])) {
        return file_error(path, n, "column " + std::to_string(c + 1) + " is not finite");
      }
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

// A unit quaternion's rotation, or an error for a (near) zero one.
Result<Eigen::Matrix3d> checked_rotation_wxyz(double w, double x, double y, double z) {
  const Eigen::Quaterniond q(w, x, y, z);
  if (!(q.norm() > 1e-6)) return invalid_argument("quaternion has zero norm");
  return Eigen::Matrix3d(q.normalized().toRotationMatrix());
}

// A JSON matrix (or vector, cols 1) of the given size with finite numbers.
Result<Eigen::MatrixXd> checked_matrix(const json& j, int rows, int cols, const std::string& what) {
  const auto bad = [&] {
    return invalid_argument(what + " must be " + std::to_string(rows) + "x" + std::to_string(cols) +
                            " finite numbers");
  };
  if (!j.is_array() || static_cast<int>(j.size()) != rows) return bad();
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    const json& row = j[static_cast<std::size_t>(r)];
    if (cols == 1 && row.is_number()) {
      m(r, 0) = row.get<double>();
    } else if (row.is_array() && static_cast<int>(row.size()) == cols) {
      for (int c = 0; c < cols; ++c) {
        if (!row[static_cast<std::size_t>(c)].is_number()) return bad();
        m(r, c) = row[static_cast<std::size_t>(c)].get<double>();
      }
    } else {
      return bad();
    }
  }
  if (!m.allFinite()) return bad();
  return m;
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
  for (const auto& [line, r] : *rows) {
    if (r.size() != 17) {
      return file_error(path, line,
                        "a state row needs 17 columns, got " + std::to_string(r.size()));
    }
    if (r[0] < 0 || r[0] != std::floor(r[0]) || r[0] > 1e9) {
      return file_error(path, line, "keyframe must be a non-negative integer");
    }
    StateRow s;
    s.x.p_WB = {r[1], r[2], r[3]};
    auto R = checked_rotation_wxyz(r[4], r[5], r[6], r[7]);
    if (!R) return file_error(path, line, R.status().message());
    s.x.R_WB = *R;
    s.x.v_WB = {r[8], r[9], r[10]};
    s.c.accel_bias = {r[11], r[12], r[13]};
    s.c.gyro_drift = {r[14], r[15], r[16]};
    if (!out.emplace(static_cast<int>(r[0]), s).second) {
      return file_error(path, line,
                        "keyframe " + std::to_string(static_cast<int>(r[0])) + " is listed twice");
    }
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
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    ++n;
    if (line.empty()) continue;
    try {
      const json j = json::parse(line);
      const auto field = [&](const char* key, int rows, int cols) {
        return checked_matrix(j.at(key), rows, cols, key);
      };
      auto b = field("biasHat_acc_gyro", 6, 1);
      auto theta = field("theta", 3, 1), dp = field("deltaP", 3, 1), dv = field("deltaV", 3, 1);
      auto H_gyro = field("H_biasOmega_9x3", 9, 3), H_acc = field("H_biasAcc_9x3", 9, 3);
      auto cov9 = field("cov9_ImuFactor", 9, 9), cov15 = field("cov15_CombinedImuFactor", 15, 15);
      for (const auto* m : {&b, &theta, &dp, &dv, &H_gyro, &H_acc, &cov9, &cov15}) {
        if (!*m) return file_error(path, n, m->status().message());
      }
      const double T = j.at("deltaTij").get<double>();
      if (!(std::isfinite(T) && T > 0)) return file_error(path, n, "deltaTij must be > 0");
      // The factors whiten with these: they must be covariances.
      for (const Eigen::MatrixXd* c : {&*cov9, &*cov15}) {
        if (Eigen::LLT<Eigen::MatrixXd>(*c).info() != Eigen::Success ||
            !c->isApprox(c->transpose(), 1e-9)) {
          return file_error(path, n,
                            "a pre-integration covariance is not symmetric positive "
                            "definite");
        }
      }
      const geometry::ImuCalibration bias_hat{b->block<3, 1>(3, 0), b->block<3, 1>(0, 0)};
      imu::Vector9 delta;
      delta << *theta, *dp, *dv;
      imu::Matrix9x6 H;
      H << *H_gyro, *H_acc;
      out.push_back(imu::PreintegratedImu::from_measurement(noise, bias_hat, T, delta, H, *cov9,
                                                            swap_bias_blocks15(*cov15)));
    } catch (const json::exception& e) {
      return file_error(path, n, e.what());
    }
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

// A comma-separated attribute value ("0.01,0.01,1") of exactly n finite
// numbers, each > 0 when `positive`.
Result<std::vector<double>> numbers(const std::map<std::string, std::string>& attributes,
                                    const std::string& key, std::size_t n, bool positive) {
  const auto it = attributes.find(key);
  if (it == attributes.end()) return invalid_argument("missing " + key + "=");
  std::vector<double> out;
  std::stringstream ss(it->second);
  for (std::string t; std::getline(ss, t, ',');) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != t.size() || t.empty())
      return invalid_argument(key + ": '" + t + "' is not a number");
    if (!std::isfinite(x) || (positive && !(x > 0))) {
      return invalid_argument(key + ": " + t +
                              (positive ? " must be finite and > 0" : " is not finite"));
    }
    out.push_back(x);
  }
  if (out.size() != n) {
    return invalid_argument(key + " needs " + std::to_string(n) + " values, got " +
                            std::to_string(out.size()));
  }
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
  if (!j.is_array() || j.empty()) return Eigen::MatrixXd();
  const bool nested = j[0].is_array();
  const std::size_t cols = nested ? j[0].size() : 1;
  Eigen::MatrixXd m(j.size(), cols);
  for (std::size_t r = 0; r < j.size(); ++r) {
    if (nested != j[r].is_array() || (nested && j[r].size() != cols)) return Eigen::MatrixXd();
    for (std::size_t c = 0; c < cols; ++c) {
      const json& x = nested ? j[r][c] : j[r];
      if (!x.is_number()) return Eigen::MatrixXd();
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = x.get<double>();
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

namespace {

struct RobotParams {
  imu::ImuNoise noise;
  graph::PinholeCamera camera;
};

Result<RobotParams> read_params(const std::string& path) {
  std::ifstream in(path);
  if (!in) return invalid_argument("cannot read " + path);
  RobotParams out;
  try {
    const json params = json::parse(in);
    const auto number = [&](const json& obj, const char* key) -> Result<double> {
      if (!obj.contains(key) || !obj[key].is_number()) {
        return invalid_argument(path + ": " + key + " must be a number");
      }
      const double x = obj[key].get<double>();
      if (!std::isfinite(x)) return invalid_argument(path + ": " + key + " is not finite");
      return x;
    };
    imu::ImuNoise& noise = out.noise;
    for (const auto& [field, key] :
         {std::pair{&noise.accel_cov, "gtsam_accelerometerCovariance"},
          std::pair{&noise.gyro_cov, "gtsam_gyroscopeCovariance"},
          std::pair{&noise.integration_cov, "gtsam_integrationCovariance"},
          std::pair{&noise.accel_bias_rw_cov, "gtsam_biasAccCovariance"},
          std::pair{&noise.gyro_drift_rw_cov, "gtsam_biasOmegaCovariance"}}) {
      auto x = number(params, key);
      if (!x) return x.status();
      *field = *x;
    }
    if (Status s = noise.validate(); !s) return invalid_argument(path + ": " + s.message());
    if (!params.contains("camera") || !params["camera"].is_object()) {
      return invalid_argument(path + ": camera must be an object");
    }
    const json& cam = params["camera"];
    graph::PinholeCamera& camera = out.camera;
    for (const auto& [field, key] : {std::pair{&camera.fx, "fx"}, std::pair{&camera.fy, "fy"},
                                     std::pair{&camera.cx, "cx"}, std::pair{&camera.cy, "cy"}}) {
      auto x = number(cam, key);
      if (!x) return x.status();
      if (!(*x > 0)) return invalid_argument(path + ": camera." + key + " must be > 0");
      *field = *x;
    }
    const json pose = cam.contains("body_P_cam") ? cam["body_P_cam"] : json::object();
    auto R = checked_matrix(pose.value("R", json()), 3, 3, path + ": camera.body_P_cam.R");
    auto t = checked_matrix(pose.value("t", json()), 3, 1, path + ": camera.body_P_cam.t");
    if (!R) return R.status();
    if (!t) return t.status();
    if (!(*R * R->transpose()).isIdentity(1e-9) || !(R->determinant() > 0)) {
      return invalid_argument(path + ": camera.body_P_cam.R is not a rotation");
    }
    camera.R_BC = *R;
    camera.p_BC = *t;
  } catch (const json::exception& e) {
    return invalid_argument(path + ": " + e.what());
  }
  return out;
}

// What the factor lines refer to.
struct FactorInputs {
  std::map<std::uint32_t, std::vector<imu::PreintegratedImu>> pims;
  std::map<std::uint32_t, std::map<int, StateRow>> truth;
  std::map<std::uint64_t, Eigen::Vector3d> landmark_truth;
  graph::PinholeCamera camera;
  graph::PoseJacobian pose_jacobian = graph::PoseJacobian::kExact;
};

// One line of factors.txt (its type already read from `ls`) into the graph.
Status add_factor(const std::string& type, std::istringstream& ls, const FactorInputs& in,
                  graph::FactorGraph& graph) {
  // The next key, which must be of `kind` (x, v, b or l).
  const auto key = [&](char kind) -> Result<ParsedKey> {
    std::string name;
    if (!(ls >> name)) return invalid_argument("missing key");
    auto k = parse_key(name);
    if (!k) return k.status();
    if (k->kind != kind) {
      return invalid_argument("key '" + name + "' must be of kind " + std::string(1, kind));
    }
    return k;
  };
  const auto state = [&](const ParsedKey& k) -> Result<const StateRow*> {
    const auto robot = in.truth.find(k.robot);
    if (robot == in.truth.end()) return invalid_argument("no robot " + std::to_string(k.robot));
    const auto row = robot->second.find(static_cast<int>(k.index));
    if (row == robot->second.end()) {
      return invalid_argument("no truth for keyframe " + std::to_string(k.index) + " of robot " +
                              std::to_string(k.robot));
    }
    return &row->second;
  };
  const auto sigmas = [](const std::vector<double>& s) {
    return NoiseModel::from_sigmas(
        Eigen::Map<const Eigen::VectorXd>(s.data(), static_cast<Eigen::Index>(s.size())));
  };
  if (type == "prior_pose" || type == "prior_vel" || type == "prior_bias") {
    auto k = key(type == "prior_pose" ? 'x' : type == "prior_vel" ? 'v' : 'b');
    if (!k) return k.status();
    auto t = state(*k);
    if (!t) return t.status();
    const auto a = attributes(ls);
    if (type == "prior_pose") {
      auto s = numbers(a, "sigmas", 6, true);
      if (!s) return s.status();
      graph.emplace<graph::PosePriorFactor>(to_key(*k), (*t)->x.R_WB, (*t)->x.p_WB, sigmas(*s),
                                            in.pose_jacobian);
    } else if (type == "prior_vel") {
      auto s = numbers(a, "sigma", 1, true);
      if (!s) return s.status();
      graph.emplace<graph::VelocityPriorFactor>(to_key(*k), (*t)->x.v_WB,
                                                NoiseModel::isotropic(3, (*s)[0]));
    } else {
      auto mean = numbers(a, "mean", 1, false);
      if (!mean || (*mean)[0] != 0) return invalid_argument("prior_bias needs mean=0");
      auto s = numbers(a, "sigmas", 6, true);
      if (!s) return s.status();
      graph.emplace<graph::CalibrationPriorFactor>(to_key(*k), geometry::ImuCalibration{},
                                                   NoiseModel::from_sigmas(bias_sigmas(*s)));
    }
    return Status::ok();
  }
  if (type == "combined_imu") {
    ParsedKey k[6];
    const char kinds[6] = {'x', 'v', 'x', 'v', 'b', 'b'};
    for (int i = 0; i < 6; ++i) {
      auto p = key(kinds[i]);
      if (!p) return p.status();
      k[i] = *p;
    }
    std::string ref;
    ls >> ref;  // preintegrated*.jsonl[i=<i>]
    const auto lb = ref.find("[i="), rb = ref.find(']');
    std::size_t used = 0;
    unsigned long i = 0;
    try {
      if (lb != std::string::npos && rb != std::string::npos && rb > lb + 3) {
        i = std::stoul(ref.substr(lb + 3, rb - lb - 3), &used);
      }
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != rb - lb - 3) {
      return invalid_argument("bad pre-integration reference '" + ref + "'");
    }
    const auto list = in.pims.find(k[0].robot);
    if (list == in.pims.end() || i >= list->second.size()) {
      return invalid_argument("pre-integration index " + std::to_string(i) + " out of range");
    }
    auto factor = graph::CombinedImuFactor::create(to_key(k[0]), to_key(k[2]), to_key(k[4]),
                                                   to_key(k[5]), list->second[i]);
    if (!factor) return factor.status().with_context("pre-integration '" + ref + "'");
    graph.add(std::move(*factor));
    return Status::ok();
  }
  if (type == "prior_point") {
    auto k = key('l');
    if (!k) return k.status();
    const auto truth = in.landmark_truth.find(k->index);
    if (truth == in.landmark_truth.end()) {
      return invalid_argument("landmark " + std::to_string(k->index) + " is not in landmarks.txt");
    }
    auto s = numbers(attributes(ls), "sigma", 1, true);
    if (!s) return s.status();
    graph.emplace<graph::LandmarkPriorFactor>(to_key(*k), truth->second,
                                              NoiseModel::isotropic(3, (*s)[0]));
    return Status::ok();
  }
  if (type == "projection") {
    auto kx = key('x');
    if (!kx) return kx.status();
    auto kl = key('l');
    if (!kl) return kl.status();
    double u = 0, v = 0;
    if (!(ls >> u >> v) || !std::isfinite(u) || !std::isfinite(v)) {
      return invalid_argument("projection needs finite pixel coordinates u v");
    }
    auto s = numbers(attributes(ls), "sigma", 1, true);
    if (!s) return s.status();
    graph.emplace<graph::ProjectionFactor>(to_key(*kx), to_key(*kl), Eigen::Vector2d(u, v),
                                           in.camera, NoiseModel::isotropic(2, (*s)[0]));
    return Status::ok();
  }
  if (type == "between_pose") {
    auto ka = key('x');
    if (!ka) return ka.status();
    auto kb = key('x');
    if (!kb) return kb.status();
    const auto a = attributes(ls);
    auto t = numbers(a, "measured_t", 3, false);
    if (!t) return t.status();
    auto q = numbers(a, "measured_q_wxyz", 4, false);
    if (!q) return q.status();
    auto R = checked_rotation_wxyz((*q)[0], (*q)[1], (*q)[2], (*q)[3]);
    if (!R) return invalid_argument("measured_q_wxyz: " + R.status().message());
    auto s = numbers(a, "sigmas", 6, true);
    if (!s) return s.status();
    graph.emplace<graph::RelativePoseFactor>(to_key(*ka), to_key(*kb),
                                             Eigen::Vector3d((*t)[0], (*t)[1], (*t)[2]), *R,
                                             sigmas(*s), in.pose_jacobian);
    return Status::ok();
  }
  return invalid_argument("unknown factor type '" + type + "'");
}

}  // namespace

Result<ReferenceCase> load_reference_case(const std::string& dir,
                                          const ReferenceCaseOptions& options) {
  ReferenceCase rc;
  rc.dir = dir;
  const bool multi = fs::exists(dir + "/params_r1.json");
  if (!fs::exists(dir + "/factors.txt")) {
    return invalid_argument(dir + " has no factors.txt (not a factor-graph case)");
  }
  rc.robots = multi ? std::vector<std::uint32_t>{1, 2} : std::vector<std::uint32_t>{1};
  FactorInputs in;
  in.pose_jacobian = options.gtsam_linearization ? graph::PoseJacobian::kGtsamShortcut
                                                 : graph::PoseJacobian::kExact;
  for (std::uint32_t r : rc.robots) {
    const std::string sfx = robot_suffix(multi, r);
    auto params = read_params(dir + "/params" + sfx + ".json");
    if (!params) return params.status();
    in.camera = params->camera;
    auto p = read_preintegrated(dir + "/preintegrated" + sfx + ".jsonl", params->noise);
    if (!p) return p.status();
    in.pims[r] = std::move(p).value();
    auto t = read_states(dir + "/truth_keyframes" + sfx + ".txt");
    if (!t) return t.status();
    in.truth[r] = std::move(t).value();
    auto init = read_states(dir + "/initial_values" + sfx + ".txt");
    if (!init) return init.status();
    for (const auto& [kf, s] : *init) {
      rc.initial.insert_or_assign(Key::nav_state(r, kf), s.x);
      rc.initial.insert_or_assign(Key::calibration(r, kf), s.c);
      rc.last_keyframe = std::max(rc.last_keyframe, static_cast<std::uint32_t>(kf));
    }
    // GTSAM's answers are optional (a new case has none), but must be
    // readable where present.
    if (const std::string path = dir + "/map_estimate" + sfx + ".txt"; fs::exists(path)) {
      auto map = read_states(path);
      if (!map) return map.status();
      for (const auto& [kf, s] : *map) {
        rc.gtsam_map.insert_or_assign(Key::nav_state(r, kf), s.x);
        rc.gtsam_map.insert_or_assign(Key::calibration(r, kf), s.c);
      }
    }
  }
  // landmarks.txt: id x y z known init_x init_y init_z
  const std::string landmarks = dir + "/landmarks.txt";
  auto lm = read_table(landmarks);
  if (!lm) return lm.status();
  for (const auto& [line, r] : *lm) {
    if (r.size() != 8) return file_error(landmarks, line, "a landmark row needs 8 columns");
    if (r[0] < 0 || r[0] != std::floor(r[0])) {
      return file_error(landmarks, line, "id must be a non-negative integer");
    }
    const auto id = static_cast<std::uint64_t>(r[0]);
    in.landmark_truth[id] = {r[1], r[2], r[3]};
    rc.initial.insert_or_assign(Key::landmark(id), graph::Point3{{r[5], r[6], r[7]}});
  }
  if (const std::string path = dir + "/map_landmarks.txt"; fs::exists(path)) {
    auto map = read_table(path);
    if (!map) return map.status();
    for (const auto& [line, r] : *map) {
      if (r.size() != 4 || r[0] < 0) return file_error(path, line, "a row needs id x y z");
      rc.gtsam_map.insert_or_assign(Key::landmark(static_cast<std::uint64_t>(r[0])),
                                    graph::Point3{{r[1], r[2], r[3]}});
    }
  }
  if (std::ifstream s(dir + "/map_summary.json"); s) {
    try {
      rc.summary = json::parse(s);
    } catch (const json::exception& e) {
      return invalid_argument(dir + "/map_summary.json: " + e.what());
    }
  }

  const std::string path = dir + "/factors.txt";
  std::ifstream factors(path);
  int n = 0;
  std::vector<int> factor_lines;
  for (std::string line; std::getline(factors, line);) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string type;
    ls >> type;
    ++rc.factor_counts[type];
    if (Status s = add_factor(type, ls, in, rc.graph); !s) return file_error(path, n, s.message());
    factor_lines.push_back(n);
  }
  // Every variable a factor uses needs an initial value.
  for (std::size_t i = 0; i < rc.graph.size(); ++i) {
    for (Key k : rc.graph.factors()[i]->keys()) {
      if (!rc.initial.contains(k)) {
        return file_error(path, factor_lines[i], k.str() + " has no initial value");
      }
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
