#include "cobsp_sim/report.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "cobsp_sim/svg_plot.hpp"

namespace cobsp::sim {

namespace {

const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

const char* color(std::size_t i) { return kColors[i % 6]; }

std::vector<std::uint32_t> robot_ids(const Scenario& s) {
  std::vector<std::uint32_t> ids;
  for (const auto& r : s.robots) ids.push_back(r.id);
  return ids;
}

std::vector<const KeyframeStats*> stats_of(const MonteCarloResult& mc, std::uint32_t robot) {
  std::vector<const KeyframeStats*> out;
  for (const KeyframeStats& s : mc.stats) {
    if (s.robot == robot) out.push_back(&s);
  }
  return out;
}

Status write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) return Status(StatusCode::kUnavailable, "cannot write " + path);
  out << text;
  return out ? Status::ok() : Status(StatusCode::kUnavailable, "write failed: " + path);
}

}  // namespace

nlohmann::json summarize(const Scenario& scenario, const MonteCarloResult& mc) {
  nlohmann::json j;
  j["scenario"] = scenario.name;
  j["experiment"] = scenario.experiment;
  j["variant"] = scenario.variant;
  j["file"] = scenario.file;
  j["runs"] = mc.runs.size();
  j["seconds"] = mc.seconds;
  j["nees_band_95"] = {mc.nees_band_low, mc.nees_band_high};
  // Landmarks the estimator had to retire (thrown behind their cameras):
  // 0 unless something broke (TeamEstimator::retired_landmarks).
  long retired = 0;
  for (const RunResult& r : mc.runs) retired += r.retired_landmarks;
  j["retired_landmarks"] = retired;
  for (std::uint32_t id : robot_ids(scenario)) {
    const auto st = stats_of(mc, id);
    if (st.empty()) continue;
    const KeyframeStats& last = *st.back();
    double nees_p = 0, nees_b = 0;
    int inside_p = 0, inside_b = 0;
    for (const KeyframeStats* s : st) {
      nees_p += s->mean_nees_position;
      nees_b += s->mean_nees_bias;
      inside_p +=
          s->mean_nees_position >= mc.nees_band_low && s->mean_nees_position <= mc.nees_band_high;
      inside_b += s->mean_nees_bias >= mc.nees_band_low && s->mean_nees_bias <= mc.nees_band_high;
    }
    double length = 0, to_goal = 0, sigma_at_goal = 0, error_at_goal = 0;
    int reached = 0;
    for (const RunResult& r : mc.runs) {
      for (const RobotPath& p : r.paths) {
        if (p.robot != id) continue;
        length += p.length;
        if (p.goal_keyframe < 0) continue;
        ++reached;
        to_goal += p.length_to_goal;
        for (const KeyframeRecord& rec : r.records) {
          if (rec.robot == id && rec.keyframe == p.goal_keyframe) {
            sigma_at_goal += std::sqrt(rec.P_position.trace() / 3);
            error_at_goal += (rec.p_est - rec.p_true).squaredNorm() / 3;
          }
        }
      }
    }
    const double n = static_cast<double>(st.size());
    nlohmann::json r;
    r["robot"] = id;
    r["keyframes"] = st.size();
    r["final"] = {{"t_s", last.t},
                  {"position_sigma_m", last.mean_position_sigma},
                  {"position_rms_error_m", last.rms_position_error},
                  {"accel_bias_sigma_m_s2", last.mean_bias_sigma},
                  {"accel_bias_rms_error_m_s2", last.rms_bias_error},
                  {"gyro_drift_sigma_rad_s", last.mean_drift_sigma},
                  {"gyro_drift_rms_error_rad_s", last.rms_drift_error},
                  {"cross_position_m2", last.mean_cross_position}};
    r["mean_nees_position"] = nees_p / n;
    r["mean_nees_accel_bias"] = nees_b / n;
    r["keyframes_nees_position_in_band"] = inside_p / n;
    r["keyframes_nees_accel_bias_in_band"] = inside_b / n;
    r["path_length_m"] = length / static_cast<double>(mc.runs.size());
    if (reached > 0) {
      r["goal"] = {{"runs_reached", reached},
                   {"length_to_goal_m", to_goal / reached},
                   {"position_sigma_at_goal_m", sigma_at_goal / reached},
                   {"position_rms_error_at_goal_m", std::sqrt(error_at_goal / reached)}};
    }
    j["robots"].push_back(r);
  }
  return j;
}

