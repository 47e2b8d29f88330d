#include "planning/future_belief.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <set>
#include <unordered_map>

#include "graph/dense_inverse.hpp"
#include "graph/dense_kernels.hpp"
#include "graph/sqrt_elimination.hpp"

namespace cobsp::planning {

using graph::Key;
using graph::NoiseModel;

namespace {

// The planning landmarks a path's keyframe k is expected to observe: those
// in view, within the budget (the ones `tracked` from the keyframe before
// first); `tracked` becomes this keyframe's.
std::vector<std::pair<std::uint64_t, Eigen::Vector2d>> observations_at(
    const graph::PinholeCamera& cam, const NavState& x, const LandmarkIndex& index,
    const FutureBeliefOptions& options, std::set<std::uint64_t>& tracked,
    std::vector<LandmarkIndex::Entry>& scratch) {
  std::vector<std::pair<std::uint64_t, Eigen::Vector2d>> in_view;
  for (const auto& [id, lm_ptr] :
       index.near(cam, x, options.image_width, options.image_height, scratch)) {
    const Eigen::Vector3d p_C = cam.point_in_camera(x.R_WB, x.p_WB, lm_ptr->p_W);
    if (p_C.z() <= 0) continue;
    const Eigen::Vector2d uv = cam.pixel(p_C);
    if (uv.x() < 0 || uv.x() >= options.image_width || uv.y() < 0 ||
        uv.y() >= options.image_height) {
      continue;
    }
    in_view.emplace_back(id, uv);
  }
  const std::size_t budget = options.max_observations_per_keyframe > 0
                                 ? static_cast<std::size_t>(options.max_observations_per_keyframe)
                                 : in_view.size();
  if (in_view.size() > budget) {
    std::stable_partition(in_view.begin(), in_view.end(),
                          [&](const auto& v) { return tracked.count(v.first) != 0; });
    in_view.resize(budget);
  }
  tracked.clear();
  for (const auto& [id, uv] : in_view) tracked.insert(id);
  return in_view;
}

}  // namespace

bool observes_current(const PlanningLandmark& lm, Key l, const graph::Values& current) {
  return !(lm.prior_sigma > 0 && !current.contains(l));
}

LandmarkIndex::LandmarkIndex(const std::map<std::uint64_t, PlanningLandmark>& landmarks) {
  for (const auto& [id, lm] : landmarks) {
    all_.emplace_back(id, &lm);
    z_min_ = std::min(z_min_, lm.p_W.z());
    cells_[cell_key(cell_of(lm.p_W.x()), cell_of(lm.p_W.y()))].emplace_back(id, &lm);
  }
}

long LandmarkIndex::cell_of(double v) { return static_cast<long>(std::floor(v / kCell)); }

std::int64_t LandmarkIndex::cell_key(long i, long j) {
  return (static_cast<std::int64_t>(i) << 32) ^ (static_cast<std::int64_t>(j) & 0xffffffff);
}

const std::vector<LandmarkIndex::Entry>& LandmarkIndex::near(const graph::PinholeCamera& cam,
                                                             const NavState& x, int width,
                                                             int height,
                                                             std::vector<Entry>& scratch) const {
  const Eigen::Matrix3d R_WC = x.R_WB * cam.R_BC;
  const Eigen::Vector3d c = x.p_WB + x.R_WB * cam.p_BC;
  double x0 = c.x(), x1 = c.x(), y0 = c.y(), y1 = c.y();
  for (const double u : {0.0, static_cast<double>(width)}) {
    for (const double v : {0.0, static_cast<double>(height)}) {
      const Eigen::Vector3d d =
          R_WC * Eigen::Vector3d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1);
      if (!(d.z() < 0) || !(c.z() > z_min_)) return all_;
      const Eigen::Vector3d q = c + ((z_min_ - c.z()) / d.z()) * d;
      x0 = std::min(x0, q.x());
      x1 = std::max(x1, q.x());
      y0 = std::min(y0, q.y());
      y1 = std::max(y1, q.y());
    }
  }
  constexpr double kMargin = 1.0;  // m, for rounding at the footprint's edges
  const long cx0 = cell_of(x0 - kMargin), cx1 = cell_of(x1 + kMargin);
  const long cy0 = cell_of(y0 - kMargin), cy1 = cell_of(y1 + kMargin);
  scratch.clear();
  if (static_cast<double>(cx1 - cx0 + 1) * static_cast<double>(cy1 - cy0 + 1) >
      static_cast<double>(cells_.size())) {
    return all_;  // a footprint larger than the map: no gain
  }
  for (long i = cx0; i <= cx1; ++i) {
    for (long j = cy0; j <= cy1; ++j) {
      const auto it = cells_.find(cell_key(i, j));
      if (it != cells_.end()) scratch.insert(scratch.end(), it->second.begin(), it->second.end());
    }
  }
  std::sort(scratch.begin(), scratch.end(),
            [](const Entry& a, const Entry& b) { return a.first < b.first; });
  return scratch;
}

