// Access to the GTSAM reference data in ../shared/reference/gtsam (see its
// README.txt). Tests fail, not skip, when it is missing: CI always has it.
#pragma once

#include <Eigen/Core>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace cobsp::testing {

inline std::string reference_dir() { return COBSP_REFERENCE_DIR; }

inline std::vector<nlohmann::json> load_jsonl(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read reference file " + path);
  std::vector<nlohmann::json> out;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  }
  return out;
}

inline nlohmann::json load_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read reference file " + path);
  return nlohmann::json::parse(in);
}

// A JSON vector or row-major nested array as an Eigen matrix.
inline Eigen::MatrixXd to_matrix(const nlohmann::json& j) {
  if (!j.is_array() || j.empty()) return Eigen::MatrixXd();
  if (!j[0].is_array()) {
    Eigen::MatrixXd v(j.size(), 1);
    for (std::size_t i = 0; i < j.size(); ++i) v(i, 0) = j[i].get<double>();
    return v;
  }
  Eigen::MatrixXd m(j.size(), j[0].size());
  for (std::size_t r = 0; r < j.size(); ++r) {
    for (std::size_t c = 0; c < j[r].size(); ++c) m(r, c) = j[r][c].get<double>();
  }
  return m;
}

// ||a - b|| / ||b|| (Frobenius), or ||a - b|| when b is zero.
inline double relative_error(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const double nb = b.norm();
  return nb > 0.0 ? (a - b).norm() / nb : (a - b).norm();
}

}  // namespace cobsp::testing