Status write_outputs(const Scenario& scenario, const World& world, const MonteCarloResult& mc,
                     const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir + "/runs", ec);
  if (ec) return Status(StatusCode::kUnavailable, "cannot create " + dir + ": " + ec.message());
  if (Status s = write_text(dir + "/summary.json", summarize(scenario, mc).dump(2) + "\n"); !s) {
    return s;
  }
  // Per run: every robot and keyframe.
  for (std::size_t i = 0; i < mc.runs.size(); ++i) {
    std::string csv =
        "robot,keyframe,t_s,p_true_x,p_true_y,p_true_z,p_est_x,p_est_y,p_est_z,"
        "position_sigma_m,nees_position,rotation_error_rad,bias_true_x,bias_true_y,bias_true_z,"
        "bias_est_x,bias_est_y,bias_est_z,accel_bias_sigma_m_s2,nees_accel_bias,"
        "drift_true_x,drift_true_y,drift_true_z,drift_est_x,drift_est_y,drift_est_z,"
        "gyro_drift_sigma_rad_s,nees_gyro_drift,cross_position_m2,observations,"
        "known_observations\n";
    char line[1024];
    for (const KeyframeRecord& r : mc.runs[i].records) {
      std::snprintf(line, sizeof line,
                    "%u,%d,%.3f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,"
                    "%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%d\n",
                    r.robot, r.keyframe, r.t, r.p_true.x(), r.p_true.y(), r.p_true.z(), r.p_est.x(),
                    r.p_est.y(), r.p_est.z(), std::sqrt(r.P_position.trace() / 3), r.nees_position,
                    r.rotation_error, r.bias_true.x(), r.bias_true.y(), r.bias_true.z(),
                    r.bias_est.x(), r.bias_est.y(), r.bias_est.z(), std::sqrt(r.P_bias.trace() / 3),
                    r.nees_bias, r.drift_true.x(), r.drift_true.y(), r.drift_true.z(),
                    r.drift_est.x(), r.drift_est.y(), r.drift_est.z(),
                    std::sqrt(r.P_drift.trace() / 3), r.nees_drift, r.cross_position,
                    r.observations, r.known_observations);
      csv += line;
    }
    char name[64];
    std::snprintf(name, sizeof name, "/runs/run_%03zu.csv", i);
    if (Status s = write_text(dir + name, csv); !s) return s;
  }
  // Across runs.
  {
    std::string csv =
        "robot,keyframe,t_s,rms_position_error_m,mean_position_sigma_m,mean_nees_position,"
        "rms_accel_bias_error_m_s2,mean_accel_bias_sigma_m_s2,mean_nees_accel_bias,"
        "rms_gyro_drift_error_rad_s,mean_gyro_drift_sigma_rad_s,mean_nees_gyro_drift,"
        "mean_cross_position_m2\n";
    char line[512];
    for (const KeyframeStats& s : mc.stats) {
      std::snprintf(
          line, sizeof line, "%u,%d,%.3f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n",
          s.robot, s.keyframe, s.t, s.rms_position_error, s.mean_position_sigma,
          s.mean_nees_position, s.rms_bias_error, s.mean_bias_sigma, s.mean_nees_bias,
          s.rms_drift_error, s.mean_drift_sigma, s.mean_nees_drift, s.mean_cross_position);
      csv += line;
    }
    if (Status s = write_text(dir + "/stats.csv", csv); !s) return s;
  }
  const std::string title =
      scenario.name + (scenario.variant.empty() ? "" : " / " + scenario.variant);
  // The map.
  {
    SvgPlot map(title + ": world, paths, 3-sigma ellipses (x10)", 900, 620);
    const Rect& a = world.spec.area;
    map.x_axis(a.x_min, a.x_max, "x (east), m");
    map.y_axis(a.y_min, a.y_max, "y (north), m");
    map.equal_aspect();
    for (const Region& r : world.spec.regions) {
      const char* fill = r.kind == RegionKind::kKnown  ? "#2ca02c"
                         : r.kind == RegionKind::kDark ? "#555555"
                         : r.kind == RegionKind::kGoal ? "#e6b800"
                                                       : "#d62728";
      std::string legend = std::string(to_string(r.kind)) + " region '" + r.name + "'";
      if (r.kind == RegionKind::kKnown) {
        char b[64];
        std::snprintf(b, sizeof b, " (prior %g m)", r.prior_sigma);
        legend += b;
      }
      map.rect(r.area.x_min, r.area.y_min, r.area.x_max, r.area.y_max, fill, 0.18, legend);
    }
    std::vector<Eigen::Vector2d> unknown, known;
    for (const Landmark& l : world.landmarks) {
      (l.known_region >= 0 ? known : unknown).push_back(l.p_W.head<2>());
    }
    map.dots(unknown, "#9a9a9a", 1.2, "landmarks");
    map.dots(known, "#1a7f1a", 1.6, "known landmarks");
    const RunResult& run = mc.runs.front();
    for (std::size_t i = 0; i < run.paths.size(); ++i) {
      const RobotPath& p = run.paths[i];
      std::vector<Eigen::Vector2d> truth, est;
      for (const auto& x : p.truth) truth.push_back(x.head<2>());
      for (const auto& x : p.estimate) est.push_back(x.head<2>());
      map.line(truth, color(i), 2.0, false, "robot " + std::to_string(p.robot) + " truth");
      map.line(est, color(i), 1.2, true, "robot " + std::to_string(p.robot) + " estimate (run 0)");
    }
    const int every = std::max(1, scenario.keyframes() / 12);
    for (const KeyframeRecord& r : run.records) {
      if (r.keyframe % every != 0) continue;
      std::size_t i = 0;
      while (i < scenario.robots.size() && scenario.robots[i].id != r.robot) ++i;
      map.ellipse(r.p_est.head<2>(), r.P_position.topLeftCorner<2, 2>(), 3.0, 10.0, color(i));
    }
    if (Status s = map.save(dir + "/map.svg"); !s) return s;
  }
  // Sigma and error over time.
  const auto time_plot = [&](const std::string& name, const std::string& what,
                             const std::string& unit, auto sigma_of, auto error_of) -> Status {
    double lo = 1e300, hi = 0, t_max = 0;
    for (const KeyframeStats& s : mc.stats) {
      for (double v : {sigma_of(s), error_of(s)}) {
        if (v > 0) lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
      t_max = std::max(t_max, s.t);
    }
    SvgPlot p(title + ": " + what + " (" + std::to_string(mc.runs.size()) + " runs)");
    p.x_axis(0, t_max, "time, s");
    p.y_axis(lo / 2, hi * 2, what + ", " + unit, true);
    std::size_t i = 0;
    for (std::uint32_t id : robot_ids(scenario)) {
      std::vector<Eigen::Vector2d> sig, err;
      for (const KeyframeStats* s : stats_of(mc, id)) {
        sig.emplace_back(s->t, sigma_of(*s));
        err.emplace_back(s->t, error_of(*s));
      }
      p.line(sig, color(i), 2.0, false, "robot " + std::to_string(id) + " mean sigma");
      p.line(err, color(i), 1.2, true, "robot " + std::to_string(id) + " RMS error");
      ++i;
    }
    return p.save(dir + "/" + name);
  };
  if (Status s = time_plot(
          "position_sigma.svg", "position sigma (per axis)", "m",
          [](const KeyframeStats& s) { return s.mean_position_sigma; },
          [](const KeyframeStats& s) { return s.rms_position_error; });
      !s) {
    return s;
  }
  if (Status s = time_plot(
          "accel_bias_sigma.svg", "accelerometer bias sigma (per axis)", "m/s^2",
          [](const KeyframeStats& s) { return s.mean_bias_sigma; },
          [](const KeyframeStats& s) { return s.rms_bias_error; });
      !s) {
    return s;
  }
  if (Status s = time_plot(
          "gyro_drift_sigma.svg", "gyro drift sigma (per axis)", "rad/s",
          [](const KeyframeStats& s) { return s.mean_drift_sigma; },
          [](const KeyframeStats& s) { return s.rms_drift_error; });
      !s) {
    return s;
  }
  // NEES with its band.
  {
    double hi = mc.nees_band_high * 1.5, t_max = 0;
    for (const KeyframeStats& s : mc.stats) {
      hi = std::max({hi, s.mean_nees_position, s.mean_nees_bias});
      t_max = std::max(t_max, s.t);
    }
    SvgPlot p(title + ": average NEES over " + std::to_string(mc.runs.size()) + " runs");
    p.x_axis(0, t_max, "time, s");
    p.y_axis(0, std::min(hi * 1.1, 30.0), "average NEES (chi-square, 3 dof)");
    p.horizontal_band(mc.nees_band_low, mc.nees_band_high, "#2ca02c", 0.15, "95% band");
    std::size_t i = 0;
    for (std::uint32_t id : robot_ids(scenario)) {
      std::vector<Eigen::Vector2d> np, nb;
      for (const KeyframeStats* s : stats_of(mc, id)) {
        np.emplace_back(s->t, s->mean_nees_position);
        nb.emplace_back(s->t, s->mean_nees_bias);
      }
      p.line(np, color(i), 2.0, false, "robot " + std::to_string(id) + " position");
      p.line(nb, color(i), 1.2, true, "robot " + std::to_string(id) + " accel bias");
      ++i;
    }
    if (Status s = p.save(dir + "/nees.svg"); !s) return s;
  }
  return Status::ok();
}