ExpectedObservations expected_observations(const CandidatePath& path,
                                           const graph::PinholeCamera& camera,
                                           const LandmarkIndex& index,
                                           const FutureBeliefOptions& options) {
  ExpectedObservations out(path.keyframes.size());
  std::set<std::uint64_t> tracked;
  std::vector<LandmarkIndex::Entry> scratch;
  for (std::size_t k = 1; k < path.keyframes.size(); ++k) {
    out[k] = observations_at(camera, path.keyframes[k].x, index, options, tracked, scratch);
  }
  return out;
}

Status FutureBeliefOptions::validate() const {
  if (image_width < 1 || image_height < 1) {
    return invalid_argument("FutureBeliefOptions: image_width and image_height must be >= 1");
  }
  if (!(relative_pose_distance >= 0 && std::isfinite(relative_pose_distance)) ||
      relative_pose_keyframes < 0 || max_observations_per_keyframe < 0) {
    return invalid_argument(
        "FutureBeliefOptions: relative_pose_distance (m), relative_pose_keyframes and "
        "max_observations_per_keyframe must be >= 0");
  }
  if (!(relative_pose_sigmas.array() > 0).all() || !relative_pose_sigmas.allFinite()) {
    return invalid_argument("FutureBeliefOptions.relative_pose_sigmas must be > 0");
  }
  for (const auto& [id, l] : landmarks) {
    if (!l.p_W.allFinite() || !(l.prior_sigma >= 0 && std::isfinite(l.prior_sigma))) {
      return invalid_argument("FutureBeliefOptions: landmark " + std::to_string(id) +
                              " has a non-finite position or a negative prior sigma");
    }
  }
  return Status::ok();
}

double CandidatePath::length() const {
  double len = 0;
  for (std::size_t k = 1; k < keyframes.size(); ++k) {
    len += (keyframes[k].x.p_WB - keyframes[k - 1].x.p_WB).norm();
  }
  return len;
}

Status CandidatePath::validate() const {
  const std::string what = "candidate path of robot " + std::to_string(robot);
  if (keyframes.size() < 2) return invalid_argument(what + " has fewer than 2 keyframes");
  for (std::size_t k = 0; k < keyframes.size(); ++k) {
    const NominalKeyframe& kf = keyframes[k];
    const std::string at =
        what + ", keyframe " + std::to_string(first_keyframe + static_cast<long>(k));
    if (!kf.x.R_WB.allFinite() || !kf.x.p_WB.allFinite() || !kf.x.v_WB.allFinite()) {
      return invalid_argument(at + ": the nominal state is not finite");
    }
    if (k == 0) continue;
    if (kf.imu.empty()) return invalid_argument(at + ": no IMU samples since the keyframe before");
    for (std::size_t n = 0; n < kf.imu.size(); ++n) {
      if (!kf.imu[n].allFinite() || !(kf.imu[n](6) > 0)) {
        return invalid_argument(at + ": IMU sample " + std::to_string(n) +
                                " is not finite or its dt is not > 0");
      }
    }
  }
  return Status::ok();
}

