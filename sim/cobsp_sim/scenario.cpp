#include "cobsp_sim/scenario.hpp"

#include <cmath>
#include <fstream>
#include <numbers>
#include <set>

namespace cobsp::sim {

namespace {

using nlohmann::json;

struct FieldError {
  std::string field, why;
};

// Reads one JSON object strictly: every field read is marked, and done()
// refuses the ones never read (a typo is an error, not a default).
class Reader {
 public:
  Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) throw FieldError{path_, "must be an object"};
  }
  std::string field(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  const json* find(const std::string& key) {
    seen_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  const json& need(const std::string& key) {
    const json* v = find(key);
    if (v == nullptr) throw FieldError{field(key), "is required"};
    return *v;
  }
  double number(const std::string& key, std::optional<double> fallback = std::nullopt) {
    const json* v = find(key);
    if (v == nullptr) {
      if (!fallback) throw FieldError{field(key), "is required"};
      return *fallback;
    }
    if (!v->is_number()) throw FieldError{field(key), "must be a number"};
    const double d = v->get<double>();
    if (!std::isfinite(d)) throw FieldError{field(key), "must be finite"};
    return d;
  }
  std::int64_t integer(const std::string& key,
                       std::optional<std::int64_t> fallback = std::nullopt) {
    const json* v = find(key);
    if (v == nullptr) {
      if (!fallback) throw FieldError{field(key), "is required"};
      return *fallback;
    }
    if (!v->is_number_integer()) throw FieldError{field(key), "must be an integer"};
    return v->get<std::int64_t>();
  }
  std::string string(const std::string& key, std::optional<std::string> fallback = std::nullopt) {
    const json* v = find(key);
    if (v == nullptr) {
      if (!fallback) throw FieldError{field(key), "is required"};
      return *fallback;
    }
    if (!v->is_string()) throw FieldError{field(key), "must be a string"};
    return v->get<std::string>();
  }
  bool boolean(const std::string& key, bool fallback) {
    const json* v = find(key);
    if (v == nullptr) return fallback;
    if (!v->is_boolean()) throw FieldError{field(key), "must be true or false"};
    return v->get<bool>();
  }
  Eigen::VectorXd parse_vector(const std::string& key, int n, const json& v) const {
    if (!v.is_array() || static_cast<int>(v.size()) != n) {
      throw FieldError{field(key), "must be an array of " + std::to_string(n) + " numbers"};
    }
    Eigen::VectorXd out(n);
    for (int i = 0; i < n; ++i) {
      if (!v[static_cast<std::size_t>(i)].is_number()) {
        throw FieldError{field(key), "must be an array of " + std::to_string(n) + " numbers"};
      }
      out(i) = v[static_cast<std::size_t>(i)].get<double>();
      if (!std::isfinite(out(i))) throw FieldError{field(key), "must hold finite numbers"};
    }
    return out;
  }
  Eigen::VectorXd vector(const std::string& key, int n,
                         std::optional<Eigen::VectorXd> fallback = std::nullopt) {
    const json* v = find(key);
    if (v == nullptr) {
      if (!fallback) throw FieldError{field(key), "is required"};
      return *fallback;
    }
    return parse_vector(key, n, *v);
  }
  Rect rect(const std::string& key) {
    const Eigen::VectorXd r = vector(key, 4);
    Rect out{r(0), r(1), r(2), r(3)};
    if (!out.valid())
      throw FieldError{field(key), "must be [x_min, y_min, x_max, y_max] with max > min"};
    return out;
  }
  void done() const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (!seen_.count(it.key())) throw FieldError{field(it.key()), "is unknown"};
    }
  }

 private:
  const json& j_;
  std::string path_;
  std::set<std::string> seen_;
};

constexpr double kDeg = std::numbers::pi / 180.0;

void check(const Status& s, const std::string& field) {
  if (!s) throw FieldError{field, s.message()};
}