Status write_variant_comparison(const Scenario& scenario,
                                const std::vector<VariantResult>& variants,
                                const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status(StatusCode::kUnavailable, "cannot create " + dir + ": " + ec.message());
  const auto plot = [&](std::uint32_t robot, const std::string& file, const std::string& what,
                        const std::string& unit, auto value) -> Status {
    double lo = 1e300, hi = 0, t_max = 0;
    for (const VariantResult& v : variants) {
      for (const KeyframeStats* s : stats_of(*v.result, robot)) {
        const double x = value(*s);
        if (x > 0) lo = std::min(lo, x);
        hi = std::max(hi, x);
        t_max = std::max(t_max, s->t);
      }
    }
    if (hi <= 0) return Status::ok();
    SvgPlot p(scenario.name + ": robot " + std::to_string(robot) + " " + what);
    p.x_axis(0, t_max, "time, s");
    p.y_axis(lo / 2, hi * 2, what + ", " + unit, true);
    for (std::size_t i = 0; i < variants.size(); ++i) {
      std::vector<Eigen::Vector2d> pts;
      for (const KeyframeStats* s : stats_of(*variants[i].result, robot)) {
        pts.emplace_back(s->t, value(*s));
      }
      p.line(pts, color(i), 2.0, false, variants[i].name);
    }
    return p.save(dir + "/" + file);
  };
  for (std::uint32_t id : robot_ids(scenario)) {
    const std::string r = "_r" + std::to_string(id) + ".svg";
    if (Status s = plot(id, "compare_position_sigma" + r, "position sigma (mean, per axis)", "m",
                        [](const KeyframeStats& s) { return s.mean_position_sigma; });
        !s) {
      return s;
    }
    if (Status s =
            plot(id, "compare_accel_bias_sigma" + r, "accelerometer bias sigma (mean, per axis)",
                 "m/s^2", [](const KeyframeStats& s) { return s.mean_bias_sigma; });
        !s) {
      return s;
    }
  }
  return Status::ok();
}