Result<FutureFactors> future_factors(
    const std::vector<const CandidatePath*>& paths,
    const std::map<std::uint32_t, estimation::RobotOptions>& robots, const graph::Values& current,
    const FutureBeliefOptions& options,
    const std::vector<const ExpectedObservations*>& observations) {
  if (!observations.empty() && observations.size() != paths.size()) {
    return invalid_argument("future factors: " + std::to_string(observations.size()) +
                            " expected observations for " + std::to_string(paths.size()) +
                            " paths");
  }
  FutureFactors out;
  std::set<Key> touched;
  std::set<std::uint64_t> new_known;
  std::optional<LandmarkIndex> index;  // only when some path's are not given
  for (std::size_t p = 0; p < paths.size(); ++p) {
    const CandidatePath* path = paths[p];
    if (Status s = path->validate(); !s) return s;
    const auto found = robots.find(path->robot);
    if (found == robots.end()) {
      return invalid_argument("future factors: no options for robot " +
                              std::to_string(path->robot));
    }
    const estimation::RobotOptions& o = found->second;
    const std::uint32_t r = path->robot;
    const int k0 = path->first_keyframe;
    const Key c0 = Key::calibration(r, static_cast<std::uint64_t>(k0));
    const auto calibration = current.get<geometry::ImuCalibration>(c0);
    touched.insert(Key::nav_state(r, static_cast<std::uint64_t>(k0)));
    touched.insert(c0);
    const NoiseModel pixel = NoiseModel::isotropic(2, o.pixel_sigma);
    ExpectedObservations computed;
    if (observations.empty()) {
      if (!index) index.emplace(options.landmarks);
      computed = expected_observations(*path, o.camera, *index, options);
    } else if (observations[p] == nullptr || observations[p]->size() != path->keyframes.size()) {
      return invalid_argument(
          "future factors: robot " + std::to_string(r) + "'s path has " +
          std::to_string(path->keyframes.size()) + " keyframes, its expected observations " +
          (observations[p] == nullptr ? std::string("none")
                                      : std::to_string(observations[p]->size())));
    }
    const ExpectedObservations& seen = observations.empty() ? computed : *observations[p];
    for (std::size_t k = 1; k < path->keyframes.size(); ++k) {
      const auto i = static_cast<std::uint64_t>(k0) + k - 1, j = i + 1;
      const Key xi = Key::nav_state(r, i), xj = Key::nav_state(r, j);
      const Key ci = Key::calibration(r, i), cj = Key::calibration(r, j);
      const auto where = [&] {
        return "candidate path of robot " + std::to_string(r) + ", keyframe " + std::to_string(j);
      };
      // By the dispatched kernels: a candidate's thousands of samples a
      // decision.
      const imu::PreintegratedImu pim =
          graph::preintegrated(graph::dense_kernels(), o.imu, calibration, path->keyframes[k].imu);
      auto imu_factor = graph::CombinedImuFactor::create(xi, xj, ci, cj, pim);
      if (!imu_factor) return imu_factor.status().with_context(where());
      out.factors.push_back(std::move(*imu_factor));
      const NavState& x = path->keyframes[k].x;
      out.nominal.insert_or_assign(xj, x);
      out.nominal.insert_or_assign(cj, calibration);
      for (const auto& [id, uv] : seen[k]) {
        const PlanningLandmark& lm = options.landmarks.at(id);
        const Key l = Key::landmark(id);
        if (observes_current(lm, l, current)) {
          touched.insert(l);
        } else if (new_known.insert(id).second) {
          out.nominal.insert_or_assign(l, graph::Point3{lm.p_W});
          out.factors.push_back(std::make_shared<const graph::LandmarkPriorFactor>(
              l, lm.p_W, NoiseModel::isotropic(3, lm.prior_sigma)));
        }
        out.factors.push_back(
            std::make_shared<const graph::ProjectionFactor>(xj, l, uv, o.camera, pixel));
      }
    }
  }
  const auto relative = future_relative_poses(paths, options);
  out.factors.insert(out.factors.end(), relative.begin(), relative.end());
  out.touched_current.assign(touched.begin(), touched.end());
  return out;
}