WorldSpec read_world(const json& j) {
  Reader r(j, "world");
  WorldSpec w;
  w.area = r.rect("area_m");
  w.landmark_density = r.number("landmark_density_per_m2", w.landmark_density);
  w.landmark_init_sigma = r.number("landmark_init_sigma_m", w.landmark_init_sigma);
  if (const json* regions = r.find("regions")) {
    if (!regions->is_array()) throw FieldError{"world.regions", "must be an array"};
    for (std::size_t i = 0; i < regions->size(); ++i) {
      Reader rr((*regions)[i], "world.regions[" + std::to_string(i) + "]");
      Region g;
      g.name = rr.string("name");
      const std::string kind = rr.string("kind");
      if (kind == "known") {
        g.kind = RegionKind::kKnown;
      } else if (kind == "dark") {
        g.kind = RegionKind::kDark;
      } else if (kind == "goal") {
        g.kind = RegionKind::kGoal;
      } else if (kind == "obstacle") {
        g.kind = RegionKind::kObstacle;
      } else {
        throw FieldError{rr.field("kind"),
                         "must be one of known, dark, goal, obstacle (is '" + kind + "')"};
      }
      g.area = rr.rect("area_m");
      g.prior_sigma =
          rr.number("prior_sigma_m", g.kind == RegionKind::kKnown ? std::optional<double>()
                                                                  : std::optional<double>(0.0));
      rr.done();
      w.regions.push_back(g);
    }
  }
  r.done();
  check(w.validate(), "world");
  return w;
}

ImuSpec read_imu(const json* j, const ImuSpec& defaults, const std::string& path) {
  ImuSpec s = defaults;
  if (j == nullptr) return s;
  Reader r(*j, path);
  s.rate_hz = r.number("rate_hz", s.rate_hz);
  s.accel_bias_sigma = r.number("accel_bias_sigma_mg", s.accel_bias_sigma / kMilliG) * kMilliG;
  s.gyro_drift_sigma =
      r.number("gyro_drift_sigma_deg_hr", s.gyro_drift_sigma / kDegPerHour) * kDegPerHour;
  s.accel_noise_density = r.number("accel_noise_density_m_s2_sqrt_hz", s.accel_noise_density);
  s.gyro_noise_density = r.number("gyro_noise_density_rad_s_sqrt_hz", s.gyro_noise_density);
  s.accel_bias_random_walk =
      r.number("accel_bias_random_walk_m_s2_sqrt_s", s.accel_bias_random_walk);
  s.gyro_drift_random_walk =
      r.number("gyro_drift_random_walk_rad_s_sqrt_s", s.gyro_drift_random_walk);
  r.done();
  check(s.validate(), path);
  return s;
}

CameraSpec read_camera(const json* j, const CameraSpec& defaults, const std::string& path) {
  CameraSpec s = defaults;
  if (j == nullptr) return s;
  Reader r(*j, path);
  auto& c = s.intrinsics_extrinsics;
  c.fx = r.number("fx_px", c.fx);
  c.fy = r.number("fy_px", c.fy);
  c.cx = r.number("cx_px", c.cx);
  c.cy = r.number("cy_px", c.cy);
  s.width = static_cast<int>(r.integer("width_px", s.width));
  s.height = static_cast<int>(r.integer("height_px", s.height));
  c.p_BC = r.vector("p_BC_m", 3, Eigen::VectorXd(Eigen::Vector3d::Zero()));
  s.keyframe_rate_hz = r.number("keyframe_rate_hz", s.keyframe_rate_hz);
  s.pixel_sigma = r.number("pixel_sigma_px", s.pixel_sigma);
  s.outlier_fraction = r.number("outlier_fraction", s.outlier_fraction);
  r.done();
  check(s.validate(), path);
  return s;
}

MutualObservationSpec read_mutual(const json* j) {
  MutualObservationSpec s;
  if (j == nullptr) return s;
  Reader r(*j, "mutual_observation");
  s.max_distance = r.number("max_distance_m", s.max_distance);
  s.sigmas = r.vector("sigmas_rad_m", 6, Eigen::VectorXd(s.sigmas));
  r.done();
  check(s.validate(), "mutual_observation");
  return s;
}