nlohmann::json plan_record_json(const PlanRecord& p) {
  nlohmann::json j = {{"keyframe", p.keyframe},
                      {"t_s", p.t},
                      {"trigger", p.trigger},
                      {"robots", p.robots},
                      {"families", p.families},
                      {"status", planning::to_string(p.status)},
                      {"message", p.message},
                      {"cost", p.cost},
                      {"refined_cost", p.refined_cost},
                      {"evaluated", p.evaluated},
                      {"certified", p.certified},
                      {"pruned", p.pruned},
                      {"margin", p.margin},
                      {"ties", p.ties},
                      {"bounds", p.bounds},
                      {"summarised", p.summarised},
                      {"dropped_routes", p.dropped_routes},
                      {"seconds", p.seconds},
                      {"setup_seconds", p.setup_seconds},
                      {"search_seconds", p.search_seconds}};
  std::vector<std::size_t> candidates;  // per planned robot
  for (const auto& families : p.candidate_families) candidates.push_back(families.size());
  j["candidates"] = candidates;
  nlohmann::json predicted = nlohmann::json::array();
  for (const auto& o : p.predicted) {
    predicted.push_back({{"path_length_m", o.path_length},
                         {"goal_distance_m", o.goal_distance},
                         {"position_sigma_m", std::sqrt(o.position_trace / 3)},
                         {"accel_bias_sigma_mg", std::sqrt(o.accel_bias_trace / 3) / kMilliG}});
  }
  j["predicted"] = predicted;
  nlohmann::json alternatives = nlohmann::json::array();
  for (const planning::EvaluatedCombination& c : p.alternatives) {
    nlohmann::json a = {{"cost", c.cost}, {"condition", c.condition}};
    for (std::size_t r = 0; r < c.choice.size(); ++r) {
      const planning::CandidateOutcome& o = c.outcomes[r];
      a["candidates"].push_back(
          {{"index", c.choice[r]},
           {"family", p.candidate_families.at(r).at(c.choice[r])},
           {"path_length_m", o.path_length},
           {"goal_distance_m", o.goal_distance},
           {"position_sigma_m", std::sqrt(o.position_trace / 3)},
           {"accel_bias_sigma_mg", std::sqrt(o.accel_bias_trace / 3) / kMilliG}});
    }
    alternatives.push_back(a);
  }
  j["alternatives"] = alternatives;
  if (!p.naive_check_error.empty()) {
    j["naive_check"] = {{"verdict", "error"}, {"error", p.naive_check_error}};
  } else if (p.naive_check) {
    j["naive_check"] = {{"verdict", planning::to_string(p.naive_check->verdict)},
                        {"naive_choice", p.naive_check->other_choice},
                        {"reference_gap", p.naive_check->reference_gap},
                        {"naive_error", p.naive_check->other_error},
                        {"naive_seconds", p.naive_seconds}};
  }
  return j;
}

}  // namespace cobsp::sim