Result<std::vector<Eigen::Matrix<double, 9, 15>>> noiseless_state_jacobians(
    const CandidatePath& path, const NavState& x0, const geometry::ImuCalibration& calibration,
    const imu::ImuNoise& noise) {
  if (Status s = path.validate(); !s) return s;
  std::vector<Eigen::Matrix<double, 9, 15>> out(path.keyframes.size());
  out[0].setZero();
  out[0].leftCols<9>().setIdentity();
  Eigen::MatrixXd J_i, J_j, J_c;
  for (std::size_t k = 1; k < path.keyframes.size(); ++k) {
    // The mean and bias Jacobian alone: the same numbers the future
    // factor's pre-integration has, without its covariance.
    imu::PreintegratedImu pim(noise, calibration, imu::PreintegratedImu::Covariance::kNone);
    for (const auto& m : path.keyframes[k].imu) {
      if (Status integrated = pim.integrate(m.head<3>(), m.segment<3>(3), m(6)); !integrated) {
        return integrated.with_context("noiseless propagation of robot " +
                                       std::to_string(path.robot) + "'s path, keyframe " +
                                       std::to_string(path.first_keyframe + static_cast<int>(k)));
      }
    }
    const NavState& x_i = k == 1 ? x0 : path.keyframes[k - 1].x;
    (void)graph::imu_navigation_error(pim, x_i, path.keyframes[k].x, calibration, &J_i, &J_j, &J_c);
    // 0 = J_i dx_i + J_j dx_j + J_c dc: dx_j = -J_j^-1 (J_i dx_i + J_c dc).
    Eigen::Matrix<double, 9, 15> moved = Eigen::Matrix<double, 9, 9>(J_i) * out[k - 1];
    moved.rightCols<6>() += Eigen::Matrix<double, 9, 6>(J_c);
    out[k] = -Eigen::Matrix<double, 9, 9>(J_j).partialPivLu().solve(moved);
  }
  return out;
}

std::vector<Key> future_touched_current(const CandidatePath& path,
                                        const ExpectedObservations& observations,
                                        const graph::Values& current,
                                        const FutureBeliefOptions& options) {
  std::set<Key> touched = {
      Key::nav_state(path.robot, static_cast<std::uint64_t>(path.first_keyframe)),
      Key::calibration(path.robot, static_cast<std::uint64_t>(path.first_keyframe))};
  for (const auto& seen : observations) {
    for (const auto& [id, uv] : seen) {
      const Key l = Key::landmark(id);
      if (observes_current(options.landmarks.at(id), l, current)) touched.insert(l);
    }
  }
  return {touched.begin(), touched.end()};
}

std::vector<graph::FactorPtr> future_relative_poses(const std::vector<const CandidatePath*>& paths,
                                                    const FutureBeliefOptions& options) {
  std::vector<graph::FactorPtr> out;
  if (options.relative_pose_distance <= 0) return out;
  for (std::size_t a = 0; a < paths.size(); ++a) {
    for (std::size_t b = a + 1; b < paths.size(); ++b) {
      const CandidatePath& pa = *paths[a];
      const CandidatePath& pb = *paths[b];
      const auto horizon_b =
          static_cast<std::size_t>(std::max(0, options.relative_pose_keyframes)) + 1;
      const std::size_t horizon = std::min<std::size_t>(pa.keyframes.size(), horizon_b);
      for (std::size_t k = 1; k < horizon; ++k) {
        const long kb =
            static_cast<long>(pa.first_keyframe) + static_cast<long>(k) - pb.first_keyframe;
        if (kb < 1 || kb >= static_cast<long>(pb.keyframes.size()) ||
            kb >= static_cast<long>(horizon_b)) {
          continue;
        }
        const NavState& xa = pa.keyframes[k].x;
        const NavState& xb = pb.keyframes[static_cast<std::size_t>(kb)].x;
        if ((xa.p_WB - xb.p_WB).norm() > options.relative_pose_distance) continue;
        out.push_back(std::make_shared<const graph::RelativePoseFactor>(
            Key::nav_state(pa.robot, static_cast<std::uint64_t>(pa.first_keyframe) + k),
            Key::nav_state(pb.robot, static_cast<std::uint64_t>(pb.first_keyframe + kb)),
            xa.R_WB.transpose() * (xb.p_WB - xa.p_WB), xa.R_WB.transpose() * xb.R_WB,
            NoiseModel::from_sigmas(options.relative_pose_sigmas)));
      }
    }
  }
  return out;
}

