#include "estimation/team_estimator.hpp"

#include <algorithm>
#include <cmath>

#include "graph/marginalization.hpp"

namespace cobsp::estimation {

using graph::Key;
using graph::NoiseModel;

Status RobotOptions::validate() const {
  if (robot == 0 || robot > 0xFFFF) return invalid_argument("RobotOptions.robot must be 1..65535");
  if (Status s = imu.validate(); !s) return s.with_context("RobotOptions.imu");
  if (!(pixel_sigma > 0) || !(known_landmark_sigma > 0)) {
    return invalid_argument("RobotOptions: pixel and landmark sigmas must be > 0");
  }
  if (pixel_loss != graph::RobustLoss::kNone && !(pixel_loss_threshold > 0)) {
    return invalid_argument("RobotOptions.pixel_loss_threshold must be > 0");
  }
  if (!(outlier_gate_px >= 0)) return invalid_argument("RobotOptions.outlier_gate_px must be >= 0");
  if (!(reintegrate_threshold >= 0)) {
    return invalid_argument("RobotOptions.reintegrate_threshold must be >= 0");
  }
  if (!(pose_prior_sigmas.array() > 0).all() || !(velocity_prior_sigma > 0) ||
      !(calibration_prior_sigmas.array() > 0).all()) {
    return invalid_argument("RobotOptions: prior sigmas must be > 0");
  }
  return Status::ok();
}

Status SmootherOptions::validate() const {
  if (Status s = incremental_options.validate(); !s) {
    return s.with_context("SmootherOptions.incremental_options");
  }
  return solver.validate();
}

TeamEstimator::TeamEstimator(SmootherOptions options,
                             std::map<std::uint64_t, KnownOrInitialLandmark> landmarks)
    : options_(std::move(options)),
      landmarks_(std::move(landmarks)),
      smoother_(options_.incremental_options) {}

Result<TeamEstimator::Track*> TeamEstimator::track(std::uint32_t robot) {
  auto it = tracks_.find(robot);
  if (it == tracks_.end()) {
    return Status(StatusCode::kNotFound, "robot " + std::to_string(robot) + " is not in the team");
  }
  return &it->second;
}

graph::NoiseModel TeamEstimator::pixel_noise(const RobotOptions& o) {
  NoiseModel n = NoiseModel::isotropic(2, o.pixel_sigma);
  return o.pixel_loss == graph::RobustLoss::kNone
             ? n
             : n.with_robust_loss(o.pixel_loss, o.pixel_loss_threshold);
}

int TeamEstimator::keyframes(std::uint32_t robot) const {
  auto it = tracks_.find(robot);
  return it == tracks_.end() ? 0 : it->second.keyframe + 1;
}

void TeamEstimator::add_value(Key key, graph::Variable value) {
  if (options_.incremental) pending_values_.insert_or_assign(key, value);
  values_.insert_or_assign(key, std::move(value));
}

Status TeamEstimator::flush(
    const std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>>& replaced) {
  if (!options_.incremental) return Status::ok();
  std::vector<graph::FactorPtr> factors(
      graph_.factors().begin() + static_cast<std::ptrdiff_t>(flushed_factors_),
      graph_.factors().end());
  auto u = smoother_.update(factors, pending_values_, replaced);
  if (!u) return u.status();
  last_update_ = *u;
  flushed_factors_ = graph_.size();
  pending_values_ = graph::Values();
  return Status::ok();
}

Status TeamEstimator::add_robot(const RobotOptions& robot, const NavState& x0,
                                const std::vector<Observation>& observations) {
  if (Status s = options_.validate(); !s) return s;
  if (Status s = robot.validate(); !s) return s;
  if (tracks_.count(robot.robot)) {
    return invalid_argument("robot " + std::to_string(robot.robot) + " is already in the team");
  }
  Track& t = tracks_[robot.robot];
  t.options = robot;
  t.keyframe = 0;
  const Key x = Key::nav_state(robot.robot, 0), c = Key::calibration(robot.robot, 0);
  graph_.emplace<graph::PosePriorFactor>(x, x0.R_WB, x0.p_WB,
                                         NoiseModel::from_sigmas(robot.pose_prior_sigmas));
  graph_.emplace<graph::VelocityPriorFactor>(x, x0.v_WB,
                                             NoiseModel::isotropic(3, robot.velocity_prior_sigma));
  graph_.emplace<graph::CalibrationPriorFactor>(
      c, ImuCalibration{}, NoiseModel::from_sigmas(robot.calibration_prior_sigmas));
  add_value(x, x0);
  add_value(c, ImuCalibration{});
  add_observations(t, observations);
  return flush();
}

Status TeamEstimator::feed_imu(std::uint32_t robot, const Vector3& f, const Vector3& w, double dt) {
  auto t = track(robot);
  if (!t) return t.status().with_context("feed_imu");
  if (!f.allFinite() || !w.allFinite() || !(std::isfinite(dt) && dt > 0)) {
    return invalid_argument("IMU sample of robot " + std::to_string(robot) +
                            " is not finite or dt <= 0");
  }
  Eigen::Matrix<double, 7, 1> s;
  s << f, w, dt;
  (*t)->pending_samples.push_back(s);
  return Status::ok();
}

Result<imu::PreintegratedImu> TeamEstimator::integrate(const Track& track,
                                                       const Interval& interval) const {
  // The combined covariance alone: the estimator's factors are all
  // CombinedImuFactors (the 9x9 would cost a quarter more, unused).
  imu::PreintegratedImu pim(track.options.imu, interval.bias_hat,
                            imu::PreintegratedImu::Covariance::kCombined);
  for (const auto& s : interval.samples) {
    if (Status st = pim.integrate(s.head<3>(), s.segment<3>(3), s(6)); !st) return st;
  }
  return pim;
}

Result<imu::PreintegratedImu> TeamEstimator::preintegrate(std::uint32_t robot,
                                                          const RawImuSamples& samples) const {
  auto it = tracks_.find(robot);
  if (it == tracks_.end()) {
    return Status(StatusCode::kNotFound,
                  "preintegrate: robot " + std::to_string(robot) + " is not in the team");
  }
  const Track& t = it->second;
  if (samples.empty()) {
    return invalid_argument("keyframe " + std::to_string(t.keyframe + 1) + " of robot " +
                            std::to_string(robot) + " has no IMU samples since the previous one");
  }
  Interval interval;
  interval.samples = samples;
  interval.bias_hat = current<ImuCalibration>(Key::calibration(robot, t.keyframe));
  return integrate(t, interval);
}

Status TeamEstimator::add_keyframe(std::uint32_t robot,
                                   const std::vector<Observation>& observations) {
  auto tr = track(robot);
  if (!tr) return tr.status().with_context("add_keyframe");
  auto pim = preintegrate(robot, (*tr)->pending_samples);
  if (!pim) return pim.status();
  RawImuSamples samples = std::move((*tr)->pending_samples);
  (*tr)->pending_samples.clear();
  return add_keyframe(robot, *pim, observations, std::move(samples));
}

Status TeamEstimator::add_keyframe(std::uint32_t robot, const imu::PreintegratedImu& pim,
                                   const std::vector<Observation>& observations,
                                   RawImuSamples raw) {
  auto tr = track(robot);
  if (!tr) return tr.status().with_context("add_keyframe");
  Track& t = **tr;
  const int i = t.keyframe, j = t.keyframe + 1;
  const Key xi = Key::nav_state(robot, i), xj = Key::nav_state(robot, j);
  const Key ci = Key::calibration(robot, i), cj = Key::calibration(robot, j);
  auto factor = graph::CombinedImuFactor::create(xi, xj, ci, cj, pim);
  if (!factor) {
    return factor.status().with_context("keyframe " + std::to_string(j) + " of robot " +
                                        std::to_string(robot));
  }
  Interval interval;
  interval.samples = std::move(raw);
  interval.bias_hat = pim.bias_hat();
  interval.factor = std::move(*factor);
  graph_.add(interval.factor);
  add_value(xj, pim.predict(current<NavState>(xi), interval.bias_hat));
  t.intervals.push_back(std::move(interval));
  add_value(cj, current<ImuCalibration>(ci));
  t.keyframe = j;
  add_observations(t, observations);
  return flush_retiring();
}

Status TeamEstimator::add_relative_pose(std::uint32_t robot_a, std::uint32_t robot_b,
                                        const Vector3& p_AB, const geometry::Matrix3& R_AB,
                                        const Eigen::Matrix<double, 6, 1>& sigmas) {
  auto a = track(robot_a);
  auto b = track(robot_b);
  if (!a || !b) return (a ? b.status() : a.status()).with_context("add_relative_pose");
  if (!(sigmas.array() > 0).all() || !sigmas.allFinite()) {
    return invalid_argument("add_relative_pose: sigmas not finite and > 0");
  }
  return add_relative_pose(robot_a, (*a)->keyframe, robot_b, (*b)->keyframe, p_AB, R_AB,
                           NoiseModel::from_sigmas(sigmas));
}

Status TeamEstimator::add_relative_pose(std::uint32_t robot_a, int keyframe_a,
                                        std::uint32_t robot_b, int keyframe_b, const Vector3& p_AB,
                                        const geometry::Matrix3& R_AB,
                                        const graph::NoiseModel& noise) {
  auto a = track(robot_a);
  auto b = track(robot_b);
  if (!a || !b) return (a ? b.status() : a.status()).with_context("add_relative_pose");
  if (robot_a == robot_b) return invalid_argument("add_relative_pose: the same robot twice");
  if (!p_AB.allFinite() || !R_AB.allFinite() || noise.dim() != 6) {
    return invalid_argument("add_relative_pose: non-finite measurement or a noise model not 6-D");
  }
  const auto in_graph = [](const Track& t, int k) { return k >= t.oldest && k <= t.keyframe; };
  if (!in_graph(**a, keyframe_a) || !in_graph(**b, keyframe_b)) {
    return invalid_argument("add_relative_pose: keyframe " + std::to_string(keyframe_a) +
                            " of robot " + std::to_string(robot_a) + " or " +
                            std::to_string(keyframe_b) + " of robot " + std::to_string(robot_b) +
                            " is not in the graph");
  }
  graph_.emplace<graph::RelativePoseFactor>(Key::nav_state(robot_a, keyframe_a),
                                            Key::nav_state(robot_b, keyframe_b), p_AB, R_AB, noise);
  return flush_retiring();
}

std::optional<Vector3> TeamEstimator::triangulate(const Sighting& a, const Sighting& b) const {
  // Midpoint of the two viewing rays at the current state estimates: the
  // map's initial guess lives in the true frame, while the estimate may
  // have drifted by tens of metres, and one Gauss-Newton step from there can
  // throw the landmark behind its cameras.
  const auto ray = [&](const Sighting& s, Vector3& origin) {
    const auto& c = tracks_.at(s.robot).options.camera;
    const NavState x = current<NavState>(s.state);
    origin = x.p_WB + x.R_WB * c.p_BC;
    const Vector3 d_C((s.uv.x() - c.cx) / c.fx, (s.uv.y() - c.cy) / c.fy, 1.0);
    return Vector3(x.R_WB * c.R_BC * d_C.normalized());
  };
  Vector3 o1, o2;
  const Vector3 d1 = ray(a, o1), d2 = ray(b, o2);
  const double cos_angle = d1.dot(d2);
  if (cos_angle > std::cos(0.5 * 3.14159265358979 / 180))
    return std::nullopt;  // < 0.5 deg parallax
  // Minimise |o1 + t1 d1 - o2 - t2 d2|^2 over t1, t2.
  const Vector3 w = o1 - o2;
  const double denom = 1 - cos_angle * cos_angle;
  const double t1 = (cos_angle * d2.dot(w) - d1.dot(w)) / denom;
  const double t2 = (d2.dot(w) - cos_angle * d1.dot(w)) / denom;
  if (!(t1 > 0 && t2 > 0)) return std::nullopt;
  return Vector3(0.5 * (o1 + t1 * d1 + o2 + t2 * d2));
}

void TeamEstimator::add_observations(const Track& t, const std::vector<Observation>& observations) {
  const NoiseModel pixel = pixel_noise(t.options);
  const Key x = Key::nav_state(t.options.robot, t.keyframe);
  const double gate = t.options.outlier_gate_px;
  const NavState x_now = gate > 0 ? current<NavState>(x) : NavState{};
  for (const Observation& o : observations) {
    auto lm = landmarks_.find(o.landmark_id);
    if (lm == landmarks_.end()) continue;  // not in the map: cannot be used
    if (retired_.count(o.landmark_id)) continue;
    const Key l = Key::landmark(o.landmark_id);
    if (gate > 0) {
      const Vector3 p_W =
          in_graph_.count(o.landmark_id) ? current<graph::Point3>(l).p_W : lm->second.p_W;
      const auto& c = t.options.camera;
      const Vector3 p_C = c.point_in_camera(x_now.R_WB, x_now.p_WB, p_W);
      const Eigen::Vector2d predicted = c.pixel(p_C);
      if (!(p_C.z() > 0) || !((predicted - o.uv).norm() <= gate)) {
        ++rejected_observations_;
        continue;
      }
    }
    if (in_graph_.count(o.landmark_id)) {
      graph_.emplace<graph::ProjectionFactor>(x, l, o.uv, t.options.camera, pixel);
      if (!lm->second.known) projections_[o.landmark_id].push_back(graph_.factors().back());
    } else if (lm->second.known) {
      const double sigma =
          lm->second.prior_sigma > 0 ? lm->second.prior_sigma : t.options.known_landmark_sigma;
      add_value(l, graph::Point3{lm->second.p_W});
      graph_.emplace<graph::LandmarkPriorFactor>(l, lm->second.p_W,
                                                 NoiseModel::isotropic(3, sigma));
      graph_.emplace<graph::ProjectionFactor>(x, l, o.uv, t.options.camera, pixel);
      in_graph_.insert(o.landmark_id);
    } else {
      auto& seen = waiting_[o.landmark_id];
      seen.push_back({x, t.options.robot, o.uv});
      if (seen.size() >= 2) {
        add_value(l,
                  graph::Point3{triangulate(seen.front(), seen.back()).value_or(lm->second.p_W)});
        for (const Sighting& s : seen) {
          const RobotOptions& seen_by = tracks_.at(s.robot).options;
          graph_.emplace<graph::ProjectionFactor>(s.state, l, s.uv, seen_by.camera,
                                                  pixel_noise(seen_by));
          projections_[o.landmark_id].push_back(graph_.factors().back());
        }
        waiting_.erase(o.landmark_id);
        in_graph_.insert(o.landmark_id);
      }
    }
  }
}

std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>> TeamEstimator::retire_unconstrained(
    std::optional<graph::Key> singular) {
  std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>> replaced;
  for (auto it = projections_.begin(); it != projections_.end();) {
    const Key l = Key::landmark(it->first);
    const Vector3 p_W = current<graph::Point3>(l).p_W;
    int in_front = 0, behind = 0;
    for (const graph::FactorPtr& f : it->second) {
      const auto& x = current<NavState>(f->keys()[0]);
      const auto& camera = static_cast<const graph::ProjectionFactor&>(*f).camera();
      (camera.point_in_camera(x.R_WB, x.p_WB, p_W).z() > 0 ? in_front : behind) += 1;
    }
    // Behind some camera and no longer seen in front of two: broken. (A
    // landmark whose other observations were marginalised keeps their
    // information in the dense prior and is left alone.)
    if ((behind == 0 || in_front >= 2) && singular != l) {
      ++it;
      continue;
    }
    for (const graph::FactorPtr& f : it->second) {
      auto weak = std::make_shared<const graph::DetachedLandmarkFactor>(
          f->keys()[0], l, p_W, NoiseModel::isotropic(3, kRetiredLandmarkSigma));
      const auto& all = graph_.factors();
      const auto at = std::find(all.begin(), all.end(), f);
      if (at == all.end()) continue;
      const auto i = static_cast<std::size_t>(at - all.begin());
      graph_.replace(i, weak);
      // Factors not handed to the smoother yet go in as the weak prior.
      if (i < flushed_factors_) replaced.emplace_back(f, weak);
    }
    retired_.insert(it->first);
    ++retired_landmarks_;
    it = projections_.erase(it);
  }
  return replaced;
}

Status TeamEstimator::flush_retiring() {
  Status s = flush();
  if (s || !options_.incremental) return s;
  const long before = retired_landmarks_;
  const auto replaced = retire_unconstrained(smoother_.singular_variable());
  if (retired_landmarks_ == before) return s;
  return flush(replaced);
}

graph::SolveSummary TeamEstimator::solve() {
  if (!options_.incremental) {
    graph::SolveSummary summary = graph::solve(graph_, values_, options_.solver);
    if (!retire_unconstrained().empty()) summary = graph::solve(graph_, values_, options_.solver);
    return summary;
  }
  graph::SolveSummary summary;
  summary.initial_cost = graph_.cost(smoother_.estimate());
  const int steps_before = smoother_.batch_steps();
  auto c = smoother_.converge(options_.solver.max_iterations);
  summary.iterations = summary.linear_solves = smoother_.batch_steps() - steps_before;
  if (!c) {
    summary.message = c.status().message();
    return summary;
  }
  summary.final_cost = graph_.cost(smoother_.estimate());
  summary.seconds = c->seconds;
  summary.status = graph::SolveStatus::kConverged;
  summary.message = "Gauss-Newton step below tolerance";
  return summary;
}

Result<int> TeamEstimator::refine() {
  // Every interval that moved is re-integrated first; only when all of
  // them could be is anything replaced (smoother first, which keeps
  // nothing of an update it refuses), so an error changes nothing held.
  struct Reintegration {
    Interval* interval;
    ImuCalibration bias_hat;
    graph::FactorPtr factor;
  };
  std::vector<Reintegration> planned;
  for (auto& [robot, t] : tracks_) {
    const Eigen::Matrix<double, 6, 1> scale = t.options.calibration_prior_sigmas.cwiseInverse();
    for (std::size_t n = 0; n < t.intervals.size(); ++n) {
      Interval& interval = t.intervals[n];
      const int k = t.oldest + static_cast<int>(n);
      const ImuCalibration now = current<ImuCalibration>(Key::calibration(robot, k));
      const double moved = (now.vector() - interval.bias_hat.vector()).cwiseProduct(scale).norm();
      if (moved <= t.options.reintegrate_threshold) continue;
      const std::string where = "robot " + std::to_string(robot) + " keyframes " +
                                std::to_string(k) + "-" + std::to_string(k + 1);
      if (interval.samples.empty()) {
        return invalid_argument("refine: " + where +
                                " must be re-integrated, and its raw IMU samples were not given");
      }
      Interval again = interval;  // samples and the new calibration
      again.bias_hat = now;
      auto pim = integrate(t, again);
      if (!pim) return pim.status().with_context("re-integrating " + where);
      auto factor = graph::CombinedImuFactor::create(
          Key::nav_state(robot, k), Key::nav_state(robot, k + 1), Key::calibration(robot, k),
          Key::calibration(robot, k + 1), *pim);
      if (!factor) return factor.status().with_context("re-integrating " + where);
      planned.push_back({&interval, now, std::move(*factor)});
    }
  }
  if (planned.empty()) return 0;
  std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>> replaced;
  for (const Reintegration& r : planned) replaced.emplace_back(r.interval->factor, r.factor);
  if (options_.incremental) {
    if (Status s = flush(replaced); !s) return s.with_context("refine");
  }
  for (const Reintegration& r : planned) {
    COBSP_CHECK(graph_.replace(r.interval->factor, r.factor),
                "an interval's IMU factor is not in the graph");
    r.interval->factor = r.factor;
    r.interval->bias_hat = r.bias_hat;
  }
  const graph::SolveSummary solved = solve();
  if (!solved.ok()) return invalid_argument("refine: solve failed: " + solved.message);
  return static_cast<int>(planned.size());
}

Status TeamEstimator::solve_keyframe(int keyframe) {
  const graph::SolveSummary solved = solve();
  if (!solved.ok()) {
    return invalid_argument("keyframe " + std::to_string(keyframe) +
                            ": solve failed: " + solved.message);
  }
  if (auto refined = refine(); !refined) {
    return refined.status().with_context("keyframe " + std::to_string(keyframe));
  }
  return Status::ok();
}

graph::Variable TeamEstimator::estimate(Key key) const {
  if (options_.incremental && smoother_.linearization_point().contains(key)) {
    return smoother_.estimate(key);
  }
  COBSP_CHECK(values_.contains(key), key.str() + " is not a variable of the estimator");
  return values_.at(key);
}

Result<Eigen::MatrixXd> TeamEstimator::joint_marginal(const std::vector<Key>& keys,
                                                      int threads) const {
  if (threads < 1) return invalid_argument("joint_marginal: threads must be >= 1");
  if (options_.incremental) return smoother_.joint_marginal(keys, threads);
  auto m = graph::Marginals::compute(graph_, values_);
  if (!m) return m.status();
  for (Key k : keys) {
    if (!values_.contains(k)) return invalid_argument(k.str() + " is not a variable");
  }
  return m->joint(keys, threads);
}

Status TeamEstimator::marginalize_before(std::uint32_t robot, int first_kept) {
  if (options_.incremental || tracks_.size() != 1) {
    return invalid_argument("fixed-lag smoothing needs batch mode and a single robot");
  }
  auto tr = track(robot);
  if (!tr) return tr.status();
  Track& t = **tr;
  if (first_kept <= t.oldest) return Status::ok();
  std::set<Key> remove;
  for (int k = t.oldest; k < first_kept; ++k) {
    remove.insert(Key::nav_state(robot, k));
    remove.insert(Key::calibration(robot, k));
  }
  // Landmarks observed only by removed keyframes go with them.
  std::map<std::uint64_t, bool> seen_by_kept;
  for (const graph::FactorPtr& f : graph_.factors()) {
    if (f->keys().size() != 2 || f->keys()[1].kind() != graph::VariableKind::kLandmark ||
        f->keys()[0].kind() != graph::VariableKind::kNavState) {
      continue;
    }
    auto& kept = seen_by_kept[f->keys()[1].index()];
    kept = kept || !remove.count(f->keys()[0]);
  }
  for (const auto& [id, kept] : seen_by_kept) {
    if (!kept) remove.insert(Key::landmark(id));
  }
  auto m = graph::marginalize(graph_, values_, remove);
  if (!m) return m.status();  // keep the full window rather than lose information
  graph_ = std::move(m->graph);
  values_ = std::move(m->values);
  for (const auto& [id, kept] : seen_by_kept) {
    if (!kept) {
      in_graph_.erase(id);
      retired_.insert(id);
      projections_.erase(id);
    }
  }
  // The projections from marginalised states went into the dense prior.
  for (auto& [id, factors] : projections_) {
    std::erase_if(factors, [&](const graph::FactorPtr& f) {
      return f->keys()[0].robot() == robot && static_cast<int>(f->keys()[0].index()) < first_kept;
    });
  }
  for (auto it = waiting_.begin(); it != waiting_.end();) {
    auto& seen = it->second;
    std::erase_if(seen, [&](const Sighting& s) {
      return s.robot == robot && static_cast<int>(s.state.index()) < first_kept;
    });
    it = seen.empty() ? waiting_.erase(it) : std::next(it);
  }
  t.intervals.erase(t.intervals.begin(), t.intervals.begin() + (first_kept - t.oldest));
  t.oldest = first_kept;
  return Status::ok();
}

}  // namespace cobsp::estimation
