// `cobsp reference` / cobsp-reference DIR: runs cobsp's estimator on a folder in the reference
// format of ../shared/reference/gtsam (small_case and two_robot_case
// layouts) and prints, as JSON: the MAP estimate summary, the marginals the
// folder's map_summary.json lists, the differences from GTSAM's values, and
// timings. Exit code 0 on success, 1 when the case cannot be run, 2 when
// its files cannot be read (the error names file, line and field).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "reference_command.hpp"

#include "core/allocator.hpp"
#include "graph/batch_solver.hpp"
#include "io/raw_case.hpp"
#include "io/reference_case.hpp"
#include "io/reference_comparison.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;
using namespace cobsp;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

json to_json(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

// Per robot, the last keyframe's marginal covariances at our MAP (cobsp's
// layouts, geometry/nav_state.hpp): position, velocity, attitude, the
// calibration, and their 15x15 joint.
Result<json> last_marginals(const io::ReferenceCase& rc, const graph::Values& map) {
  auto marginals = graph::Marginals::compute(rc.graph, map);
  if (!marginals) return marginals.status().with_context("marginals at our MAP");
  json out = json::array();
  for (std::uint32_t r : rc.robots) {
    const Eigen::MatrixXd P = marginals->joint(
        {graph::Key::nav_state(r, rc.last_keyframe), graph::Key::calibration(r, rc.last_keyframe)});
    out.push_back({{"robot", r},
                   {"keyframe", rc.last_keyframe},
                   {"position_W_m2", to_json(P.block(0, 0, 3, 3))},
                   {"velocity_W_m2_s2", to_json(P.block(3, 3, 3, 3))},
                   {"attitude_B_rad2", to_json(P.block(6, 6, 3, 3))},
                   {"gyro_drift_rad2_s2", to_json(P.block(9, 9, 3, 3))},
                   {"accel_bias_m2_s4", to_json(P.block(12, 12, 3, 3))},
                   {"joint_15x15", to_json(P)},
                   {"joint_layout", "[dp_W, dv_W, dtheta_B, gyro drift, accel bias]"}});
  }
  return out;
}

// 2 for a malformed GTSAM answer file, 1 for anything else.
int input_error_code(const Status& s) { return s.code() == StatusCode::kInvalidArgument ? 2 : 1; }

// Exit code 2 for input that cannot be read (a malformed file), 1 for a
// case that was read but could not be run.
int fail(const std::string& dir, const std::string& why, int code = 1) {
  std::printf("%s\n", json{{"dir", dir}, {"ok", false}, {"error", why}}.dump(2).c_str());
  return code;
}

}  // namespace