RobotScenario read_robot(const json& j, std::size_t i, const ImuSpec& imu,
                         const CameraSpec& camera) {
  const std::string path = "robots[" + std::to_string(i) + "]";
  Reader r(j, path);
  RobotScenario robot;
  robot.imu = read_imu(r.find("imu"), imu, path + ".imu");
  robot.camera = read_camera(r.find("camera"), camera, path + ".camera");
  if (robot.imu.rate_hz != imu.rate_hz) {
    throw FieldError{path + ".imu.rate_hz", "must be the team's (keyframes are in lockstep)"};
  }
  if (robot.camera.keyframe_rate_hz != camera.keyframe_rate_hz) {
    throw FieldError{path + ".camera.keyframe_rate_hz",
                     "must be the team's (keyframes are in lockstep)"};
  }
  const std::int64_t id = r.integer("id");
  if (id < 1 || id > 0xFFFF) throw FieldError{r.field("id"), "must be in 1..65535"};
  robot.id = static_cast<std::uint32_t>(id);
  const std::string role = r.string("role", "strategic");
  if (role == "strategic") {
    robot.role = RobotRole::kStrategic;
  } else if (role == "expendable") {
    robot.role = RobotRole::kExpendable;
  } else {
    throw FieldError{r.field("role"), "must be strategic or expendable (is '" + role + "')"};
  }
  robot.goal = r.string("goal", "");
  motion::MotionSpec& m = robot.motion;
  m.start_xy = r.vector("start_m", 2);
  m.start_heading = r.number("heading_deg", 0.0) * kDeg;
  m.speed = r.number("speed_m_s", m.speed);
  m.altitude = r.number("altitude_m", m.altitude);
  m.max_turn_rate = r.number("max_turn_rate_deg_s", m.max_turn_rate / kDeg) * kDeg;
  m.heading_gain = r.number("heading_gain_per_s", m.heading_gain);
  m.waypoint_radius = r.number("waypoint_radius_m", m.waypoint_radius);
  if (const json* w = r.find("waypoints_m")) {
    if (!w->is_array()) throw FieldError{r.field("waypoints_m"), "must be an array of [x, y]"};
    for (std::size_t k = 0; k < w->size(); ++k) {
      m.waypoints.push_back(r.parse_vector("waypoints_m[" + std::to_string(k) + "]", 2, (*w)[k]));
    }
  }
  robot.pose_prior_sigmas =
      r.vector("pose_prior_sigmas_rad_m", 6, Eigen::VectorXd(robot.pose_prior_sigmas));
  robot.velocity_prior_sigma = r.number("velocity_prior_sigma_m_s", robot.velocity_prior_sigma);
  r.done();
  check(m.validate(), path);
  if (!(robot.pose_prior_sigmas.array() > 0).all() || !(robot.velocity_prior_sigma > 0)) {
    throw FieldError{path, "prior sigmas must be > 0"};
  }
  return robot;
}