Result<CondensedBelief> CondensedBelief::from_marginal(std::vector<Key> keys,
                                                       const Eigen::MatrixXd& covariance,
                                                       const graph::Values& values) {
  int dim = 0;
  CondensedBelief b;
  for (Key k : keys) {
    if (!values.contains(k)) return invalid_argument(k.str() + " has no value");
    dim += graph::dim_of(k.kind());
    b.values.insert_or_assign(k, values.at(k));
  }
  if (covariance.rows() != dim || covariance.cols() != dim) {
    return invalid_argument("condensed belief: covariance is " + std::to_string(covariance.rows()) +
                            "x" + std::to_string(covariance.cols()) + ", keys need " +
                            std::to_string(dim));
  }
  // Inverted as a correlation matrix (Jacobi scaling): the variables' units
  // span ten orders of magnitude (rad/s of drift to m of position). The
  // dispatched kernel: a late condensed belief is ~1200 dimensions.
  if (!(covariance.diagonal().array() > 0).all()) {
    return invalid_argument(
        "condensed belief: the marginal covariance has a non-positive variance");
  }
  b.information.resize(dim, dim);
  if (graph::dense_kernels().spd_inverse(dim, covariance.data(), dim, b.information.data()) == 0) {
    return invalid_argument("condensed belief: the marginal covariance is not positive definite");
  }
  b.keys = std::move(keys);
  return b;
}