// The raw layout: the estimator keyframe by keyframe, compared with
// GTSAM's iSAM2 runs on the same scenario in ../benchmarks where the
// keyframe count matches (100, 300, 1000).
int run_raw(const std::string& dir, const io::RawRunOptions& options) {
  const auto t_load = Clock::now();
  auto rc = io::load_raw_case(dir);
  if (!rc) return fail(dir, rc.status().to_string(), 2);
  const double load_s = seconds_since(t_load);
  auto run = io::run_raw_case(*rc, options);
  if (!run) return fail(dir, run.status().to_string());
  json out;
  out["dir"] = dir;
  out["ok"] = true;
  out["layout"] = "raw measurements (scenario_full)";
  out["keyframes"] = run->keyframes;
  out["factors"] = run->factors;
  out["landmarks"] = run->landmarks;
  out["final_cost"] = run->final_solve.final_cost;
  out["cost_before_final_solve"] = run->cost_before_final_solve;
  out["reintegrated_intervals"] = run->reintegrated_intervals;
  const auto& x = run->estimate.get<graph::NavState>(graph::Key::nav_state(1, run->keyframes - 1));
  out["last_state"] = {{"keyframe", run->keyframes - 1},
                       {"p_WB", {x.p_WB.x(), x.p_WB.y(), x.p_WB.z()}}};
  std::vector<double> t = run->keyframe_seconds;
  std::sort(t.begin(), t.end());
  const auto pct = [&](double q) {
    return t.empty() ? 0.0 : t[static_cast<std::size_t>(q * (t.size() - 1))];
  };
  double keyframes_s = 0.0;
  for (double x : t) keyframes_s += x;
  out["timings_s"] = {{"load", load_s},
                      {"run", run->total_seconds},
                      {"keyframes", keyframes_s},
                      {"per_keyframe_median", pct(0.5)},
                      {"per_keyframe_p95", pct(0.95)},
                      {"per_keyframe_max", t.empty() ? 0.0 : t.back()}};
  out["solve_every"] = options.solve_every;
  out["lag_keyframes"] = options.lag_keyframes;
  out["incremental"] = options.incremental;
  if (options.incremental) {
    out["incremental_keyframes"] = run->incremental_keyframes;
    out["swapped_factors"] = run->swapped_factors;
    for (const auto& a : run->accuracy) {
      out["accuracy"].push_back({{"keyframe", a.keyframe},
                                 {"online_cost", a.online_cost},
                                 {"batch_cost", a.batch_cost},
                                 {"newest_position_error_m", a.newest_position_error_m},
                                 {"newest_position_sigma_m", a.newest_position_sigma_m}});
    }
  }
  if (run->last_covariance.size() > 0) {
    out["last_position_covariance_trace_m2"] = run->last_covariance.block(0, 0, 3, 3).trace();
  }
  for (const char* kind : {"res_N", "res_default_N"}) {
    const std::string path =
        dir + "/../benchmarks/" + kind + std::to_string(run->keyframes) + ".json";
    std::ifstream in(path);
    if (!in) continue;
    const json b = json::parse(in);
    out["gtsam_isam2"][kind] = {
        {"graph_error_at_isam_estimate", b.value("graph_error_at_isam_estimate", 0.0)},
        {"n_factors", b.value("n_factors", 0)},
        {"n_landmarks", b.value("n_landmarks", 0)},
        {"isam2_params", b.value("isam2_params", "")}};
  }
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

namespace cobsp::tools {

int reference_command(int argc, char** argv) {
  if (cobsp::Status s = cobsp::keep_large_allocations_on_heap(); !s) {
    std::fprintf(stderr, "warning: %s (runs slower)\n", s.message().c_str());
  }
  io::RawRunOptions raw;
  // Incremental by default: the same final estimate and error as batch
  // solves every 25 keyframes (docs/performance.md), and the per-keyframe
  // estimate and covariance online.
  raw.incremental = true;
  io::ReferenceCaseOptions case_options;
  std::string dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--keyframes" && i + 1 < argc) {
      raw.max_keyframes = std::atoi(argv[++i]);
    } else if (a == "--incremental") {
      raw.incremental = true;
    } else if (a == "--batch") {
      raw.incremental = false;
    } else if (a == "--relinearize-scale" && i + 1 < argc) {
      // Multiplies every default re-linearisation threshold.
      const double f = std::atof(argv[++i]);
      auto& t = raw.incremental_options.thresholds;
      for (double* v : {&t.position, &t.velocity, &t.rotation, &t.drift, &t.bias, &t.landmark}) {
        *v *= f;
      }
    } else if (a == "--relinearize-every" && i + 1 < argc) {
      raw.incremental_options.relinearize_every = std::atoi(argv[++i]);
    } else if (a == "--recent-last" && i + 1 < argc) {
      raw.incremental_options.recent_updates_last = std::atoi(argv[++i]);
    } else if (a == "--accuracy-every" && i + 1 < argc) {
      raw.accuracy_every = std::atoi(argv[++i]);
    } else if (a == "--reserve" && i + 1 < argc) {
      raw.incremental_options.reserve_dims = std::atoi(argv[++i]);
    } else if (a == "--batch-fraction" && i + 1 < argc) {
      raw.incremental_options.batch_fraction = std::atof(argv[++i]);
    } else if (a == "--lag" && i + 1 < argc) {
      raw.lag_keyframes = std::atoi(argv[++i]);
      raw.incremental = false;  // fixed-lag smoothing solves in batch
    } else if (a == "--solve-every" && i + 1 < argc) {
      raw.solve_every = std::atoi(argv[++i]);
    } else if (a == "--gtsam-linearization") {
      case_options.gtsam_linearization = true;
    } else if (dir.empty()) {
      dir = a;
    } else {
      dir.clear();
      break;
    }
  }
  if (dir.empty()) {
    std::fprintf(
        stderr,
        "usage: cobsp-reference DIR [--gtsam-linearization]\n"
        "       cobsp-reference RAW_DIR [--keyframes N] [--relinearize-scale F]\n"
        "         [--relinearize-every N] [--batch-fraction F] [--recent-last N] [--reserve DIMS]\n"
        "         [--accuracy-every N]          (incremental smoother, the default)\n"
        "       cobsp-reference RAW_DIR --batch [--keyframes N] [--solve-every N] [--lag N]\n");
    return 2;
  }
  if (!std::filesystem::exists(dir + "/factors.txt") && std::filesystem::exists(dir + "/imu.txt")) {
    return run_raw(dir, raw);
  }
  const auto t_load = Clock::now();
  auto rc = io::load_reference_case(dir, case_options);
  if (!rc) return fail(dir, rc.status().to_string(), 2);
  const double load_s = seconds_since(t_load);

  graph::SolverOptions options;
  options.relative_tolerance = options.absolute_tolerance = 1e-16;
  options.max_iterations = 200;
  graph::Values map = rc->initial;
  const graph::SolveSummary summary = graph::solve(rc->graph, map, options);
  if (!summary.ok()) return fail(dir, summary.message);

  json out;
  out["dir"] = dir;
  out["ok"] = true;
  out["linearization"] = case_options.gtsam_linearization
                             ? "gtsam (PriorFactor<Pose3> H = I, BetweenFactor<Pose3> without "
                               "Local's Jacobian; for comparison only)"
                             : "exact";
  out["factors"] = rc->factor_counts;
  out["variables"] = map.size();
  out["solve"] = {
      {"status", graph::to_string(summary.status)}, {"message", summary.message},
      {"iterations", summary.iterations},           {"initial_cost", summary.initial_cost},
      {"final_cost", summary.final_cost},           {"seconds", summary.seconds}};
  json robots = json::array();
  for (std::uint32_t r : rc->robots) {
    const auto& x = map.get<graph::NavState>(graph::Key::nav_state(r, rc->last_keyframe));
    const auto& c = map.get<graph::ImuCalibration>(graph::Key::calibration(r, rc->last_keyframe));
    robots.push_back({{"robot", r},
                      {"keyframe", rc->last_keyframe},
                      {"p_WB", {x.p_WB.x(), x.p_WB.y(), x.p_WB.z()}},
                      {"v_WB", {x.v_WB.x(), x.v_WB.y(), x.v_WB.z()}},
                      {"gyro_drift", {c.gyro_drift.x(), c.gyro_drift.y(), c.gyro_drift.z()}},
                      {"accel_bias", {c.accel_bias.x(), c.accel_bias.y(), c.accel_bias.z()}}});
  }
  out["last_states"] = robots;
  auto last = last_marginals(*rc, map);
  if (!last) return fail(dir, last.status().to_string());
  out["last_marginals_at_our_map"] = *last;

  if (!rc->gtsam_map.size() || rc->summary.is_null()) {
    out["gtsam"] = nullptr;
  } else {
    const auto t_cmp = Clock::now();
    auto cmp = io::compare_with_gtsam(*rc, map);
    if (!cmp) return fail(dir, cmp.status().to_string(), input_error_code(cmp.status()));
    json marginals = json::array();
    for (const auto& m : cmp->marginals) {
      marginals.push_back({{"name", m.name},
                           {"relative_error", m.relative_error},
                           {"trace", m.trace_ours},
                           {"trace_gtsam", m.trace_gtsam}});
    }
    out["gtsam"] = {{"final_error", cmp->gtsam_cost},
                    {"our_cost_at_gtsam_map", cmp->cost_at_gtsam_map},
                    {"newton_decrement_at_our_map", cmp->newton_decrement},
                    {"newton_decrement_at_gtsam_map", cmp->newton_decrement_at_gtsam_map},
                    {"whitened_distance_between_maps", cmp->whitened_distance},
                    {"max_position_diff_m", cmp->max_position_diff},
                    {"max_rotation_diff_rad", cmp->max_rotation_diff},
                    {"max_velocity_diff_m_s", cmp->max_velocity_diff},
                    {"max_calibration_diff", cmp->max_calibration_diff},
                    {"max_landmark_diff_m", cmp->max_landmark_diff},
                    {"max_cross_correlation_diff", cmp->max_cross_correlation_diff},
                    {"marginals_at_gtsam_map", marginals},
                    {"seconds", seconds_since(t_cmp)}};
    if (std::filesystem::exists(dir + "/map_linearization.jsonl")) {
      auto lin = io::compare_linearization(*rc);
      if (!lin) return fail(dir, lin.status().to_string(), input_error_code(lin.status()));
      json by_type = json::object();
      for (const auto& c : *lin) {
        by_type[c.type] = {{"factors", c.factors},
                           {"max_information_error", c.max_information_error},
                           {"max_gradient_error", c.max_gradient_error},
                           {"max_cost_error", c.max_cost_error},
                           {"worst_factor", c.worst_factor}};
      }
      out["gtsam"]["factor_linearization_at_gtsam_map"] = by_type;
    }
    out["joint_last_covariance"] = {
        {"layout", "per robot [dp_W, dv_W, dtheta_B, gyro drift, accel bias]"},
        {"matrix", to_json(cmp->joint_last)}};
  }
  out["timings_s"] = {{"load", load_s}, {"solve", summary.seconds}};
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}

}  // namespace cobsp::tools