PlanningScenario read_planning(const json& j) {
  Reader r(j, "planning");
  PlanningScenario p;
  const std::string units = r.string("units", "unitless");
  if (units == "thesis") {
    p.objective = p.objective.thesis_units();
  } else if (units != "unitless") {
    throw FieldError{"planning.units", "must be unitless or thesis (is '" + units + "')"};
  }
  planning::ObjectiveOptions& o = p.objective;
  const std::string alpha = r.string("alpha_from", "current");
  if (alpha == "current") {
    o.alpha_from = planning::AlphaFrom::kCurrentBelief;
  } else if (alpha == "candidate") {
    o.alpha_from = planning::AlphaFrom::kCandidate;
  } else {
    throw FieldError{"planning.alpha_from", "must be current or candidate (is '" + alpha + "')"};
  }
  // Bounds as the square roots of the traces they bound, as the thesis
  // quotes beta_x = 150^2 m^2 and beta_c = 2 mg.
  const double beta_x = r.number("beta_x_m", std::sqrt(o.beta_x));
  const double beta_c = r.number("beta_c_mg", std::sqrt(o.beta_c) / kMilliG);
  if (!(beta_x > 0)) throw FieldError{"planning.beta_x_m", "must be > 0"};
  if (!(beta_c > 0)) throw FieldError{"planning.beta_c_mg", "must be > 0"};
  o.beta_x = beta_x * beta_x;
  o.beta_c = std::pow(beta_c * kMilliG, 2);
  o.distance_scale = r.number("distance_scale_m", o.distance_scale);
  o.position_scale = r.number("position_scale_m2", o.position_scale);
  o.calibration_scale =
      r.number("calibration_scale_mg2", o.calibration_scale / (kMilliG * kMilliG)) * kMilliG *
      kMilliG;
  o.control_weight = r.number("control_weight_per_rad", o.control_weight);
  if (const json* w = r.find("bsp_mr_fixed_weights")) {
    Reader wr(*w, "planning.bsp_mr_fixed_weights");
    o.bsp_mr_fixed_weights = true;
    o.bsp_mr_path_weight = wr.number("path", o.bsp_mr_path_weight);
    o.bsp_mr_position_weight = wr.number("position", o.bsp_mr_position_weight);
    wr.done();
  }
  if (r.find("replan_period_s")) {
    p.replan_period = r.number("replan_period_s");
    if (!(*p.replan_period > 0)) throw FieldError{"planning.replan_period_s", "must be > 0"};
  }
  if (r.find("duration_s")) {
    p.duration = r.number("duration_s");
    if (!(*p.duration > 0 && *p.duration <= 36000)) {
      throw FieldError{"planning.duration_s", "must be in (0, 36000]"};
    }
  }
  if (r.find("expendable_stop_sigma_m")) {
    p.expendable_stop_sigma = r.number("expendable_stop_sigma_m");
    if (!(*p.expendable_stop_sigma >= 0)) {
      throw FieldError{"planning.expendable_stop_sigma_m", "must be >= 0 (0: never stop)"};
    }
  }
  r.done();
  check(o.validate(), "planning");
  return p;
}

Scenario read_scenario(const json& j) {
  Reader r(j, "");
  Scenario s;
  s.name = r.string("name");
  s.experiment = r.string("experiment", "");
  s.description = r.string("description", "");
  const std::int64_t seed = r.integer("seed", 1);
  if (seed < 0) throw FieldError{"seed", "must be >= 0"};
  s.seed = static_cast<std::uint64_t>(seed);
  s.duration = r.number("duration_s");
  if (!(s.duration > 0 && s.duration <= 36000))
    throw FieldError{"duration_s", "must be in (0, 36000]"};
  s.world = read_world(r.need("world"));
  s.imu = read_imu(r.find("imu"), ImuSpec{}, "imu");
  CameraSpec camera;
  camera.intrinsics_extrinsics.R_BC = CameraSpec::downward();
  s.camera = read_camera(r.find("camera"), camera, "camera");
  s.mutual = read_mutual(r.find("mutual_observation"));
  if (const json* e = r.find("estimator")) {
    Reader er(*e, "estimator");
    s.estimator.incremental = er.boolean("incremental", s.estimator.incremental);
    const std::string loss = er.string("pixel_loss", "none");
    if (loss == "none") {
      s.estimator.pixel_loss = graph::RobustLoss::kNone;
    } else if (loss == "huber") {
      s.estimator.pixel_loss = graph::RobustLoss::kHuber;
    } else if (loss == "cauchy") {
      s.estimator.pixel_loss = graph::RobustLoss::kCauchy;
    } else {
      throw FieldError{"estimator.pixel_loss", "must be none, huber or cauchy (is '" + loss + "')"};
    }
    s.estimator.pixel_loss_threshold =
        er.number("pixel_loss_threshold", s.estimator.pixel_loss_threshold);
    if (!(s.estimator.pixel_loss_threshold > 0)) {
      throw FieldError{"estimator.pixel_loss_threshold", "must be > 0"};
    }
    s.estimator.outlier_gate_px = er.number("outlier_gate_px", s.estimator.outlier_gate_px);
    if (!(s.estimator.outlier_gate_px >= 0)) {
      throw FieldError{"estimator.outlier_gate_px", "must be >= 0"};
    }
    auto& io = s.estimator.incremental_options;
    io.relinearize_every = static_cast<int>(er.integer("relinearize_every", io.relinearize_every));
    io.reserve_dims = static_cast<int>(er.integer("reserve_dims", io.reserve_dims));
    er.done();
    check(io.validate(), "estimator");
  }
  if (const json* p = r.find("planning")) s.planning = read_planning(*p);
  const json& robots = r.need("robots");
  if (!robots.is_array() || robots.empty()) throw FieldError{"robots", "must be a non-empty array"};
  for (std::size_t i = 0; i < robots.size(); ++i) {
    s.robots.push_back(read_robot(robots[i], i, s.imu, s.camera));
    for (std::size_t k = 0; k < i; ++k) {
      if (s.robots[k].id == s.robots[i].id) {
        throw FieldError{"robots[" + std::to_string(i) + "].id", "is used twice"};
      }
    }
    const std::string& goal = s.robots[i].goal;
    if (!goal.empty()) {
      const Region* g = s.world.region(goal);
      if (g == nullptr || g->kind != RegionKind::kGoal) {
        throw FieldError{"robots[" + std::to_string(i) + "].goal",
                         "must name a goal region of world.regions (is '" + goal + "')"};
      }
    }
  }
  if (const json* mc = r.find("monte_carlo")) {
    Reader mr(*mc, "monte_carlo");
    s.monte_carlo_runs = static_cast<int>(mr.integer("runs", 1));
    s.ci_runs = static_cast<int>(mr.integer("ci_runs", s.monte_carlo_runs));
    mr.done();
    if (s.monte_carlo_runs < 1 || s.ci_runs < 1 || s.ci_runs > s.monte_carlo_runs) {
      throw FieldError{"monte_carlo", "needs 1 <= ci_runs <= runs"};
    }
  }
  if (const json* variants = r.find("variants")) {
    if (!variants->is_array()) throw FieldError{"variants", "must be an array"};
    for (std::size_t i = 0; i < variants->size(); ++i) {
      Reader vr((*variants)[i], "variants[" + std::to_string(i) + "]");
      s.variants.push_back(vr.string("name"));
      const json& patch = vr.need("patch");
      if (!patch.is_object()) throw FieldError{vr.field("patch"), "must be an object"};
      vr.done();
    }
  }
  r.done();
  const double per_keyframe = s.imu.rate_hz / s.camera.keyframe_rate_hz;
  if (std::abs(per_keyframe - std::round(per_keyframe)) > 1e-9) {
    throw FieldError{"camera.keyframe_rate_hz", "must divide imu.rate_hz"};
  }
  return s;
}

}  // namespace