Result<Eigen::MatrixXd> future_covariance(const CondensedBelief& prior, const FutureFactors& future,
                                          const std::vector<Key>& targets) {
  std::map<Key, int> offset;
  int dim = 0;
  for (Key k : prior.keys) {
    offset[k] = dim;
    dim += graph::dim_of(k.kind());
  }
  const int prior_dim = dim;
  graph::Values values = prior.values;
  for (const auto& [k, v] : future.nominal) {
    if (offset.count(k)) return invalid_argument(k.str() + " is both current and future");
    values.insert_or_assign(k, v);
  }
  for (const graph::Key k : graph::Ordering::of(future.nominal).keys()) {
    offset[k] = dim;
    dim += graph::dim_of(k.kind());
  }
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(dim, dim);
  L.topLeftCorner(prior_dim, prior_dim) = prior.information;
  std::vector<Eigen::MatrixXd> J;
  for (const graph::FactorPtr& f : future.factors) {
    for (Key k : f->keys()) {
      if (!offset.count(k)) {
        return invalid_argument("future factor uses " + k.str() +
                                ", which is neither in the condensed belief nor future");
      }
    }
    (void)f->evaluate_error(values, &J);
    for (auto& Jk : J) f->noise().whiten(Jk);
    for (std::size_t a = 0; a < J.size(); ++a) {
      for (std::size_t b = 0; b < J.size(); ++b) {
        const Key ka = f->keys()[a], kb = f->keys()[b];
        L.block(offset[ka], offset[kb], J[a].cols(), J[b].cols()).noalias() +=
            J[a].transpose() * J[b];
      }
    }
  }
  // Jacobi scaling, as above.
  const Eigen::VectorXd sc = L.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::LLT<Eigen::MatrixXd> llt(sc.asDiagonal() * L * sc.asDiagonal());
  if (llt.info() != Eigen::Success) {
    return invalid_argument("future information matrix is not positive definite");
  }
  std::vector<int> rows;
  for (Key k : targets) {
    const auto it = offset.find(k);
    if (it == offset.end())
      return invalid_argument(k.str() + " is not a variable of the future belief");
    for (int i = 0; i < graph::dim_of(k.kind()); ++i) rows.push_back(it->second + i);
  }
  // (S A S)^-1 = S^-1 A^-1 S^-1, so A^-1 = S (S A S)^-1 S.
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(dim, static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    E(rows[i], static_cast<Eigen::Index>(i)) = sc(rows[i]);
  const Eigen::MatrixXd X = llt.solve(E);
  Eigen::MatrixXd out(rows.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    out.row(static_cast<Eigen::Index>(i)) = sc(rows[i]) * X.row(rows[i]);
  }
  return Eigen::MatrixXd(0.5 * (out + out.transpose()));
}

Result<Eigen::MatrixXd> extended_precision_future_covariance(
    const std::vector<Key>& prior_keys, const Eigen::MatrixXd& prior_covariance,
    const graph::Values& values, const FutureFactors& future, const std::vector<Key>& targets) {
  using MatrixL = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  graph::Values at = values;
  std::set<Key> variables(prior_keys.begin(), prior_keys.end());
  for (const auto& [k, v] : future.nominal) at.insert_or_assign(k, v);
  for (const graph::FactorPtr& f : future.factors) {
    for (Key k : f->keys()) {
      if (!at.contains(k)) {
        return invalid_argument("extended-precision reference: a future factor uses " + k.str() +
                                ", which has no value");
      }
      variables.insert(k);
    }
  }
  for (Key k : targets) {
    if (!variables.count(k)) {
      return invalid_argument("extended-precision reference: target " + k.str() +
                              " is in no factor");
    }
  }
  // Elimination order: future states from the last keyframe back (each
  // meets its neighbours and the landmarks seen after it), then landmarks,
  // then current keys; the targets last.
  const std::set<Key> is_target(targets.begin(), targets.end());
  const auto is_landmark = [](Key k) { return k.kind() == graph::VariableKind::kLandmark; };
  std::vector<Key> order;
  for (Key k : variables) {
    if (!is_target.count(k) && !is_landmark(k) && future.nominal.contains(k)) order.push_back(k);
  }
  std::stable_sort(order.begin(), order.end(), [](Key a, Key b) { return a.index() > b.index(); });
  for (Key k : variables) {
    if (!is_target.count(k) && is_landmark(k)) order.push_back(k);
  }
  for (Key k : variables) {
    if (!is_target.count(k) && !is_landmark(k) && !future.nominal.contains(k)) order.push_back(k);
  }
  const auto eliminated = static_cast<int>(order.size());
  order.insert(order.end(), targets.begin(), targets.end());
  std::map<Key, int> var;
  std::vector<int> dims;
  for (Key k : order) {
    var[k] = static_cast<int>(dims.size());
    dims.push_back(graph::dim_of(k.kind()));
  }
  const auto vars_of = [&](const std::vector<Key>& keys) {
    std::vector<int> v;
    for (Key k : keys) v.push_back(var.at(k));
    return v;
  };
  graph::SqrtEliminator<long double> eliminator(dims);
  const int prior_dim = [&] {
    int d = 0;
    for (Key k : prior_keys) d += graph::dim_of(k.kind());
    return d;
  }();
  if (prior_covariance.rows() != prior_dim || prior_covariance.cols() != prior_dim) {
    return invalid_argument("extended-precision reference: the prior covariance is not " +
                            std::to_string(prior_dim) + "x" + std::to_string(prior_dim));
  }
  if (prior_dim > 0) {
    // Sigma = D S D, S = L L^T: Sigma^-1 = (L^-1 D^-1)^T (L^-1 D^-1).
    const MatrixL sigma = prior_covariance.cast<long double>();
    const char* not_pd =
        "extended-precision reference: the prior covariance is not positive definite";
    if (!(sigma.diagonal().array() > 0).all()) return invalid_argument(not_pd);
    const Eigen::Matrix<long double, Eigen::Dynamic, 1> d_inv =
        sigma.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::LLT<MatrixL> llt(d_inv.asDiagonal() * sigma * d_inv.asDiagonal());
    if (llt.info() != Eigen::Success) return invalid_argument(not_pd);
    const MatrixL root = llt.matrixL().solve(MatrixL(d_inv.asDiagonal()));
    if (Status s = eliminator.add(vars_of(prior_keys), root); !s) return s;
  }
  for (const graph::FactorPtr& f : future.factors) {
    if (Status s =
            eliminator.add(vars_of(f->keys()), graph::whitened_jacobian<long double>(*f, at));
        !s) {
      return s.with_context("extended-precision reference");
    }
  }
  for (int i = 0; i < eliminated; ++i) {
    if (Status s = eliminator.eliminate_next(order[static_cast<std::size_t>(i)].str()); !s) {
      return s.with_context("extended-precision reference");
    }
  }
  std::vector<int> target_vars(targets.size());
  std::iota(target_vars.begin(), target_vars.end(), eliminated);
  auto root = eliminator.root_on(target_vars);
  if (!root) return root.status().with_context("extended-precision reference");
  const auto cov = graph::covariance_from_root(*root);
  if (!cov) return cov.status().with_context("extended-precision reference");
  const Eigen::MatrixXd out = cov->cast<double>();
  return Eigen::MatrixXd(0.5 * (out + out.transpose()));
}

}  // namespace cobsp::planning
