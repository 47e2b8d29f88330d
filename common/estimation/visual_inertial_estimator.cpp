#include "estimation/visual_inertial_estimator.hpp"

#include <cmath>

namespace cobsp::estimation {

using graph::Key;
using graph::NoiseModel;

Status EstimatorOptions::validate() const {
  if (Status s = imu.validate(); !s) return s.with_context("EstimatorOptions.imu");
  if (!(pixel_sigma > 0) || !(known_landmark_sigma > 0)) {
    return invalid_argument("EstimatorOptions: pixel and landmark sigmas must be > 0");
  }
  if (solve_every < 1) return invalid_argument("EstimatorOptions.solve_every must be >= 1");
  if (lag_keyframes < 0) return invalid_argument("EstimatorOptions.lag_keyframes must be >= 0");
  if (incremental && lag_keyframes > 0) {
    return invalid_argument(
        "EstimatorOptions: fixed-lag smoothing (lag_keyframes > 0) uses batch solves; set "
        "incremental = false");
  }
  if (Status s = incremental_options.validate(); !s) {
    return s.with_context("EstimatorOptions.incremental_options");
  }
  if (!(pose_prior_sigmas.array() > 0).all() || !(velocity_prior_sigma > 0) ||
      !(calibration_prior_sigmas.array() > 0).all()) {
    return invalid_argument("EstimatorOptions: prior sigmas must be > 0");
  }
  return solver.validate();
}

VisualInertialEstimator::VisualInertialEstimator(
    EstimatorOptions options, std::map<std::uint64_t, KnownOrInitialLandmark> landmarks)
    : options_(std::move(options)),
      landmarks_(std::move(landmarks)),
      smoother_(options_.incremental_options) {}

void VisualInertialEstimator::add_value(Key key, graph::Variable value) {
  if (options_.incremental) pending_values_.insert_or_assign(key, value);
  values_.insert_or_assign(key, std::move(value));
}

Status VisualInertialEstimator::flush(
    const std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>>& replaced) {
  if (!options_.incremental) return Status::ok();
  std::vector<graph::FactorPtr> factors(graph_.factors().begin() + flushed_factors_,
                                        graph_.factors().end());
  auto u = smoother_.update(factors, pending_values_, replaced);
  if (!u) return u.status();
  last_update_ = *u;
  flushed_factors_ = graph_.size();
  pending_values_ = graph::Values();
  return Status::ok();
}

Status VisualInertialEstimator::initialize(const NavState& x0,
                                           const std::vector<Observation>& observations) {
  if (Status s = options_.validate(); !s) return s;
  if (keyframe_ >= 0) return invalid_argument("estimator already initialised");
  keyframe_ = 0;
  graph_.emplace<graph::PosePriorFactor>(nav_key(0), x0.R_WB, x0.p_WB,
                                         NoiseModel::from_sigmas(options_.pose_prior_sigmas));
  graph_.emplace<graph::VelocityPriorFactor>(
      nav_key(0), x0.v_WB, NoiseModel::isotropic(3, options_.velocity_prior_sigma));
  graph_.emplace<graph::CalibrationPriorFactor>(
      calibration_key(0), ImuCalibration{},
      NoiseModel::from_sigmas(options_.calibration_prior_sigmas));
  add_value(nav_key(0), x0);
  add_value(calibration_key(0), ImuCalibration{});
  add_observations(observations);
  return flush();
}

Status VisualInertialEstimator::feed_imu(const Vector3& f, const Vector3& w, double dt) {
  if (keyframe_ < 0) return invalid_argument("feed_imu before initialize");
  if (!f.allFinite() || !w.allFinite() || !(std::isfinite(dt) && dt > 0)) {
    return invalid_argument("IMU sample is not finite or dt <= 0");
  }
  Eigen::Matrix<double, 7, 1> s;
  s << f, w, dt;
  pending_samples_.push_back(s);
  return Status::ok();
}

Result<imu::PreintegratedImu> VisualInertialEstimator::integrate(const Interval& interval) const {
  imu::PreintegratedImu pim(options_.imu, interval.bias_hat);
  for (const auto& s : interval.samples) {
    if (Status st = pim.integrate(s.head<3>(), s.segment<3>(3), s(6)); !st) return st;
  }
  return pim;
}

Status VisualInertialEstimator::add_keyframe(const std::vector<Observation>& observations) {
  if (keyframe_ < 0) return invalid_argument("add_keyframe before initialize");
  if (pending_samples_.empty()) {
    return invalid_argument("keyframe " + std::to_string(keyframe_ + 1) +
                            " has no IMU samples since the previous one");
  }
  const int i = keyframe_, j = keyframe_ + 1;
  Interval interval;
  interval.samples = std::move(pending_samples_);
  pending_samples_.clear();
  interval.bias_hat = current<ImuCalibration>(calibration_key(i));
  auto pim = integrate(interval);
  if (!pim) return pim.status();
  interval.factor = std::make_shared<const graph::CombinedImuFactor>(
      nav_key(i), nav_key(j), calibration_key(i), calibration_key(j), *pim);
  graph_.add(interval.factor);
  add_value(nav_key(j), pim->predict(current<NavState>(nav_key(i)), interval.bias_hat));
  intervals_.push_back(std::move(interval));
  add_value(calibration_key(j), current<ImuCalibration>(calibration_key(i)));
  keyframe_ = j;
  add_observations(observations);
  if (options_.incremental) return flush();
  if (keyframe_ % options_.solve_every == 0) (void)solve();
  if (options_.lag_keyframes > 0) marginalize_old_keyframes();
  return Status::ok();
}

void VisualInertialEstimator::marginalize_old_keyframes() {
  const int first_kept = keyframe_ - options_.lag_keyframes;
  if (first_kept <= oldest_) return;
  std::set<Key> remove;
  for (int k = oldest_; k < first_kept; ++k) {
    remove.insert(nav_key(k));
    remove.insert(calibration_key(k));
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
  if (!m) return;  // keep the full window rather than lose information
  graph_ = std::move(m->graph);
  values_ = std::move(m->values);
  for (const auto& [id, kept] : seen_by_kept) {
    if (!kept) {
      in_graph_.erase(id);
      retired_.insert(id);
    }
  }
  for (auto it = waiting_.begin(); it != waiting_.end();) {
    auto& seen = it->second;
    std::erase_if(seen, [&](const auto& o) { return o.first < first_kept; });
    it = seen.empty() ? waiting_.erase(it) : std::next(it);
  }
  intervals_.erase(intervals_.begin(), intervals_.begin() + (first_kept - oldest_));
  oldest_ = first_kept;
}

void VisualInertialEstimator::add_observations(const std::vector<Observation>& observations) {
  const NoiseModel pixel = NoiseModel::isotropic(2, options_.pixel_sigma);
  for (const Observation& o : observations) {
    auto lm = landmarks_.find(o.landmark_id);
    if (lm == landmarks_.end()) continue;  // not in the map: cannot be used
    if (retired_.count(o.landmark_id)) continue;
    const Key l = Key::landmark(o.landmark_id);
    const auto add = [&](int kf, const Eigen::Vector2d& uv) {
      graph_.emplace<graph::ProjectionFactor>(nav_key(kf), l, uv, options_.camera, pixel);
    };
    if (in_graph_.count(o.landmark_id)) {
      add(keyframe_, o.uv);
    } else if (lm->second.known) {
      add_value(l, graph::Point3{lm->second.p_W});
      graph_.emplace<graph::LandmarkPriorFactor>(
          l, lm->second.p_W, NoiseModel::isotropic(3, options_.known_landmark_sigma));
      add(keyframe_, o.uv);
      in_graph_.insert(o.landmark_id);
    } else {
      auto& seen = waiting_[o.landmark_id];
      seen.emplace_back(keyframe_, o.uv);
      if (seen.size() >= 2) {
        add_value(l, graph::Point3{lm->second.p_W});
        for (const auto& [kf, uv] : seen) add(kf, uv);
        waiting_.erase(o.landmark_id);
        in_graph_.insert(o.landmark_id);
      }
    }
  }
}

graph::SolveSummary VisualInertialEstimator::solve() {
  if (!options_.incremental) return graph::solve(graph_, values_, options_.solver);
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

int VisualInertialEstimator::refine() {
  int reintegrated = 0;
  std::vector<std::pair<graph::FactorPtr, graph::FactorPtr>> replaced;
  const Eigen::Matrix<double, 6, 1> scale = options_.calibration_prior_sigmas.cwiseInverse();
  for (std::size_t n = 0; n < intervals_.size(); ++n) {
    Interval& interval = intervals_[n];
    const int k = oldest_ + static_cast<int>(n);
    const ImuCalibration now = current<ImuCalibration>(calibration_key(k));
    const double moved = (now.vector() - interval.bias_hat.vector()).cwiseProduct(scale).norm();
    if (moved <= options_.reintegrate_threshold) continue;
    interval.bias_hat = now;
    auto pim = integrate(interval);
    if (!pim) continue;
    auto factor = std::make_shared<const graph::CombinedImuFactor>(
        nav_key(k), nav_key(k + 1), calibration_key(k), calibration_key(k + 1), *pim);
    if (!graph_.replace(interval.factor, factor)) continue;
    replaced.emplace_back(interval.factor, factor);
    interval.factor = factor;
    ++reintegrated;
  }
  if (options_.incremental && !replaced.empty()) (void)flush(replaced);
  if (reintegrated > 0) (void)solve();
  return reintegrated;
}

}  // namespace cobsp::estimation