const RobotScenario* Scenario::robot(std::uint32_t id) const {
  for (const RobotScenario& r : robots) {
    if (r.id == id) return &r;
  }
  return nullptr;
}

int Scenario::imu_per_keyframe() const {
  return static_cast<int>(std::lround(imu.rate_hz / camera.keyframe_rate_hz));
}

int Scenario::keyframes() const {
  return static_cast<int>(std::floor(duration * camera.keyframe_rate_hz + 1e-9)) + 1;
}

Result<Scenario> parse_scenario(const json& j, const std::string& file) {
  try {
    Scenario s = read_scenario(j);
    s.file = file;
    s.source = j;
    return s;
  } catch (const FieldError& e) {
    return invalid_argument(file + ": field '" + e.field + "' " + e.why);
  }
}

Result<Scenario> load_scenario(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status(StatusCode::kNotFound, "cannot read scenario file " + path);
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    return invalid_argument(path + ": not valid JSON: " + e.what());
  }
  return parse_scenario(j, path);
}

Result<Scenario> with_variant(const Scenario& base, const std::string& variant) {
  if (!base.source.contains("variants")) {
    return Status(StatusCode::kNotFound,
                  base.file + ": has no variants (asked for '" + variant + "')");
  }
  for (const json& v : base.source.at("variants")) {
    if (v.at("name") != variant) continue;
    json patched = base.source;
    patched.erase("variants");
    patched.merge_patch(v.at("patch"));
    auto s = parse_scenario(patched, base.file + " (variant " + variant + ")");
    if (!s) return s;
    s->variants = base.variants;
    s->source = base.source;
    s->variant = variant;
    s->file = base.file;  // where it was read from (errors above named the variant)
    return s;
  }
  return Status(StatusCode::kNotFound, base.file + ": no variant named '" + variant + "'");
}

}  // namespace cobsp::sim
