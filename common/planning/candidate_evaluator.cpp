#include "planning/candidate_evaluator.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <functional>
#include <numeric>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_map>

#include "core/parallel.hpp"
#include "graph/batch_solver.hpp"
#include "graph/dense_inverse.hpp"
#include "graph/dense_kernels.hpp"
#include "graph/householder.hpp"
#include "graph/index_runs.hpp"
#include "graph/sqrt_elimination.hpp"

namespace cobsp::planning {

using graph::Key;

std::vector<Key> final_keys(const std::vector<const CandidatePath*>& paths) {
  std::vector<Key> keys;
  for (const CandidatePath* p : paths) {
    const auto last = static_cast<std::uint64_t>(p->first_keyframe) + p->keyframes.size() - 1;
    keys.push_back(Key::nav_state(p->robot, last));
    keys.push_back(Key::calibration(p->robot, last));
  }
  return keys;
}

namespace {
// The current graph with the paths' future factors, and the values with
// their nominal states: what both whole-graph references factor.
struct GraphWithFuture {
  graph::FactorGraph graph;
  graph::Values values;
};
Result<GraphWithFuture> with_future(const graph::FactorGraph& graph, const graph::Values& current,
                                    const std::vector<const CandidatePath*>& paths,
                                    const std::map<std::uint32_t, estimation::RobotOptions>& robots,
                                    const FutureBeliefOptions& options) {
  if (Status s = options.validate(); !s) return s;
  auto future = future_factors(paths, robots, current, options);
  if (!future) return future.status();
  GraphWithFuture out{graph, current};
  for (const auto& f : future->factors) out.graph.add(f);
  for (const auto& [k, v] : future->nominal) out.values.insert_or_assign(k, v);
  return out;
}
}  // namespace

Result<Eigen::MatrixXd> naive_final_covariance(
    const graph::FactorGraph& graph, const graph::Values& current,
    const std::vector<const CandidatePath*>& paths,
    const std::map<std::uint32_t, estimation::RobotOptions>& robots,
    const FutureBeliefOptions& options) {
  auto full = with_future(graph, current, paths, robots, options);
  if (!full) return full.status();
  auto marginals = graph::Marginals::compute(full->graph, full->values);
  if (!marginals) return marginals.status().with_context("naive evaluation");
  return marginals->joint(final_keys(paths));
}

Result<Eigen::MatrixXd> reference_final_covariance(
    const CandidateEvaluator::JointMarginal& joint_marginal, const graph::Values& current,
    const std::vector<const CandidatePath*>& paths,
    const std::map<std::uint32_t, estimation::RobotOptions>& robots,
    const FutureBeliefOptions& options) {
  if (Status s = options.validate(); !s) return s;
  auto future = future_factors(paths, robots, current, options);
  if (!future) return future.status().with_context("reference");
  auto joint = joint_marginal(future->touched_current);
  if (!joint) return joint.status().with_context("reference: current joint marginal");
  return extended_precision_future_covariance(future->touched_current, *joint, current, *future,
                                              final_keys(paths));
}

namespace {

// A combined IMU factor's whitened Jacobian at `values` in fixed size,
// columns in key order [x_i, x_j, c_i, c_j]: whitened_jacobian's, without
// its Values-keyed heap blocks (a summary or bound whitens ~150 a path).
Eigen::Matrix<double, 15, 30> whitened_imu_jacobian(const graph::CombinedImuFactor& f,
                                                    const graph::Values& values) {
  const std::vector<Key>& keys = f.keys();
  auto lin = f.linearize(values.get<NavState>(keys[0]), values.get<NavState>(keys[1]),
                         values.get<geometry::ImuCalibration>(keys[2]),
                         values.get<geometry::ImuCalibration>(keys[3]));
  f.noise().whiten(lin.J);
  return lin.J;
}

// A projection's whitened Jacobian at `values` in fixed size, columns in
// key order [x (9), l (3)]: whitened_jacobian's (the same linearisation and
// whitening), without its heap blocks (a summary whitens ~5 a keyframe).
Eigen::Matrix<double, 2, 12> whitened_projection_jacobian(const graph::ProjectionFactor& f,
                                                          const graph::Values& values) {
  const std::vector<Key>& keys = f.keys();
  const auto lin =
      f.linearize(values.get<NavState>(keys[0]), values.get<graph::Point3>(keys[1]).p_W);
  Eigen::Matrix<double, 2, 12> J;
  J << lin.J_x, lin.J_l;
  f.noise().whiten(J);
  return J;
}

// Where each variable of a dense system starts, and its dimension.
struct Layout {
  std::unordered_map<Key, std::pair<int, int>, graph::KeyHash> at;  // offset, dimension
  int size = 0;
  void place(Key k, int dim) {
    if (at.emplace(k, std::make_pair(size, dim)).second) size += dim;
  }
  std::vector<int> indices(const std::vector<Key>& keys) const {
    std::vector<int> idx;
    for (Key k : keys) {
      const auto [o, d] = at.at(k);
      for (int i = 0; i < d; ++i) idx.push_back(o + i);
    }
    return idx;
  }
};

// The nominal states of the future keys `relative` (relative poses between
// `paths`) touch: what they are linearised at.
graph::Values nominal_poses(const std::vector<const CandidatePath*>& paths,
                            const std::vector<graph::FactorPtr>& relative) {
  graph::Values nominal;
  for (const auto& f : relative) {
    for (Key k : f->keys()) {
      const auto path = std::find_if(paths.begin(), paths.end(),
                                     [&](const CandidatePath* p) { return p->robot == k.robot(); });
      COBSP_CHECK(path != paths.end(), "a relative pose joins two of the paths");
      const long step = static_cast<long>(k.index()) - (*path)->first_keyframe;
      COBSP_CHECK(step >= 1 && step < static_cast<long>((*path)->keyframes.size()),
                  "a relative pose's key " + k.str() + " is a future keyframe of its path");
      nominal.insert_or_assign(k, (*path)->keyframes[static_cast<std::size_t>(step)].x);
    }
  }
  return nominal;
}

// An information matrix (and a gain, when given) on z = T x, T the identity
// but for the 6-dimensional blocks at `offsets` with their map M (y = M da):
// information T^T I T and gain G T, by blocks (nullptr: identity).
void map_predictions(const std::vector<Eigen::Index>& offsets,
                     const std::vector<const Eigen::Matrix<double, 6, 6>*>& maps,
                     Eigen::MatrixXd& information, Eigen::MatrixXd* gain) {
  for (std::size_t i = 0; i < maps.size(); ++i) {
    if (maps[i] == nullptr) continue;
    const Eigen::Index o = offsets[i];
    information.middleCols<6>(o) = (information.middleCols<6>(o) * *maps[i]).eval();
    if (gain != nullptr) gain->middleCols<6>(o) = (gain->middleCols<6>(o) * *maps[i]).eval();
  }
  for (std::size_t i = 0; i < maps.size(); ++i) {
    if (maps[i] == nullptr) continue;
    const Eigen::Index o = offsets[i];
    information.middleRows<6>(o) = (maps[i]->transpose() * information.middleRows<6>(o)).eval();
  }
}

// A relative pose r = A da + B db as a prediction of its second pose from
// its first: r = B (db - y), y = M da with M = -B^-1 A ([dp_W, dtheta_B]
// both), where B (`second_jacobian`, from the second pose alone) is what
// the factor's Jacobian on it is at the nominal point (checked).
struct Prediction {
  Key first;
  Eigen::Matrix<double, 6, 6> M;
};
Prediction as_prediction(const graph::Factor& relative, const graph::Values& nominal,
                         const Eigen::Matrix<double, 6, 6>& second_jacobian) {
  const Eigen::MatrixXd J = graph::whitened_jacobian<double>(relative, nominal);
  const std::vector<int> pose_a = {0, 1, 2, 6, 7, 8}, pose_b = {9, 10, 11, 15, 16, 17};
  COBSP_CHECK(J.middleCols<3>(3).isZero(0.0) && J.middleCols<3>(12).isZero(0.0),
              "relative poses do not touch velocity");
  const Eigen::Matrix<double, 6, 6> B = J(Eigen::all, pose_b);
  COBSP_CHECK((B - second_jacobian).norm() <= 1e-9 * second_jacobian.norm(),
              "a relative pose's Jacobian on its second pose depends on that pose alone");
  return {relative.keys()[0], -(second_jacobian.partialPivLu().solve(J(Eigen::all, pose_a)))};
}

// The information J^T J of relative poses between `paths` added to H at
// `layout`, where a state kept for relative poses has its pose only (6:
// tangent components [dp, dtheta]) and a final state (a candidate no longer
// than the relative-pose horizon) is whole.
void add_relative_poses(const std::vector<graph::FactorPtr>& relative,
                        const std::vector<const CandidatePath*>& paths, const Layout& layout,
                        Eigen::MatrixXd& H) {
  if (relative.empty()) return;
  const graph::Values nominal = nominal_poses(paths, relative);
  std::vector<Eigen::MatrixXd> J;
  const std::vector<int> pose = {0, 1, 2, 6, 7, 8};
  for (const auto& f : relative) {
    (void)f->evaluate_error(nominal, &J);
    std::vector<int> at;
    for (std::size_t a = 0; a < J.size(); ++a) {
      f->noise().whiten(J[a]);
      const Key k = f->keys()[a];
      const auto it = layout.at.find(k);
      COBSP_CHECK(it != layout.at.end() && (it->second.second == 6 || it->second.second == 9),
                  "relative-pose keyframe " + k.str() +
                      " kept on the boundary with its pose, or a final state");
      COBSP_CHECK(J[a].middleCols<3>(3).isZero(0.0), "relative poses do not touch velocity");
      if (it->second.second == 6) J[a] = Eigen::MatrixXd(J[a](Eigen::all, pose));
      at.push_back(it->second.first);
    }
    for (std::size_t a = 0; a < J.size(); ++a) {
      for (std::size_t b = 0; b < J.size(); ++b) {
        H.block(at[a], at[b], J[a].cols(), J[b].cols()).noalias() += J[a].transpose() * J[b];
      }
    }
  }
}

// An information on `keys` (of `dims`; then rows and columns beyond them
// that are no key's: a conditional's predictions) with the known landmarks
// `known` among them eliminated, their priors added first; with a gain G
// (rows on the same columns) and its noise Q, the conditional's too. All
// one Schur complement (the dispatched kernel), of l in
//   [[I_ll, .], [I_zl, I_zz], [G_l, G_z, -Q]]:
// information I_zz - I_zl I_ll^-1 I_lz, gain G_z - G_l I_ll^-1 I_lz,
// noise Q + G_l I_ll^-1 G_l^T (l given z: -I_ll^-1 I_lz z + noise of
// covariance I_ll^-1). The information form is safe here: the eliminated
// block is dominated by the stiff prior, so what is subtracted is small
// (unlike along an IMU chain; see summarise).
struct WithoutKnown {
  std::vector<Key> keys;
  std::vector<int> dims;
  Eigen::MatrixXd information;
  Eigen::MatrixXd gain;  // when one was given
  Eigen::Matrix<double, 15, 15> noise = Eigen::Matrix<double, 15, 15>::Zero();
};
Result<WithoutKnown> eliminate_known(const std::vector<Key>& keys, const std::vector<int>& dims,
                                     const Eigen::MatrixXd& information,
                                     const std::vector<Key>& known,
                                     const FutureBeliefOptions& options,
                                     const Eigen::MatrixXd* gain = nullptr,
                                     const Eigen::Matrix<double, 15, 15>* noise = nullptr) {
  std::vector<int> order, kept;  // the rows of l, then of z
  std::vector<double> prior;     // each eliminated row's prior information
  WithoutKnown out;
  int o = 0;
  const std::set<Key> is_known(known.begin(), known.end());
  for (std::size_t a = 0; a < keys.size(); ++a) {
    if (is_known.count(keys[a])) {
      const double sigma = options.landmarks.at(keys[a].index()).prior_sigma;
      for (int i = 0; i < dims[a]; ++i) {
        order.push_back(o + i);
        prior.push_back(1.0 / (sigma * sigma));
      }
    } else {
      for (int i = 0; i < dims[a]; ++i) kept.push_back(o + i);
      out.keys.push_back(keys[a]);
      out.dims.push_back(dims[a]);
    }
    o += dims[a];
  }
  for (int i = o; i < information.rows(); ++i) kept.push_back(i);
  const auto nl = static_cast<Eigen::Index>(order.size());
  COBSP_CHECK(nl == static_cast<Eigen::Index>(3 * known.size()),
              "eliminated known landmarks are in the information");
  order.insert(order.end(), kept.begin(), kept.end());
  const auto nz = static_cast<Eigen::Index>(order.size());
  const Eigen::Index ng = gain != nullptr ? gain->rows() : 0;
  const Eigen::Index n = nz + ng;
  // In a workspace of this thread's (hundreds per decision, as the
  // combinations' systems).
  thread_local Eigen::MatrixXd workspace;
  if (workspace.rows() < n) workspace.resize(n, n);
  auto M = workspace.topLeftCorner(n, n);
  const graph::IndexRuns at(order);
  graph::gather(information, at, at, M.topLeftCorner(nz, nz));
  for (Eigen::Index i = 0; i < nl; ++i) M(i, i) += prior[static_cast<std::size_t>(i)];
  if (gain != nullptr) {
    COBSP_CHECK(noise != nullptr && ng == 15, "a gain comes with its noise");
    graph::gather(*gain, graph::IndexRuns::stretch(0, ng), at, M.bottomLeftCorner(ng, nz));
    M.bottomRightCorner(ng, ng) = -*noise;
  }
  if (graph::dense_kernels().schur_complement(static_cast<int>(n), static_cast<int>(nl), M.data(),
                                              static_cast<int>(M.outerStride()), 0, nullptr) == 0) {
    return invalid_argument(known.front().str() +
                            " and the known landmarks with it are not determined by their "
                            "priors and the summary");
  }
  const Eigen::Index nk = nz - nl;
  out.information = M.block(nl, nl, nk, nk);
  graph::copy_lower_to_upper(out.information);
  if (gain != nullptr) {
    out.gain = M.block(nz, nl, ng, nk);
    out.noise = -M.bottomRightCorner(ng, ng);
    graph::copy_lower_to_upper(out.noise);
  }
  return out;
}

// A summary (keys, dims, information) split into a conditional of its
// final state and calibration (`finals`, whole) and the kept poses in
// `poses`, given its other keys and, when `predicted`, one prediction y per
// pose with the factor (db - y)^T W (db - y), W = B^T B of its relative
// pose (see candidate_evaluator.hpp; without predictions the poses are
// eliminated as they are):
//   the eliminated block E (predicted poses, finals last) factored
//   Jacobi-scaled, s H_EE s = L L^T; V = L^-1 s H_Ez;
//   information on z: H_zz - V^T V; with the finals' rows of L (L_FF) and
//   of V (V_F): gain = -s_F L_FF^-T V_F, noise = s_F L_FF^-T L_FF^-1 s_F.
struct ConditionalParts {
  std::vector<Key> keys;
  std::vector<int> dims;
  Eigen::MatrixXd information, gain;
  Eigen::Matrix<double, 15, 15> noise;
  double condition = 0;
};
Result<ConditionalParts> split_conditional(
    const std::vector<Key>& keys, const std::vector<int>& dims, const Eigen::MatrixXd& information,
    const std::vector<Key>& finals,
    const std::vector<std::pair<Key, Eigen::Matrix<double, 6, 6>>>& poses, bool predicted) {
  std::unordered_map<Key, int, graph::KeyHash> eliminated_at;  // offset within E
  const auto np = static_cast<int>(6 * poses.size());
  const int ny = predicted ? np : 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    eliminated_at[poses[i].first] = static_cast<int>(6 * i);
  }
  eliminated_at[finals[0]] = np;
  eliminated_at[finals[1]] = np + 9;
  ConditionalParts out;
  int nx = 0;
  for (std::size_t a = 0; a < keys.size(); ++a) {
    if (eliminated_at.count(keys[a])) continue;
    out.keys.push_back(keys[a]);
    out.dims.push_back(dims[a]);
    nx += dims[a];
  }
  const int nz = nx + ny, ne = np + 15;
  // Where each of the system's x and E components is in the summary (no y
  // is: the predictions are new variables).
  std::vector<int> x_from(static_cast<std::size_t>(nx)), e_from(static_cast<std::size_t>(ne));
  int x_at = 0, from = 0;
  for (std::size_t a = 0; a < keys.size(); ++a) {
    const auto it = eliminated_at.find(keys[a]);
    if (it != eliminated_at.end()) {
      COBSP_CHECK(dims[a] == (it->second < np        ? 6
                              : keys[a] == finals[0] ? 9
                                                     : 6),
                  "a conditional's eliminated key " + keys[a].str() + " has its dimension");
    }
    int* at = it == eliminated_at.end() ? &x_from[static_cast<std::size_t>(x_at)]
                                        : &e_from[static_cast<std::size_t>(it->second)];
    for (int i = 0; i < dims[a]; ++i) at[i] = from++;
    if (it == eliminated_at.end()) x_at += dims[a];
  }
  COBSP_CHECK(from == information.rows() && information.rows() == nx + ne,
              "a summary's keys cover its information");
  // The system [E, z] straight from the summary (by the map's runs), with
  // the predictions' factors (their rows and columns in z beyond the x's),
  // in a workspace of this thread's; E eliminated by its Schur complement
  // (the dispatched kernel): E's block becomes L, the z-E block V^T, the
  // z block the information on z.
  const int n = ne + nz;
  thread_local Eigen::MatrixXd workspace;
  if (workspace.rows() < n) workspace.resize(n, n);
  auto M = workspace.topLeftCorner(n, n);
  const graph::IndexRuns x_runs(x_from), e_runs(e_from);
  graph::gather(information, e_runs, e_runs, M.topLeftCorner(ne, ne));
  graph::gather(information, x_runs, e_runs, M.block(ne, 0, nx, ne));
  graph::gather(information, x_runs, x_runs, M.block(ne, ne, nx, nx));
  M.bottomLeftCorner(ny, ne).setZero();
  M.bottomRightCorner(ny, nz).setZero();
  for (std::size_t i = 0; predicted && i < poses.size(); ++i) {
    const Eigen::Matrix<double, 6, 6> W = poses[i].second.transpose() * poses[i].second;
    const int e = static_cast<int>(6 * i), y = ne + nx + static_cast<int>(6 * i);
    M.block<6, 6>(e, e) += W;
    M.block<6, 6>(y, y) += W;
    M.block<6, 6>(y, e) -= W;
  }
  const Eigen::VectorXd se = M.diagonal().head(ne).cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  double condition = 0;
  if (graph::dense_kernels().schur_complement(n, ne, M.data(), static_cast<int>(M.outerStride()), 1,
                                              &condition) == 0) {
    return invalid_argument("the final state and kept poses are not determined by the summary");
  }
  out.information = M.bottomRightCorner(nz, nz);
  graph::copy_lower_to_upper(out.information);
  const Eigen::Matrix<double, 15, 15> L_ff = M.block<15, 15>(ne - 15, ne - 15);
  const Eigen::Matrix<double, 15, 15> Li =
      L_ff.triangularView<Eigen::Lower>().solve(Eigen::Matrix<double, 15, 15>::Identity());
  const Eigen::Matrix<double, 15, 1> s_f = se.tail<15>();
  out.gain = -(s_f.asDiagonal() * (Li.transpose() * M.block(ne, ne - 15, nz, 15).transpose()));
  out.noise = s_f.asDiagonal() * (Li.transpose() * Li) * s_f.asDiagonal();
  out.noise = 0.5 * (out.noise + out.noise.transpose()).eval();
  out.condition = condition;
  return out;
}

}  // namespace

struct CandidateEvaluator::ConditionalCache {
  struct Entry {
    std::once_flag once;
    Status status;
    Conditional value;
  };
  // Per robot, per candidate: [variant (as it is, reduced)][poses].
  std::vector<std::vector<std::array<std::array<Entry, 3>, 2>>> entries;
};

Result<CandidateEvaluator::Summary> CandidateEvaluator::summarise(
    const CandidatePath& path, const FutureFactors& future, const std::vector<int>& kept,
    const graph::Values& current) const {
  graph::Values values = future.nominal;
  for (Key k : future.touched_current) values.insert_or_assign(k, current.at(k));
  Summary s;
  // Factors by the newest future keyframe they touch (IMU i -> j and the
  // projections at j both go with j).
  const std::size_t K = path.keyframes.size() - 1;
  std::vector<std::vector<const graph::Factor*>> at(K + 1);
  for (const auto& f : future.factors) {
    if (const auto* prior = dynamic_cast<const graph::LandmarkPriorFactor*>(f.get())) {
      s.new_known.push_back(prior->keys()[0].index());  // added once per combination
      continue;
    }
    const auto j = static_cast<std::size_t>(
                       f->keys()[0].kind() == graph::VariableKind::kNavState &&
                               dynamic_cast<const graph::CombinedImuFactor*>(f.get()) != nullptr
                           ? f->keys()[1].index()
                           : f->keys()[0].index()) -
                   static_cast<std::size_t>(path.first_keyframe);
    COBSP_CHECK(j >= 1 && j <= K, "a future factor belongs to a future keyframe");
    at[j].push_back(f.get());
  }
  const std::set<int> keep(kept.begin(), kept.end());
  const auto state = [&](std::size_t k) {
    return Key::nav_state(path.robot, static_cast<std::uint64_t>(path.first_keyframe) + k);
  };
  const auto calibration = [&](std::size_t k) {
    return Key::calibration(path.robot, static_cast<std::uint64_t>(path.first_keyframe) + k);
  };
  // The future states are eliminated in square-root form (QR of the
  // whitened Jacobians, graph::SqrtEliminator): along an IMU chain the
  // information form subtracts nearly equal large terms (the calibration's
  // random walk) while the position's information shrinks with dead
  // reckoning, and its rounding reached the smallest eigenvalues (E5 dark
  // corridor: an indefinite summary; a 250x worse bias trace at keyframe 0).
  //
  // Order: nested dissection of the chain. Ranges of up to kLeaf keyframes
  // are swept, then two halves meet at the state between them. A sweep
  // along the whole path would carry every landmark seen so far through
  // each later elimination (a via-region candidate's ~45 known landmarks
  // across every keyframe); here a landmark meets only the eliminations of
  // the ranges holding its observations (kLeaf 8: best of 1, 4, 8, 16, 32
  // measured in instructions with the information form).
  constexpr std::size_t kLeaf = 8;
  std::vector<std::size_t> interior;
  std::function<void(std::size_t, std::size_t)> dissect = [&](std::size_t i, std::size_t j) {
    if (j <= i + kLeaf) {
      for (std::size_t k = i + 1; k < j; ++k) interior.push_back(k);
      return;
    }
    const std::size_t m = (i + j) / 2;
    dissect(i, m);
    dissect(m, j);
    interior.push_back(m);
  };
  dissect(0, K);
  // Variables, in elimination order: an interior state (its velocity only
  // when kept for relative poses: its pose stays) and calibration; then the
  // boundary: the current and final keys, the kept poses, the landmarks.
  // A variable: components of one key, or (an interior keyframe's) of its
  // state and calibration together (one QR for both).
  struct Part {
    Key key;
    std::vector<int> components;  // of the key's tangent
    int offset;                   // in the variable
  };
  struct Var {
    std::vector<Part> parts;
    int dim = 0;
  };
  std::vector<Var> vars;
  std::unordered_map<Key, std::vector<std::pair<int, int>>, graph::KeyHash> parts_of;  // var, part
  const auto all_of = [](Key k) {
    std::vector<int> c(static_cast<std::size_t>(graph::dim_of(k.kind())));
    std::iota(c.begin(), c.end(), 0);
    return c;
  };
  const auto place = [&](const std::vector<std::pair<Key, std::vector<int>>>& parts) {
    Var v;
    for (const auto& [k, components] : parts) {
      parts_of[k].emplace_back(static_cast<int>(vars.size()), static_cast<int>(v.parts.size()));
      v.parts.push_back({k, components, v.dim});
      v.dim += static_cast<int>(components.size());
    }
    vars.push_back(std::move(v));
  };
  const std::vector<int> velocity = {3, 4, 5}, pose = {0, 1, 2, 6, 7, 8};  // [dp, dv, dtheta]
  for (std::size_t k : interior) {
    place({{state(k), keep.count(static_cast<int>(k)) != 0 ? velocity : all_of(state(k))},
           {calibration(k), all_of(calibration(k))}});
  }
  const auto eliminated = static_cast<int>(vars.size());
  for (Key k : {state(0), calibration(0)}) place({{k, all_of(k)}});
  for (int k : kept) place({{state(static_cast<std::size_t>(k)), pose}});
  for (std::size_t k = 1; k <= K; ++k) {
    for (const graph::Factor* f : at[k]) {
      for (Key key : f->keys()) {
        if (key.kind() == graph::VariableKind::kLandmark && !parts_of.count(key)) {
          place({{key, all_of(key)}});
        }
      }
    }
  }
  for (Key k : {state(K), calibration(K)}) place({{k, all_of(k)}});
  // Each kept pose's relative-pose Jacobian as the second robot's, from the
  // factor itself at zero error (its value at any nominal pair).
  for (int k : kept) {
    const Key x = state(static_cast<std::size_t>(k));
    const Key twin = Key::nav_state(path.robot, static_cast<std::uint64_t>(path.first_keyframe) +
                                                    K + 1 + static_cast<std::uint64_t>(k));
    const graph::RelativePoseFactor self(
        twin, x, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(),
        graph::NoiseModel::from_sigmas(options_.relative_pose_sigmas));
    graph::Values at_pose;
    at_pose.insert_or_assign(x, path.keyframes[static_cast<std::size_t>(k)].x);
    at_pose.insert_or_assign(twin, path.keyframes[static_cast<std::size_t>(k)].x);
    const Eigen::MatrixXd J = graph::whitened_jacobian<double>(self, at_pose);
    s.relative_jacobians.emplace_back(x, J(Eigen::all, {9, 10, 11, 15, 16, 17}));
  }
  std::vector<int> dims;
  for (const Var& v : vars) dims.push_back(v.dim);
  graph::SqrtEliminator<double> eliminator(dims);
  std::vector<int> ids, id_offset;
  // A factor's whitened rows J on the variables it touches (zero where a
  // variable holds a key the factor does not).
  const auto add_rows = [&](const graph::Factor* f, const Eigen::Ref<const Eigen::MatrixXd>& J) {
    ids.clear();
    id_offset.clear();
    int cols = 0;
    for (Key key : f->keys()) {
      const auto it = parts_of.find(key);
      COBSP_CHECK(it != parts_of.end(), "a future factor's key " + key.str() + " is a variable");
      for (const auto& [id, part] : it->second) {
        if (std::find(ids.begin(), ids.end(), id) != ids.end()) continue;
        ids.push_back(id);
        id_offset.push_back(cols);
        cols += dims[static_cast<std::size_t>(id)];
      }
    }
    Eigen::MatrixXd rows = Eigen::MatrixXd::Zero(J.rows(), cols);
    Eigen::Index c = 0;
    for (Key key : f->keys()) {
      for (const auto& [id, part] : parts_of.at(key)) {
        const Part& p = vars[static_cast<std::size_t>(id)].parts[static_cast<std::size_t>(part)];
        const int o = id_offset[static_cast<std::size_t>(std::find(ids.begin(), ids.end(), id) -
                                                         ids.begin())] +
                      p.offset;
        for (std::size_t i = 0; i < p.components.size(); ++i) {
          rows.col(o + static_cast<int>(i)) = J.col(c + p.components[i]);
        }
      }
      c += graph::dim_of(key.kind());
    }
    if (Status st = eliminator.add(ids, std::move(rows)); !st) {
      return st.with_context("future factor on " + f->keys().front().str());
    }
    return Status::ok();
  };
  for (std::size_t k = 1; k <= K; ++k) {
    for (const graph::Factor* f : at[k]) {
      const auto* imu = dynamic_cast<const graph::CombinedImuFactor*>(f);
      const auto* projection =
          imu == nullptr ? dynamic_cast<const graph::ProjectionFactor*>(f) : nullptr;
      if (Status st = imu != nullptr ? add_rows(f, whitened_imu_jacobian(*imu, values))
                      : projection != nullptr
                          ? add_rows(f, whitened_projection_jacobian(*projection, values))
                          : add_rows(f, graph::whitened_jacobian<double>(*f, values));
          !st) {
        return st;
      }
    }
  }
  for (int id = 0; id < eliminated; ++id) {
    const Var& v = vars[static_cast<std::size_t>(id)];
    const std::string name = "future state " +
                             std::string(v.parts[0].components.size() == 3 ? "(velocity) " : "") +
                             v.parts[0].key.str() + " with " + v.parts[1].key.str();
    if (Status st = eliminator.eliminate_next(name); !st) return st;
  }
  std::vector<int> boundary(vars.size() - static_cast<std::size_t>(eliminated));
  std::iota(boundary.begin(), boundary.end(), eliminated);
  auto information = eliminator.information_on(boundary);
  if (!information) return information.status();
  for (int id : boundary) {
    s.boundary.push_back(vars[static_cast<std::size_t>(id)].parts[0].key);
    s.dims.push_back(dims[static_cast<std::size_t>(id)]);
  }
  s.information = std::move(*information);
  return s;
}

Result<CandidateEvaluator> CandidateEvaluator::create(
    std::vector<std::vector<CandidatePath>> candidates,
    std::map<std::uint32_t, estimation::RobotOptions> robots, const graph::Values& current,
    FutureBeliefOptions options, const JointMarginal& joint_marginal, int threads, Route route) {
  if (candidates.empty()) return invalid_argument("evaluator: no robots");
  if (threads < 1) {
    return invalid_argument("evaluator: threads must be >= 1, got " + std::to_string(threads));
  }
  if (Status s = options.validate(); !s) return s;
  std::set<std::uint32_t> seen;
  for (std::size_t r = 0; r < candidates.size(); ++r) {
    if (candidates[r].empty()) {
      return invalid_argument("evaluator: robot #" + std::to_string(r) + " has no candidates");
    }
    const std::uint32_t id = candidates[r].front().robot;
    if (!seen.insert(id).second) {
      return invalid_argument("evaluator: robot " + std::to_string(id) + " appears twice");
    }
    if (!robots.count(id)) {
      return invalid_argument("evaluator: no options for robot " + std::to_string(id));
    }
    for (std::size_t i = 0; i < candidates[r].size(); ++i) {
      const CandidatePath& c = candidates[r][i];
      if (c.robot != id || c.first_keyframe != candidates[r].front().first_keyframe) {
        return invalid_argument("evaluator: robot " + std::to_string(id) +
                                "'s candidates must share its id and current keyframe");
      }
      if (Status s = c.validate(); !s) {
        return s.with_context("evaluator: robot " + std::to_string(id) + " candidate " +
                              std::to_string(i));
      }
      const Key x0 = Key::nav_state(id, static_cast<std::uint64_t>(c.first_keyframe));
      if (!current.contains(x0) ||
          !current.contains(Key::calibration(id, static_cast<std::uint64_t>(c.first_keyframe)))) {
        return invalid_argument("evaluator: " + x0.str() + " is not in the current belief");
      }
    }
  }
  CandidateEvaluator e;
  e.candidates_ = std::move(candidates);
  e.route_ = route;
  e.robots_ = std::move(robots);
  e.options_ = std::move(options);
  // Per candidate, eagerly (cheap: no IMU pre-integrated, nothing
  // eliminated): the current keys its future factors touch (the condensed
  // keys: current states and calibrations, the mapped landmarks some
  // candidate sees), and its keyframes where a relative pose with another
  // robot's candidate may arise. Its summary is made on first need
  // (summary_of): a certified search needs only the candidates its bounds
  // do not prune. On `threads` threads, the same result for any count.
  std::set<Key> touched;
  const double d = e.options_.relative_pose_distance;
  struct Item {
    std::size_t robot, index;
  };
  std::vector<Item> items;
  for (std::size_t a = 0; a < e.candidates_.size(); ++a) {
    for (std::size_t ci = 0; ci < e.candidates_[a].size(); ++ci) items.push_back({a, ci});
  }
  std::vector<std::vector<Key>> touched_by(items.size());
  std::vector<std::vector<int>> kept_by(items.size());
  // Per item, the robots some candidate of which has relative poses with it.
  std::vector<std::vector<char>> related_to(items.size(),
                                            std::vector<char>(e.candidates_.size(), 0));
  // What each candidate sees, found once (its summary's projections, its
  // touched keys), in one index of the landmarks.
  const LandmarkIndex index(e.options_.landmarks);
  e.observations_.resize(e.candidates_.size());
  for (std::size_t a = 0; a < e.candidates_.size(); ++a) {
    e.observations_[a].resize(e.candidates_[a].size());
  }
  parallel_for(items.size(), threads, [&](std::size_t item) {
    const std::size_t a = items[item].robot;
    const CandidatePath& c = e.candidates_[a][items[item].index];
    ExpectedObservations& seen = e.observations_[a][items[item].index];
    seen = expected_observations(c, e.robots_.at(c.robot).camera, index, e.options_);
    touched_by[item] = future_touched_current(c, seen, current, e.options_);
    // Its keyframes where a relative pose with some candidate of another
    // robot arises (the final one is on the boundary whole anyway): the
    // same rule the combinations apply, from the same function.
    std::set<int> kept_set;
    if (d > 0) {
      for (std::size_t b = 0; b < e.candidates_.size(); ++b) {
        if (b == a) continue;
        for (const CandidatePath& o : e.candidates_[b]) {
          // In the order combinations list their paths (robot order).
          const std::vector<const CandidatePath*> pair =
              b < a ? std::vector<const CandidatePath*>{&o, &c}
                    : std::vector<const CandidatePath*>{&c, &o};
          const auto relative = future_relative_poses(pair, e.options_);
          if (!relative.empty()) related_to[item][b] = 1;
          for (const auto& f : relative) {
            for (Key k : f->keys()) {
              if (k.robot() != c.robot) continue;
              const long step = static_cast<long>(k.index()) - c.first_keyframe;
              if (step >= 1 && step + 1 < static_cast<long>(c.keyframes.size())) {
                kept_set.insert(static_cast<int>(step));
              }
            }
          }
        }
      }
    }
    kept_by[item].assign(kept_set.begin(), kept_set.end());
  });
  e.summary_cache_ = std::make_shared<SummaryCache>();
  e.summary_cache_->entries.resize(e.candidates_.size());
  e.touched_by_robot_.resize(e.candidates_.size());
  for (std::size_t item = 0; item < items.size(); ++item) {
    touched.insert(touched_by[item].begin(), touched_by[item].end());
    e.touched_by_robot_[items[item].robot].insert(touched_by[item].begin(), touched_by[item].end());
    auto entry = std::make_unique<SummaryCache::Entry>();
    entry->kept = std::move(kept_by[item]);
    e.summary_cache_->entries[items[item].robot].push_back(std::move(entry));
  }
  e.related_.assign(e.candidates_.size(), std::vector<bool>(e.candidates_.size(), false));
  for (std::size_t item = 0; item < items.size(); ++item) {
    for (std::size_t b = 0; b < e.candidates_.size(); ++b) {
      if (related_to[item][b]) {
        e.related_[items[item].robot][b] = true;
        e.related_[b][items[item].robot] = true;
      }
    }
  }
  e.prior_keys_.assign(touched.begin(), touched.end());
  int dim = 0;
  for (Key k : e.prior_keys_) {
    e.values_.insert_or_assign(k, current.at(k));
    e.prior_offset_[k] = dim;
    dim += graph::dim_of(k.kind());
  }
  auto joint = joint_marginal(e.prior_keys_);
  if (!joint) return joint.status().with_context("evaluator: current joint marginal");
  if (joint->rows() != dim || joint->cols() != dim || !joint->allFinite()) {
    return invalid_argument("evaluator: the current joint marginal is not a finite " +
                            std::to_string(dim) + "x" + std::to_string(dim) + " matrix");
  }
  e.prior_covariance_ = std::move(*joint);
  e.copy_cache_ = make_copy_cache(e.candidates_);
  e.conditional_cache_ = std::make_shared<ConditionalCache>();
  for (const auto& list : e.candidates_) e.conditional_cache_->entries.emplace_back(list.size());
  return e;
}

Eigen::Matrix<double, 15, 15> CandidateEvaluator::current_covariance(std::size_t robot) const {
  COBSP_CHECK(robot < candidates_.size(), "a robot of the evaluator");
  const CandidatePath& c = candidates_[robot].front();
  const auto k = static_cast<std::uint64_t>(c.first_keyframe);
  const auto x = prior_offset_.find(Key::nav_state(c.robot, k));
  const auto cal = prior_offset_.find(Key::calibration(c.robot, k));
  COBSP_CHECK(x != prior_offset_.end() && cal != prior_offset_.end(),
              "a robot's current state and calibration are condensed keys");
  const int o[2] = {x->second, cal->second}, n[2] = {9, 6}, at[2] = {0, 9};
  Eigen::Matrix<double, 15, 15> P;
  for (int a = 0; a < 2; ++a) {
    for (int b = 0; b < 2; ++b) {
      P.block(at[a], at[b], n[a], n[b]) = prior_covariance_.block(o[a], o[b], n[a], n[b]);
    }
  }
  return P;
}

Result<int> CandidateEvaluator::largest_boundary() const {
  if (Status st = summarise_all(1); !st) return st;
  long n = 0;
  for (std::size_t r = 0; r < candidates_.size(); ++r) {
    for (std::size_t i = 0; i < candidates_[r].size(); ++i) {
      n = std::max(n, static_cast<long>(summary(r, i).information.rows()));
    }
  }
  return static_cast<int>(n);
}

Status CandidateEvaluator::check_candidate(std::size_t robot, std::size_t candidate) const {
  if (robot >= candidates_.size() || candidate >= candidates_[robot].size()) {
    return invalid_argument("evaluator: no candidate " + std::to_string(candidate) + " of robot #" +
                            std::to_string(robot));
  }
  return Status::ok();
}

Result<std::shared_ptr<const FutureFactors>> CandidateEvaluator::future_of(
    std::size_t robot, std::size_t candidate) const {
  auto future = future_factors({&candidates_[robot][candidate]}, robots_, values_, options_,
                               {&observations_[robot][candidate]});
  if (!future) return future.status();
  return std::make_shared<const FutureFactors>(std::move(*future));
}

Status CandidateEvaluator::summary_of(std::size_t robot, std::size_t candidate) const {
  if (Status st = check_candidate(robot, candidate); !st) return st;
  SummaryCache::Entry& entry = *summary_cache_->entries[robot][candidate];
  std::call_once(entry.once, [&] {
    const CandidatePath& c = candidates_[robot][candidate];
    std::shared_ptr<const FutureFactors> kept;
    {
      const std::lock_guard<std::mutex> lock(entry.future_mutex);
      kept = std::move(entry.future);
      entry.future_taken = true;
    }
    auto future = kept ? Result<std::shared_ptr<const FutureFactors>>(std::move(kept))
                       : future_of(robot, candidate);
    entry.value.emplace(future ? summarise(c, **future, entry.kept, values_)
                               : Result<Summary>(future.status()));
    entry.ok.store(entry.value->is_ok(), std::memory_order_release);
    ++summary_cache_->made;
  });
  if (!*entry.value) {
    return entry.value->status().with_context("evaluator: robot " +
                                              std::to_string(candidates_[robot][candidate].robot) +
                                              " candidate " + std::to_string(candidate));
  }
  return Status::ok();
}

Status CandidateEvaluator::reduced_summary_of(std::size_t robot, std::size_t candidate) const {
  SummaryCache::Entry& entry = *summary_cache_->entries[robot][candidate];
  COBSP_CHECK(entry.ok.load(std::memory_order_acquire),
              "a summary is reduced after summary_of made it");
  std::call_once(entry.reduced_once, [&] {
    Summary& s = entry.value->value();
    if (s.new_known.empty()) return;
    std::vector<Key> known;
    for (std::uint64_t id : s.new_known) known.push_back(Key::landmark(id));
    auto reduced = eliminate_known(s.boundary, s.dims, s.information, known, options_);
    if (!reduced) {
      entry.reduced_status = reduced.status().with_context(
          "evaluator: robot " + std::to_string(candidates_[robot][candidate].robot) +
          " candidate " + std::to_string(candidate) + "'s summary without its known landmarks");
      return;
    }
    s.reduced_boundary = std::move(reduced->keys);
    s.reduced_dims = std::move(reduced->dims);
    s.reduced_information = std::move(reduced->information);
  });
  return entry.reduced_status;
}

const CandidateEvaluator::Summary& CandidateEvaluator::summary(std::size_t robot,
                                                               std::size_t candidate) const {
  const SummaryCache::Entry& entry = *summary_cache_->entries[robot][candidate];
  COBSP_CHECK(entry.value.has_value() && entry.value->is_ok(),
              "a summary is used after summary_of made it");
  return entry.value->value();
}

bool CandidateEvaluator::has_summary(std::size_t robot, std::size_t candidate) const {
  if (!check_candidate(robot, candidate)) return false;
  return summary_cache_->entries[robot][candidate]->ok.load(std::memory_order_acquire);
}

std::size_t CandidateEvaluator::summaries_made() const { return summary_cache_->made.load(); }

Status CandidateEvaluator::summarise_all(int threads) const {
  std::vector<std::pair<std::size_t, std::size_t>> items;
  for (std::size_t r = 0; r < candidates_.size(); ++r) {
    for (std::size_t i = 0; i < candidates_[r].size(); ++i) items.emplace_back(r, i);
  }
  std::vector<Status> made(items.size());
  parallel_for(items.size(), threads,
               [&](std::size_t k) { made[k] = summary_of(items[k].first, items[k].second); });
  for (const Status& st : made) {
    if (!st) return st;
  }
  return Status::ok();
}

Status CandidateEvaluator::prior_information(const std::vector<Key>& base,
                                             const std::vector<Key>& rest,
                                             Eigen::Ref<Eigen::MatrixXd> out) const {
  const auto rows_of = [&](const std::vector<Key>& ks) {
    std::vector<int> rows;
    for (Key k : ks) {
      for (int i = 0; i < graph::dim_of(k.kind()); ++i) rows.push_back(prior_offset_.at(k) + i);
    }
    return rows;
  };
  const std::vector<int> a_rows = rows_of(base), b_rows = rows_of(rest);
  const auto na = static_cast<Eigen::Index>(a_rows.size());
  const auto nb = static_cast<Eigen::Index>(b_rows.size());
  COBSP_CHECK(out.rows() == na + nb && out.cols() == na + nb,
              "prior information: the output block matches the keys");
  std::vector<Key> keys = base;
  keys.insert(keys.end(), rest.begin(), rest.end());
  // The base's entry always; the combination's while there is room.
  PriorEntry* at_base = nullptr;
  PriorEntry* whole = nullptr;
  {
    const std::lock_guard<std::mutex> lock(prior_cache_->mutex);
    auto& entries = prior_cache_->entries;
    std::unique_ptr<PriorEntry>& b = entries[base];
    if (!b) b = std::make_unique<PriorEntry>();
    at_base = b.get();
    if (!rest.empty()) {
      if (auto hit = entries.find(keys); hit != entries.end()) {
        whole = hit->second.get();
      } else if (prior_cache_->combinations < kMaxCachedCombinations) {
        ++prior_cache_->combinations;
        whole =
            entries.emplace(std::move(keys), std::make_unique<PriorEntry>()).first->second.get();
      }
    }
  }
  std::call_once(at_base->once, [&] {
    auto prior = CondensedBelief::from_marginal(base, prior_covariance_(a_rows, a_rows), values_);
    if (!prior) {
      at_base->status = prior.status();
    } else {
      at_base->information = std::move(prior->information);
    }
  });
  if (!at_base->status) return at_base->status;
  if (rest.empty()) {
    out = at_base->information;
    return Status::ok();
  }
  if (whole == nullptr) return block_prior_information(*at_base, a_rows, rest, b_rows, out);
  std::call_once(whole->once, [&] {
    whole->information.resize(na + nb, na + nb);
    whole->status = block_prior_information(*at_base, a_rows, rest, b_rows, whole->information);
  });
  if (!whole->status) return whole->status;
  out = whole->information;
  return Status::ok();
}

Status CandidateEvaluator::block_prior_information(PriorEntry& base, const std::vector<int>& a_rows,
                                                   const std::vector<Key>& rest,
                                                   const std::vector<int>& b_rows,
                                                   Eigen::Ref<Eigen::MatrixXd> out) const {
  const auto na = static_cast<Eigen::Index>(a_rows.size());
  const auto nb = static_cast<Eigen::Index>(b_rows.size());
  const Eigen::MatrixXd& info_a = base.information;
  const Eigen::MatrixXd cov_ab = prior_covariance_(a_rows, b_rows);
  Eigen::MatrixXd X(na, nb);
  Eigen::Index at = 0;
  for (Key k : rest) {
    const int d = graph::dim_of(k.kind()), o = prior_offset_.at(k);
    {
      const std::lock_guard<std::mutex> lock(base.columns_mutex);
      if (const auto it = base.columns.find(k); it != base.columns.end()) {
        X.middleCols(at, d) = it->second;
        at += d;
        continue;
      }
    }
    {
      const Eigen::MatrixXd cov_ak = prior_covariance_(a_rows, Eigen::seqN(o, d));
      graph::dense_kernels().multiply(static_cast<int>(na), static_cast<int>(na), d, info_a.data(),
                                      cov_ak.data(), X.middleCols(at, d).data());
    }
    {
      const std::lock_guard<std::mutex> cache_lock(prior_cache_->mutex);
      if (prior_cache_->column_doubles + static_cast<std::size_t>(na * d) <= kMaxColumnDoubles) {
        const std::lock_guard<std::mutex> lock(base.columns_mutex);
        if (base.columns.emplace(k, X.middleCols(at, d)).second) {
          prior_cache_->column_doubles += static_cast<std::size_t>(na * d);
        }
      }
    }
    at += d;
  }
  COBSP_CHECK(at == nb, "the rest's keys cover its rows");
  // Block inversion, keys = [A (base), B (rest)], with A's inverse known:
  //   X = Cov_AA^-1 Cov_AB,  S = Cov_BB - Cov_BA X (the Schur complement),
  //   inverse = [[Cov_AA^-1 + X S^-1 X^T, -X S^-1], [-S^-1 X^T, S^-1]],
  // S factored Jacobi-scaled (as from_marginal does): the dispatched dense
  // kernel.
  const Eigen::MatrixXd cov_bb = prior_covariance_(b_rows, b_rows);
  if (graph::dense_kernels().prior_block_inverse(
          static_cast<int>(na), static_cast<int>(nb), info_a.data(), X.data(), cov_ab.data(),
          cov_bb.data(), out.data(), static_cast<int>(out.outerStride())) == 0) {
    return invalid_argument("condensed belief: the marginal covariance is not positive definite");
  }
  return Status::ok();
}

Result<CombinationCovariance> CandidateEvaluator::final_covariance(
    const std::vector<std::size_t>& choice) const {
  auto chosen = members_of(choice);
  if (!chosen) return chosen.status();
  return solve(*chosen);
}

Result<std::vector<CandidateEvaluator::Member>> CandidateEvaluator::members_of(
    const std::vector<std::size_t>& choice) const {
  if (choice.size() != candidates_.size()) {
    return invalid_argument("evaluator: a choice needs one candidate per robot (" +
                            std::to_string(candidates_.size()) + "), got " +
                            std::to_string(choice.size()));
  }
  std::vector<Member> chosen;
  for (std::size_t r = 0; r < choice.size(); ++r) {
    if (choice[r] >= candidates_[r].size()) {
      return invalid_argument("evaluator: robot #" + std::to_string(r) + " has no candidate " +
                              std::to_string(choice[r]));
    }
    chosen.push_back({r, choice[r]});
  }
  return chosen;
}

namespace {
// A summary's information on its boundary without its known landmarks (they
// are conditioned on: known exactly), keys and dims to match.
struct Conditioned {
  std::vector<Key> keys;
  std::vector<int> dims;
  Eigen::MatrixXd information;
};
Conditioned without_known(const std::vector<Key>& boundary, const std::vector<int>& dims,
                          const Eigen::MatrixXd& information,
                          const std::vector<std::uint64_t>& known) {
  const std::set<std::uint64_t> is_known(known.begin(), known.end());
  Conditioned out;
  std::vector<int> idx;
  int o = 0;
  for (std::size_t a = 0; a < boundary.size(); ++a) {
    const Key k = boundary[a];
    if (k.kind() != graph::VariableKind::kLandmark || !is_known.count(k.index())) {
      out.keys.push_back(k);
      out.dims.push_back(dims[a]);
      for (int i = 0; i < dims[a]; ++i) idx.push_back(o + i);
    }
    o += dims[a];
  }
  out.information = information(idx, idx);
  return out;
}

// Adds `information` (on keys with dims) to H at `layout`, the keys the
// layout does not hold left out (conditioned on: their rows and columns
// dropped).
void add_on_layout(const Layout& layout, const std::vector<Key>& keys, const std::vector<int>& dims,
                   const Eigen::MatrixXd& information, Eigen::MatrixXd& H) {
  std::vector<int> from, to;
  int o = 0;
  for (std::size_t a = 0; a < keys.size(); ++a) {
    if (const auto it = layout.at.find(keys[a]); it != layout.at.end()) {
      COBSP_CHECK(it->second.second == dims[a], "a key has its dimension in a bound's system");
      for (int i = 0; i < dims[a]; ++i) {
        from.push_back(o + i);
        to.push_back(it->second.first + i);
      }
    }
    o += dims[a];
  }
  H(to, to) += information(from, from);
}

// A trace bound's system: the current keys `base` first, with the whole
// belief's information on them (its sub-block: the belief conditioned on
// every other condensed key), then the candidate's other keys (those
// `kept` says stay), its final state and calibration last, and the
// candidate's summary information (known landmarks conditioned on) on them.
struct BoundSystem {
  Layout layout;
  Eigen::MatrixXd H;
};
BoundSystem bound_system(const std::vector<Key>& base, const Eigen::MatrixXd& whole,
                         const std::unordered_map<Key, int, graph::KeyHash>& prior_offset,
                         const Conditioned& own, const std::vector<Key>& targets,
                         const std::function<bool(Key)>& kept) {
  BoundSystem out;
  Layout& layout = out.layout;
  std::vector<int> rows;
  for (Key k : base) {
    layout.place(k, graph::dim_of(k.kind()));
    for (int i = 0; i < graph::dim_of(k.kind()); ++i) rows.push_back(prior_offset.at(k) + i);
  }
  const int prior_dim = layout.size;
  const std::set<Key> is_target(targets.begin(), targets.end());
  for (std::size_t a = 0; a < own.keys.size(); ++a) {
    if (!is_target.count(own.keys[a]) && kept(own.keys[a])) layout.place(own.keys[a], own.dims[a]);
  }
  for (Key k : targets) layout.place(k, graph::dim_of(k.kind()));
  out.H = Eigen::MatrixXd::Zero(layout.size, layout.size);
  out.H.topLeftCorner(prior_dim, prior_dim) = whole(rows, rows);
  add_on_layout(layout, own.keys, own.dims, own.information, out.H);
  return out;
}

// The trace of the 3x3 position block of a covariance whose information is
// H with the position first among its last `tail` dimensions (the
// dispatched projected inverse onto those three), and the condition
// estimate; nullopt when H is not positive definite.
std::optional<std::pair<double, double>> position_trace_of_tail(Eigen::MatrixXd H, int tail) {
  const auto n = static_cast<int>(H.rows());
  Eigen::MatrixXd select = Eigen::MatrixXd::Zero(n, 3);
  for (int i = 0; i < 3; ++i) select(n - tail + i, i) = 1.0;
  Eigen::Matrix3d position;
  double condition = 0;
  if (graph::dense_kernels().projected_inverse(n, H.data(), n, 3, select.data(), position.data(),
                                               &condition) == 0) {
    return std::nullopt;
  }
  return std::make_pair(position.trace(), condition);
}
// The information a copy of another robot's candidate leaves on the keys
// of a bound's system (`layout`): its summary (known landmarks conditioned
// on) and its relative poses with the candidate, its own future keys
// eliminated. Not ok when those are not determined.
struct CopyInformation {
  bool ok = false;
  std::vector<Key> keys;
  std::vector<int> dims;
  Eigen::MatrixXd information;
};
CopyInformation copy_information(const Conditioned& copy,
                                 const std::vector<graph::FactorPtr>& relative,
                                 const std::vector<const CandidatePath*>& pair,
                                 const std::function<int(Key)>& dim_shared) {
  // Shared (dim_shared >= 0: the dimension it has there): the copy's keys in
  // the bound's system (current keys) and the candidate's keys its relative
  // poses touch; private: its future keys.
  CopyInformation out;
  Layout local;
  std::vector<Key> private_keys;
  std::vector<int> private_dims;
  for (std::size_t a = 0; a < copy.keys.size(); ++a) {
    const Key k = copy.keys[a];
    if (dim_shared(k) >= 0) {
      out.keys.push_back(k);
    } else {
      private_keys.push_back(k);
      private_dims.push_back(copy.dims[a]);
    }
  }
  for (const auto& f : relative) {
    for (Key k : f->keys()) {
      if (dim_shared(k) >= 0 && std::find(out.keys.begin(), out.keys.end(), k) == out.keys.end()) {
        out.keys.push_back(k);
      }
    }
  }
  for (Key k : out.keys) {
    local.place(k, dim_shared(k));
    out.dims.push_back(dim_shared(k));
  }
  const int shared_dim = local.size;
  for (std::size_t a = 0; a < private_keys.size(); ++a)
    local.place(private_keys[a], private_dims[a]);
  Eigen::MatrixXd Hc = Eigen::MatrixXd::Zero(local.size, local.size);
  const std::vector<int> idx = local.indices(copy.keys);
  Hc(idx, idx) += copy.information;
  add_relative_poses(relative, pair, local, Hc);
  // The Schur complement onto the shared keys.
  const int np = local.size - shared_dim;
  const Eigen::LLT<Eigen::MatrixXd> llt(Hc.bottomRightCorner(np, np));
  if (llt.info() != Eigen::Success) return out;  // not ok
  Eigen::MatrixXd W = Hc.bottomLeftCorner(np, shared_dim);
  llt.matrixL().solveInPlace(W);
  out.information = Hc.topLeftCorner(shared_dim, shared_dim);
  out.information.selfadjointView<Eigen::Lower>().rankUpdate(W.transpose(), -1.0);
  graph::copy_lower_to_upper(out.information);
  out.ok = true;
  return out;
}

// The same from a copy's predicting conditional (keys, dims, predicted
// poses, information on them; see split_conditional): its keys outside the
// bound's system conditioned on (landmarks only: dropped), each prediction
// with a relative pose mapped onto the candidate's pose (y = M da), the
// others free variables (eliminated: a free prediction adds nothing).
CopyInformation predicted_copy_information(
    const std::vector<Key>& keys, const std::vector<int>& dims, const std::vector<Key>& predicted,
    const Eigen::MatrixXd& information,
    const std::unordered_map<Key, Prediction, graph::KeyHash>& predictions,
    const std::function<int(Key)>& dim_shared) {
  CopyInformation out;
  std::vector<int> kept, free;
  int o = 0;
  for (std::size_t a = 0; a < keys.size(); ++a) {
    if (dim_shared(keys[a]) >= 0) {
      COBSP_CHECK(dim_shared(keys[a]) == dims[a], "a copy's key has its dimension in the bound");
      out.keys.push_back(keys[a]);
      out.dims.push_back(dims[a]);
      for (int i = 0; i < dims[a]; ++i) kept.push_back(o + i);
    } else {
      COBSP_CHECK(keys[a].kind() == graph::VariableKind::kLandmark,
                  "what a bound conditions a copy on is landmarks");
    }
    o += dims[a];
  }
  std::vector<const Eigen::Matrix<double, 6, 6>*> maps;
  for (std::size_t i = 0; i < predicted.size(); ++i, o += 6) {
    const auto it = predictions.find(predicted[i]);
    std::vector<int>& to = it == predictions.end() ? free : kept;
    for (int j = 0; j < 6; ++j) to.push_back(o + j);
    if (it == predictions.end()) continue;
    COBSP_CHECK(dim_shared(it->second.first) == 6, "a predicting pose is kept in the bound");
    out.keys.push_back(it->second.first);
    out.dims.push_back(6);
    maps.push_back(&it->second.M);
  }
  out.information = information(kept, kept);
  if (!free.empty()) {
    const Eigen::LLT<Eigen::MatrixXd> llt(information(free, free));
    if (llt.info() != Eigen::Success) return out;  // not ok
    Eigen::MatrixXd W = information(free, kept);
    llt.matrixL().solveInPlace(W);
    out.information.selfadjointView<Eigen::Lower>().rankUpdate(W.transpose(), -1.0);
    graph::copy_lower_to_upper(out.information);
  }
  const auto first_y = static_cast<Eigen::Index>(out.information.rows() - 6 * maps.size());
  std::vector<Eigen::Index> offsets;
  for (std::size_t i = 0; i < maps.size(); ++i) {
    offsets.push_back(first_y + static_cast<Eigen::Index>(6 * i));
  }
  map_predictions(offsets, maps, out.information, nullptr);
  out.ok = true;
  return out;
}

}  // namespace

struct CandidateEvaluator::CopyCache {
  struct Entry {
    std::once_flag once;
    CopyInformation value;
  };
  std::vector<std::vector<std::unique_ptr<Entry>>> entries;  // per robot, per candidate
};

std::shared_ptr<CandidateEvaluator::CopyCache> CandidateEvaluator::make_copy_cache(
    const std::vector<std::vector<CandidatePath>>& candidates) {
  auto cache = std::make_shared<CopyCache>();
  for (const auto& list : candidates) {
    cache->entries.emplace_back();
    for (std::size_t i = 0; i < list.size(); ++i) {
      cache->entries.back().push_back(std::make_unique<CopyCache::Entry>());
    }
  }
  return cache;
}

Result<const Eigen::MatrixXd*> CandidateEvaluator::whole_prior_information() const {
  PriorCache& cache = *prior_cache_;
  std::call_once(cache.whole_once, [&] {
    auto prior = CondensedBelief::from_marginal(prior_keys_, prior_covariance_, values_);
    if (!prior) {
      cache.whole_status = prior.status();
    } else {
      cache.whole = std::move(prior->information);
    }
  });
  if (!cache.whole_status) return cache.whole_status;
  return &cache.whole;
}

Result<CandidateEvaluator::TraceBounds> CandidateEvaluator::position_trace_bounds(
    std::size_t robot, std::size_t candidate) const {
  auto out = position_trace_lower_bound(robot, candidate);
  if (!out) return out.status();
  auto alone = solve({{robot, candidate}});
  if (!alone) return alone.status().with_context("upper bound");
  out->upper = alone->covariance.block<3, 3>(0, 0).trace();
  out->upper_condition = alone->condition;
  return out;
}

Result<CandidateEvaluator::TraceBounds> CandidateEvaluator::position_trace_lower_bound(
    std::size_t robot, std::size_t candidate) const {
  if (Status st = check_candidate(robot, candidate); !st) return st;
  TraceBounds out;  // upper not computed
  // Three or more robots: relative poses between two others' candidates
  // leave the relaxation (lower stays 0).
  const CandidatePath& own_path = candidates_[robot][candidate];
  for (std::size_t q = 0; q < candidates_.size(); ++q) {
    for (std::size_t q2 = q + 1; q2 < candidates_.size(); ++q2) {
      if (q != robot && q2 != robot && related_[q][q2]) return out;
    }
  }
  // The candidate's summary and every copy's (below), their known
  // landmarks conditioned on.
  if (Status st = summary_of(robot, candidate); !st) return st.with_context("lower bound");
  const Summary& own_summary = summary(robot, candidate);
  const Conditioned own = without_known(own_summary.boundary, own_summary.dims,
                                        own_summary.information, own_summary.new_known);
  struct Copy {
    std::size_t robot, index;
    const CandidatePath* path;
    const Summary* summary;
  };
  std::vector<Copy> copies;
  for (std::size_t q = 0; q < candidates_.size(); ++q) {
    if (q == robot) continue;
    for (std::size_t j = 0; j < candidates_[q].size(); ++j) {
      // A copy whose summary fails is left out: no combination with it can
      // be evaluated.
      if (summary_of(q, j)) copies.push_back({q, j, &candidates_[q][j], &summary(q, j)});
    }
  }
  // Layout: the current keys (every robot's state and calibration, the
  // mapped landmarks the candidate sees), its other keys, its final state
  // and calibration last. The mapped landmarks only copies see are
  // conditioned on too (known exactly: more information, still a
  // relaxation), so the system stays the candidate's size however many
  // landmarks the copies carry: the current belief's information on the
  // rest is then a sub-block of the whole belief's (computed once).
  const std::set<Key> own_keys(own.keys.begin(), own.keys.end());
  std::vector<Key> base;
  for (Key k : prior_keys_) {
    if (k.kind() != graph::VariableKind::kLandmark || own_keys.count(k)) base.push_back(k);
  }
  auto whole = whole_prior_information();
  if (!whole) return whole.status().with_context("lower bound");
  auto [layout, H] = bound_system(base, **whole, prior_offset_, own, final_keys({&own_path}),
                                  [](Key) { return true; });
  // Each copy: the information its future leaves on the current keys (and
  // on the candidate's kept poses, with relative poses between them), its
  // conditioned landmarks' rows and columns dropped (eliminating and then
  // conditioning is conditioning and then eliminating). Without relative
  // poses the same for every candidate: computed once on every current key.
  const auto prior_dim_of = [&](Key k) {
    return prior_offset_.count(k) ? graph::dim_of(k.kind()) : -1;
  };
  const auto layout_dim_of = [&](Key k) {
    const auto it = layout.at.find(k);
    return it == layout.at.end() ? -1 : it->second.second;
  };
  // A copy's relative poses with the candidate as predictions of its kept
  // poses from the candidate's (when the candidate is the first robot of
  // each and both poses are kept ones): its predicting conditional then
  // serves every candidate.
  std::set<Key> own_kept;
  for (const auto& [k, B] : summary(robot, candidate).relative_jacobians) own_kept.insert(k);
  const auto copy_predictions = [&](const CandidatePath& own_candidate, const Member& copy,
                                    const std::vector<graph::FactorPtr>& relative)
      -> std::optional<std::unordered_map<Key, Prediction, graph::KeyHash>> {
    const CandidatePath& copy_path = candidates_[copy.robot][copy.candidate];
    if (route_ != Route::kConditionals || own_candidate.robot > copy_path.robot) {
      return std::nullopt;
    }
    const graph::Values nominal = nominal_poses({&own_candidate, &copy_path}, relative);
    std::unordered_map<Key, Prediction, graph::KeyHash> out;
    const auto& copy_kept = summary(copy.robot, copy.candidate).relative_jacobians;
    for (const auto& f : relative) {
      const Key a = f->keys()[0], b = f->keys()[1];
      const bool b_kept = std::any_of(copy_kept.begin(), copy_kept.end(),
                                      [&](const auto& p) { return p.first == b; });
      if (!own_kept.count(a) || !b_kept) return std::nullopt;
      COBSP_CHECK(out.emplace(b, as_prediction(*f, nominal, kept_jacobian(copy, b))).second,
                  "one relative pose per predicted pose");
    }
    return out;
  };
  for (const Copy& c : copies) {
    const std::vector<const CandidatePath*> pair =
        own_path.robot < c.path->robot ? std::vector<const CandidatePath*>{&own_path, c.path}
                                       : std::vector<const CandidatePath*>{c.path, &own_path};
    const auto relative = future_relative_poses(pair, options_);
    const CopyInformation* info = nullptr;
    CopyInformation paired;
    const Summary& sc = *c.summary;
    if (relative.empty()) {
      CopyCache::Entry& e = *copy_cache_->entries[c.robot][c.index];
      std::call_once(e.once, [&] {
        e.value =
            copy_information(without_known(sc.boundary, sc.dims, sc.information, sc.new_known), {},
                             pair, prior_dim_of);
      });
      info = &e.value;
    } else if (const auto predictions = copy_predictions(own_path, {c.robot, c.index}, relative)) {
      // The copy's predicting conditional, computed once.
      auto conditional = conditional_of({c.robot, c.index}, 0, Poses::kPredicted);
      if (!conditional) return out;  // lower stays 0
      const Conditional& cc = **conditional;
      paired = predicted_copy_information(cc.keys, cc.dims, cc.predicted, cc.information,
                                          *predictions, layout_dim_of);
      info = &paired;
    } else {
      // The conditioned landmarks are fixed: the copy keeps its other keys
      // (known landmarks are never in the layout: they are not current).
      Conditioned kept;
      int o = 0;
      std::vector<int> idx;
      for (std::size_t a = 0; a < sc.boundary.size(); ++a) {
        const Key k = sc.boundary[a];
        if (k.kind() != graph::VariableKind::kLandmark || layout.at.count(k)) {
          kept.keys.push_back(k);
          kept.dims.push_back(sc.dims[a]);
          for (int i = 0; i < sc.dims[a]; ++i) idx.push_back(o + i);
        }
        o += sc.dims[a];
      }
      kept.information = sc.information(idx, idx);
      paired = copy_information(kept, relative, pair, layout_dim_of);
      info = &paired;
    }
    if (!info->ok) return out;  // lower stays 0
    // Its keys in this system (the conditioned landmarks left out).
    add_on_layout(layout, info->keys, info->dims, info->information, H);
  }
  const auto trace = position_trace_of_tail(std::move(H), 15);  // [x (9), c (6)]
  if (!trace) return out;                                       // lower stays 0
  out.lower = trace->first;
  out.lower_condition = trace->second;
  return out;
}

namespace {

// Calls `add(k, J)` with each relative pose's whitened Jacobian J (6 x 9)
// on robot #`robot`'s state k, for every relative pose between `path` and
// every candidate of every other robot (their poses known exactly).
void for_each_known_partner_relative_pose(
    const std::vector<std::vector<CandidatePath>>& candidates, const FutureBeliefOptions& options,
    std::size_t robot, const CandidatePath& path,
    const std::function<void(Key, const Eigen::MatrixXd&)>& add) {
  // In a combination each other robot flies one candidate, so a kept pose
  // has at most one relative pose per other robot: the sum over all their
  // candidates is at least that information.
  std::vector<Eigen::MatrixXd> J;
  for (std::size_t q = 0; q < candidates.size(); ++q) {
    if (q == robot) continue;
    for (const CandidatePath& other : candidates[q]) {
      const std::vector<const CandidatePath*> pair =
          path.robot < other.robot ? std::vector<const CandidatePath*>{&path, &other}
                                   : std::vector<const CandidatePath*>{&other, &path};
      const auto relative = future_relative_poses(pair, options);
      if (relative.empty()) continue;
      const graph::Values nominal = nominal_poses(pair, relative);
      for (const auto& f : relative) {
        (void)f->evaluate_error(nominal, &J);
        for (std::size_t a = 0; a < J.size(); ++a) {
          const Key k = f->keys()[a];
          if (k.robot() != path.robot) continue;
          f->noise().whiten(J[a]);
          add(k, J[a]);
        }
      }
    }
  }
}

// Adds to H at `layout` the information of a candidate's relative poses
// with the other robots' candidates, their poses known exactly (`poses`:
// known_partner_poses).
void add_known_partner_relative_poses(
    const std::vector<std::pair<Key, Eigen::Matrix<double, 6, 9>>>& poses, const Layout& layout,
    Eigen::MatrixXd& H) {
  const std::vector<int> pose = {0, 1, 2, 6, 7, 8};
  for (const auto& [k, J] : poses) {
    const auto it = layout.at.find(k);
    COBSP_CHECK(it != layout.at.end(),
                "a relative pose's keyframe " + k.str() + " is kept on the boundary");
    const auto [o, d] = it->second;
    const Eigen::MatrixXd Ja = d == 6 ? Eigen::MatrixXd(J(Eigen::all, pose)) : Eigen::MatrixXd(J);
    H.block(o, o, d, d).noalias() += Ja.transpose() * Ja;
  }
}

}  // namespace

const std::vector<std::pair<Key, Eigen::Matrix<double, 6, 9>>>&
CandidateEvaluator::known_partner_poses(std::size_t robot, std::size_t candidate) const {
  SummaryCache::Entry& entry = *summary_cache_->entries[robot][candidate];
  std::call_once(entry.partner_once, [&] {
    for_each_known_partner_relative_pose(
        candidates_, options_, robot, candidates_[robot][candidate],
        [&](Key k, const Eigen::MatrixXd& J) { entry.partner_poses.emplace_back(k, J); });
  });
  return entry.partner_poses;
}

Result<CandidateEvaluator::TraceBounds> CandidateEvaluator::position_trace_own_lower_bound(
    std::size_t robot, std::size_t candidate) const {
  if (Status st = check_candidate(robot, candidate); !st) return st;
  TraceBounds out;  // upper not computed
  if (Status st = summary_of(robot, candidate); !st) return st.with_context("own lower bound");
  const Summary& own_summary = summary(robot, candidate);
  const Conditioned own = without_known(own_summary.boundary, own_summary.dims,
                                        own_summary.information, own_summary.new_known);
  const CandidatePath& own_path = candidates_[robot][candidate];
  // Conditioned on: what any other robot's future could inform through the
  // belief (its current state and calibration, the landmarks its candidates
  // see). The rest of the belief is this robot's current keys and the
  // landmarks only it sees.
  std::set<Key> conditioned;
  for (std::size_t q = 0; q < candidates_.size(); ++q) {
    if (q != robot) conditioned.insert(touched_by_robot_[q].begin(), touched_by_robot_[q].end());
  }
  const std::set<Key> own_keys(own.keys.begin(), own.keys.end());
  std::vector<Key> base;
  for (Key k : prior_keys_) {
    const bool mine = k.kind() == graph::VariableKind::kLandmark ? own_keys.count(k) != 0
                                                                 : k.robot() == own_path.robot;
    if (mine && !conditioned.count(k)) base.push_back(k);
  }
  auto whole = whole_prior_information();
  if (!whole) return whole.status().with_context("own lower bound");
  auto [layout, H] = bound_system(base, **whole, prior_offset_, own, final_keys({&own_path}),
                                  [](Key k) { return k.kind() != graph::VariableKind::kLandmark; });
  add_known_partner_relative_poses(known_partner_poses(robot, candidate), layout, H);
  const auto trace = position_trace_of_tail(std::move(H), 15);  // [x (9), c (6)]
  if (!trace) return out;                                       // lower stays 0
  out.lower = trace->first;
  out.lower_condition = trace->second;
  return out;
}

Result<Eigen::Matrix<double, 15, 15>> CandidateEvaluator::current_state_information(Key x0,
                                                                                    Key c0) const {
  auto whole = whole_prior_information();
  if (!whole) return whole.status();
  const std::array<std::pair<int, int>, 2> blocks = {std::pair{prior_offset_.at(x0), 9},
                                                     std::pair{prior_offset_.at(c0), 6}};
  Eigen::Matrix<double, 15, 15> H;
  for (int a = 0, ra = 0; a < 2; ra += blocks[a++].second) {
    for (int b = 0, rb = 0; b < 2; rb += blocks[b++].second) {
      H.block(ra, rb, blocks[a].second, blocks[b].second) =
          (**whole).block(blocks[a].first, blocks[b].first, blocks[a].second, blocks[b].second);
    }
  }
  return H;
}

Result<CandidateEvaluator::TraceBounds> CandidateEvaluator::position_trace_noiseless_lower_bound(
    std::size_t robot, std::size_t candidate) const {
  if (Status st = check_candidate(robot, candidate); !st) return st;
  TraceBounds out;  // upper not computed
  const CandidatePath& path = candidates_[robot][candidate];
  const estimation::RobotOptions& o = robots_.at(path.robot);
  const auto k0 = static_cast<std::uint64_t>(path.first_keyframe);
  const Key x0 = Key::nav_state(path.robot, k0), c0 = Key::calibration(path.robot, k0);
  const auto& calibration = values_.get<geometry::ImuCalibration>(c0);
  auto phi = noiseless_state_jacobians(path, values_.get<NavState>(x0), calibration, o.imu);
  if (!phi) return phi.status().with_context("noiseless lower bound");
  auto prior = current_state_information(x0, c0);
  if (!prior) return prior.status().with_context("noiseless lower bound");
  Eigen::Matrix<double, 15, 15> H = *prior;
  // Each expected observation, its landmark known: its whitened Jacobian on
  // x_k, through x_k's dependence on [x_0, c_0].
  const auto pixel = graph::NoiseModel::isotropic(2, o.pixel_sigma);
  const ExpectedObservations& seen = observations_[robot][candidate];
  for (std::size_t k = 1; k < path.keyframes.size(); ++k) {
    for (const auto& [id, uv] : seen[k]) {
      const Key l = Key::landmark(id);
      const PlanningLandmark& lm = options_.landmarks.at(id);
      const Eigen::Vector3d p_W =
          observes_current(lm, l, values_) ? values_.get<graph::Point3>(l).p_W : lm.p_W;
      auto lin = graph::ProjectionFactor::linearize(o.camera, uv, path.keyframes[k].x, p_W);
      pixel.whiten(lin.J_x);
      const Eigen::Matrix<double, 2, 15> A = lin.J_x * (*phi)[k];
      H.noalias() += A.transpose() * A;
    }
  }
  for (const auto& [k, Jk] : known_partner_poses(robot, candidate)) {
    const Eigen::Matrix<double, 6, 15> A = Jk * (*phi)[k.index() - k0];
    H.noalias() += A.transpose() * A;
  }
  // The final position's covariance: S H^-1 S^T, S the position rows of
  // d x_K / d [x_0, c_0].
  const Eigen::Matrix<double, 15, 3> St = phi->back().topRows<3>().transpose();
  Eigen::Matrix3d position;
  double condition = 0;
  if (graph::dense_kernels().projected_inverse(15, H.data(), 15, 3, St.data(), position.data(),
                                               &condition) == 0) {
    return out;  // lower stays 0
  }
  out.lower = position.trace();
  out.lower_condition = condition;
  return out;
}

Result<std::shared_ptr<const FutureFactors>> CandidateEvaluator::kept_future_of(
    std::size_t robot, std::size_t candidate) const {
  SummaryCache::Entry& entry = *summary_cache_->entries[robot][candidate];
  {
    const std::lock_guard<std::mutex> lock(entry.future_mutex);
    if (entry.future) return entry.future;
  }
  auto made = future_of(robot, candidate);
  if (!made) return made.status();
  const std::lock_guard<std::mutex> lock(entry.future_mutex);
  if (!entry.future_taken && !entry.future) entry.future = *made;
  return made;
}

namespace {
// Rows on a state x_k (9 columns) as rows on its chain variable [x_k, c_k]:
// no more than 9 (their Householder R where there are more), zero on c_k.
Eigen::MatrixXd on_state_variable(Eigen::MatrixXd rows) {
  if (rows.rows() > 9) {
    graph::householder_triangularise(rows);
    rows.conservativeResize(9, 9);
  }
  Eigen::MatrixXd padded = Eigen::MatrixXd::Zero(rows.rows(), 15);
  padded.leftCols(9) = rows;
  return padded;
}
}  // namespace

Result<CandidateEvaluator::TraceBounds> CandidateEvaluator::position_trace_known_map_lower_bound(
    std::size_t robot, std::size_t candidate) const {
  if (Status st = check_candidate(robot, candidate); !st) return st;
  TraceBounds out;  // upper not computed
  const auto context = [](const Status& st) { return st.with_context("known-map lower bound"); };
  auto kept = kept_future_of(robot, candidate);
  if (!kept) return context(kept.status());
  const std::shared_ptr<const FutureFactors> future = std::move(*kept);
  const CandidatePath& path = candidates_[robot][candidate];
  const auto k0 = static_cast<std::uint64_t>(path.first_keyframe);
  const std::size_t K = path.keyframes.size() - 1;
  auto prior =
      current_state_information(Key::nav_state(path.robot, k0), Key::calibration(path.robot, k0));
  if (!prior) return context(prior.status());
  const Eigen::LLT<Eigen::Matrix<double, 15, 15>> prior_root(*prior);
  if (prior_root.info() != Eigen::Success) return out;  // lower stays 0
  // Variable k: [x_k, c_k], eliminated in keyframe order (the last kept).
  graph::SqrtEliminator<double> chain(std::vector<int>(K + 1, 15));
  if (Status st = chain.add({0}, prior_root.matrixU().toDenseMatrix()); !st) return context(st);
  graph::Values values = future->nominal;
  for (Key k : future->touched_current) values.insert_or_assign(k, values_.at(k));
  // Each keyframe's rows on x_k alone (its landmarks known): its
  // observations' and relative poses' whitened Jacobians, each keyframe's
  // block sized once (counted first) and filled in factor order.
  const auto& partner_poses = known_partner_poses(robot, candidate);
  std::vector<Eigen::Index> filled(K + 1, 0);
  const auto at = [&](std::uint64_t index) { return static_cast<std::size_t>(index - k0); };
  for (const auto& f : future->factors) {
    if (dynamic_cast<const graph::ProjectionFactor*>(f.get()) != nullptr) {
      filled[at(f->keys()[0].index())] += f->residual_dim();
    }
  }
  for (const auto& [k, J] : partner_poses) filled[at(k.index())] += J.rows();
  std::vector<Eigen::MatrixXd> on_state(K + 1);
  for (std::size_t k = 0; k <= K; ++k) {
    on_state[k].resize(filled[k], 9);
    filled[k] = 0;
  }
  const auto append = [&](std::uint64_t index, const auto& J) {
    const std::size_t k = at(index);
    on_state[k].middleRows(filled[k], J.rows()) = J;
    filled[k] += J.rows();
  };
  for (const auto& f : future->factors) {
    if (dynamic_cast<const graph::LandmarkPriorFactor*>(f.get()) != nullptr) continue;
    const std::vector<Key>& keys = f->keys();
    if (const auto* projection = dynamic_cast<const graph::ProjectionFactor*>(f.get())) {
      // Its whitened rows on the state alone (fixed size: thousands of them).
      auto lin = projection->linearize(values.get<NavState>(keys[0]),
                                       values.get<graph::Point3>(keys[1]).p_W);
      projection->noise().whiten(lin.J_x);
      append(keys[0].index(), lin.J_x);
      continue;
    }
    const auto* imu = dynamic_cast<const graph::CombinedImuFactor*>(f.get());
    COBSP_CHECK(imu != nullptr,
                "a single candidate's future factors are IMU, projections, landmark priors");
    const Eigen::Matrix<double, 15, 30> J = whitened_imu_jacobian(*imu, values);
    // Keys [x_i, x_j, c_i, c_j]: columns regrouped as [x_i, c_i, x_j, c_j].
    Eigen::MatrixXd rows(J.rows(), 30);
    rows << J.middleCols(0, 9), J.middleCols(18, 6), J.middleCols(9, 9), J.middleCols(24, 6);
    const auto i = static_cast<int>(keys[0].index() - k0);
    if (Status st = chain.add({i, i + 1}, std::move(rows)); !st) return context(st);
  }
  for (const auto& [k, J] : partner_poses) append(k.index(), J);
  for (std::size_t k = 1; k <= K; ++k) {
    COBSP_CHECK(filled[k] == on_state[k].rows(), "a keyframe's rows on its state are all filled");
    if (on_state[k].rows() == 0) continue;
    if (Status st = chain.add({static_cast<int>(k)}, on_state_variable(std::move(on_state[k])));
        !st) {
      return context(st);
    }
  }
  for (std::size_t k = 0; k < K; ++k) {
    const std::string name = "future state " + Key::nav_state(path.robot, k0 + k).str() + " with " +
                             Key::calibration(path.robot, k0 + k).str();
    if (Status st = chain.eliminate_next(name); !st) return context(st);
  }
  auto information = chain.information_on({static_cast<int>(K)});
  if (!information) return context(information.status());
  const auto trace = position_trace_of_tail(std::move(*information), 15);  // [x_K (9), c_K (6)]
  if (!trace) return out;                                                  // lower stays 0
  out.lower = trace->first;
  out.lower_condition = trace->second;
  return out;
}

CandidateEvaluator::KnownSplit CandidateEvaluator::split_known(
    const std::vector<Member>& chosen) const {
  // Known landmarks a single chosen candidate sees are private to it: they
  // enter already eliminated with their priors (the same algebra in another
  // order, on a smaller combination): in advance when none of its known
  // landmarks is shared (its reduced summary), else per combination. Only
  // the shared ones stay in the combination, with their priors added once.
  std::map<std::uint64_t, int> seen_by;
  for (const Member& m : chosen) {
    for (std::uint64_t id : summary(m.robot, m.candidate).new_known) ++seen_by[id];
  }
  KnownSplit out;
  out.private_known.resize(chosen.size());
  out.variant.resize(chosen.size(), 0);
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    const Summary& s = summary(chosen[r].robot, chosen[r].candidate);
    for (std::uint64_t id : s.new_known) {
      if (seen_by.at(id) == 1) {
        out.private_known[r].push_back(Key::landmark(id));
      } else {
        out.shared.insert(id);
      }
    }
    if (out.private_known[r].empty()) continue;
    out.variant[r] = out.private_known[r].size() == s.new_known.size() ? 1 : 2;
  }
  return out;
}

Result<std::vector<CandidateEvaluator::MemberSummary>> CandidateEvaluator::member_summaries(
    const std::vector<Member>& chosen, const KnownSplit& split) const {
  std::vector<MemberSummary> out(chosen.size());
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    const Summary& s = summary(chosen[r].robot, chosen[r].candidate);
    MemberSummary& m = out[r];
    if (split.variant[r] == 1) {
      if (Status st = reduced_summary_of(chosen[r].robot, chosen[r].candidate); !st) return st;
      m.boundary = &s.reduced_boundary;
      m.dims = &s.reduced_dims;
      m.information = &s.reduced_information;
    } else if (split.variant[r] == 2) {
      auto reduced =
          eliminate_known(s.boundary, s.dims, s.information, split.private_known[r], options_);
      if (!reduced) return reduced.status().with_context("evaluator");
      m.own_boundary = std::move(reduced->keys);
      m.own_dims = std::move(reduced->dims);
      m.own_information = std::move(reduced->information);
      m.boundary = &m.own_boundary;
      m.dims = &m.own_dims;
      m.information = &m.own_information;
    } else {
      m.boundary = &s.boundary;
      m.dims = &s.dims;
      m.information = &s.information;
    }
  }
  return out;
}

void CandidateEvaluator::prior_keys_of(const std::vector<const std::vector<Key>*>& keys_of,
                                       std::vector<Key>& base, std::vector<Key>& rest) const {
  // The current belief on a combination's current keys: every robot's state
  // and calibration (correlated through the past) and the mapped landmarks
  // its candidates see, as [base, rest] for the prior's block inversion.
  // The base: the chosen candidate's current keys that cover most of them.
  std::vector<std::set<Key>> own(keys_of.size());
  for (std::size_t r = 0; r < keys_of.size(); ++r) {
    own[r].insert(keys_of[r]->begin(), keys_of[r]->end());
  }
  std::size_t base_robot = 0;
  int base_dim = -1;
  for (std::size_t r = 0; r < keys_of.size(); ++r) {
    std::vector<Key> keys;
    int d = 0;
    for (Key k : prior_keys_) {
      if (k.kind() != graph::VariableKind::kLandmark || own[r].count(k)) {
        keys.push_back(k);
        d += graph::dim_of(k.kind());
      }
    }
    if (d > base_dim) {
      base = std::move(keys);
      base_robot = r;
      base_dim = d;
    }
  }
  rest.clear();
  for (Key k : prior_keys_) {
    if (k.kind() != graph::VariableKind::kLandmark || own[base_robot].count(k)) continue;
    for (std::size_t r = 0; r < keys_of.size(); ++r) {
      if (own[r].count(k)) {
        rest.push_back(k);
        break;
      }
    }
  }
}

Result<CombinationCovariance> CandidateEvaluator::solve(const std::vector<Member>& chosen) const {
  for (const Member& m : chosen) {
    if (Status st = summary_of(m.robot, m.candidate); !st) return st;
  }
  const KnownSplit split = split_known(chosen);
  if (route_ == Route::kConditionals) {
    if (auto by_conditionals = solve_by_conditionals(chosen, split)) {
      return std::move(*by_conditionals);
    }
  }
  auto members = member_summaries(chosen, split);
  if (!members) return members.status();
  return solve_whole(chosen, *members, split.shared);
}

Result<const CandidateEvaluator::Conditional*> CandidateEvaluator::conditional_of(
    const Member& m, int variant, Poses poses) const {
  COBSP_CHECK(variant == 0 || variant == 1,
              "a cached conditional is of a summary or its reduction");
  const Summary& s = summary(m.robot, m.candidate);
  auto& e = conditional_cache_->entries[m.robot][m.candidate][static_cast<std::size_t>(variant)]
                                       [static_cast<std::size_t>(poses)];
  std::call_once(e.once, [&] {
    if (variant == 1) {
      if (Status st = reduced_summary_of(m.robot, m.candidate); !st) {
        e.status = st;
        return;
      }
    }
    std::vector<std::pair<Key, Eigen::Matrix<double, 6, 6>>> eliminated;
    if (poses != Poses::kKept) eliminated = s.relative_jacobians;
    const bool predicted = poses == Poses::kPredicted;
    const std::vector<Key> finals = final_keys({&candidates_[m.robot][m.candidate]});
    auto parts =
        variant == 0
            ? split_conditional(s.boundary, s.dims, s.information, finals, eliminated, predicted)
            : split_conditional(s.reduced_boundary, s.reduced_dims, s.reduced_information, finals,
                                eliminated, predicted);
    if (!parts) {
      e.status = parts.status();
      return;
    }
    Conditional& c = e.value;
    c.keys = std::move(parts->keys);
    c.dims = std::move(parts->dims);
    if (predicted) {
      for (const auto& p : eliminated) c.predicted.push_back(p.first);
    }
    c.information = std::move(parts->information);
    c.gain = std::move(parts->gain);
    c.noise = parts->noise;
    c.condition = parts->condition;
  });
  if (!e.status) return e.status;
  return &e.value;
}

Result<CandidateEvaluator::Conditional> CandidateEvaluator::with_known_eliminated(
    const Conditional& c, const std::vector<Key>& known) const {
  auto reduced = eliminate_known(c.keys, c.dims, c.information, known, options_, &c.gain, &c.noise);
  if (!reduced) return reduced.status();
  Conditional out;
  out.keys = std::move(reduced->keys);
  out.dims = std::move(reduced->dims);
  out.predicted = c.predicted;
  out.information = std::move(reduced->information);
  out.gain = std::move(reduced->gain);
  out.noise = reduced->noise;
  out.condition = c.condition;
  return out;
}

const Eigen::Matrix<double, 6, 6>& CandidateEvaluator::kept_jacobian(const Member& m,
                                                                     Key pose) const {
  const auto& jacobians = summary(m.robot, m.candidate).relative_jacobians;
  const auto it = std::find_if(jacobians.begin(), jacobians.end(),
                               [&](const auto& p) { return p.first == pose; });
  COBSP_CHECK(it != jacobians.end(),
              "a kept pose " + pose.str() + " has its relative-pose Jacobian");
  return it->second;
}

std::optional<CombinationCovariance> CandidateEvaluator::solve_by_conditionals(
    const std::vector<Member>& chosen, const KnownSplit& split) const {
  std::vector<const CandidatePath*> paths;
  for (const Member& m : chosen) paths.push_back(&candidates_[m.robot][m.candidate]);
  // The first member keeps its poses; every other member's kept poses are
  // predicted from them. Each relative pose must join the first member's
  // kept pose (keys()[0]: robot order) and another's kept pose.
  const std::uint32_t first_robot = paths.front()->robot;
  std::vector<std::set<Key>> kept_of(chosen.size());
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    for (const auto& [k, B] : summary(chosen[r].robot, chosen[r].candidate).relative_jacobians) {
      kept_of[r].insert(k);
    }
  }
  const auto member_of = [&](std::uint32_t robot) {
    for (std::size_t r = 0; r < paths.size(); ++r) {
      if (paths[r]->robot == robot) return r;
    }
    return paths.size();
  };
  // Each other member's predicted poses -> (the first member's pose, M).
  std::unordered_map<Key, Prediction, graph::KeyHash> predictions;
  const auto relative = future_relative_poses(paths, options_);
  if (!relative.empty()) {
    const graph::Values nominal = nominal_poses(paths, relative);
    for (const auto& f : relative) {
      const Key a = f->keys()[0], b = f->keys()[1];
      const std::size_t rb = member_of(b.robot());
      if (a.robot() != first_robot || rb >= paths.size() || !kept_of[0].count(a) ||
          !kept_of[rb].count(b)) {
        return std::nullopt;
      }
      COBSP_CHECK(
          predictions.emplace(b, as_prediction(*f, nominal, kept_jacobian(chosen[rb], b))).second,
          "one relative pose per predicted pose");
    }
  }
  // The members' conditionals: cached, or (some known landmarks shared)
  // the cached one with the others eliminated.
  std::vector<Conditional> partly(chosen.size());
  std::vector<const Conditional*> conditional(chosen.size());
  std::vector<const std::vector<Key>*> keys_of(chosen.size());
  double condition = 0;
  // The first member keeps its poses where some relative pose joins them,
  // another member predicts its poses where some of it does; else they
  // are eliminated with the rest of the future.
  std::vector<bool> related(chosen.size(), false);
  for (const auto& [b, p] : predictions) {
    related[0] = true;
    related[member_of(b.robot())] = true;
  }
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    const Poses poses = !related[r] ? Poses::kEliminated
                        : r == 0    ? Poses::kKept
                                    : Poses::kPredicted;
    auto c = conditional_of(chosen[r], split.variant[r] == 1 ? 1 : 0, poses);
    if (!c) return std::nullopt;
    conditional[r] = *c;
    if (split.variant[r] == 2) {
      auto reduced = with_known_eliminated(**c, split.private_known[r]);
      if (!reduced) return std::nullopt;
      partly[r] = std::move(*reduced);
      conditional[r] = &partly[r];
    }
    keys_of[r] = &conditional[r]->keys;
    condition = std::max(condition, conditional[r]->condition);
  }
  // The system: the current keys, then the members' other keys (the first
  // member's kept poses, the shared known landmarks), then one free
  // variable per prediction without a relative pose here.
  std::vector<Key> base, rest;
  prior_keys_of(keys_of, base, rest);
  Layout layout;
  for (Key k : base) layout.place(k, graph::dim_of(k.kind()));
  for (Key k : rest) layout.place(k, graph::dim_of(k.kind()));
  const int prior_dim = layout.size;
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    for (std::size_t a = 0; a < conditional[r]->keys.size(); ++a) {
      layout.place(conditional[r]->keys[a], conditional[r]->dims[a]);
    }
  }
  // Where each member's z lands, and the maps of its predictions.
  std::vector<std::vector<int>> to(chosen.size());
  std::vector<std::vector<const Eigen::Matrix<double, 6, 6>*>> maps(chosen.size());
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    to[r] = layout.indices(conditional[r]->keys);
    for (Key b : conditional[r]->predicted) {
      const auto it = predictions.find(b);
      int o = 0;
      if (it != predictions.end()) {
        o = layout.at.at(it->second.first).first;
        maps[r].push_back(&it->second.M);
      } else {
        o = layout.size;
        layout.size += 6;
        maps[r].push_back(nullptr);
      }
      for (int i = 0; i < 6; ++i) to[r].push_back(o + i);
    }
  }
  const int dim = layout.size;
  const auto nf = static_cast<Eigen::Index>(15 * chosen.size());
  // The system's lower triangle (all the kernel reads), in a workspace of
  // this thread's: a decision assembles hundreds of them, and each one
  // anew cost an allocation and its first-touch page faults (it keeps the
  // largest system's memory, a few MiB late in a flight).
  thread_local Eigen::MatrixXd workspace;
  if (workspace.rows() < dim) workspace.resize(dim, dim);
  auto H = workspace.topLeftCorner(dim, dim);
  for (int j = 0; j < dim; ++j) {  // the prior's block is written whole below
    const int from = std::max(j, j < prior_dim ? prior_dim : 0);
    H.col(j).segment(from, dim - from).setZero();
  }
  Eigen::MatrixXd Gt = Eigen::MatrixXd::Zero(dim, nf);  // the gains, transposed, on the system
  if (Status s = prior_information(base, rest, H.topLeftCorner(prior_dim, prior_dim)); !s) {
    return std::nullopt;
  }
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    const Conditional& c = *conditional[r];
    // z = T x on the system's variables: each prediction with a relative
    // pose mapped (y = M da).
    const graph::IndexRuns at(to[r]);
    const graph::IndexRuns gain_cols =
        graph::IndexRuns::stretch(15 * static_cast<Eigen::Index>(r), 15);
    if (std::none_of(maps[r].begin(), maps[r].end(), [](const auto* M) { return M != nullptr; })) {
      graph::add_lower_at(at, c.information, H);
      graph::add_at(at, gain_cols, c.gain.transpose(), Gt);
      continue;
    }
    const auto z_pred = static_cast<Eigen::Index>(c.information.rows() - 6 * c.predicted.size());
    std::vector<Eigen::Index> offsets;
    for (std::size_t i = 0; i < maps[r].size(); ++i) {
      offsets.push_back(z_pred + static_cast<Eigen::Index>(6 * i));
    }
    Eigen::MatrixXd I = c.information;
    Eigen::MatrixXd G = c.gain;
    map_predictions(offsets, maps[r], I, &G);
    graph::add_lower_at(at, I, H);
    graph::add_at(at, gain_cols, G.transpose(), Gt);
  }
  for (std::uint64_t id : split.shared) {
    const int o = layout.at.at(Key::landmark(id)).first;
    const double sigma = options_.landmarks.at(id).prior_sigma;
    H.block<3, 3>(o, o).diagonal().array() += 1.0 / (sigma * sigma);
  }
  // Jacobi-scaled: s H s = L L^T, so G Cov G^T = C^T C with C = L^-1 s G^T
  // (the dispatched dense kernel).
  CombinationCovariance out;
  out.covariance.resize(nf, nf);
  double system_condition = 0;
  if (graph::dense_kernels().projected_inverse(dim, H.data(), static_cast<int>(H.outerStride()),
                                               static_cast<int>(nf), Gt.data(),
                                               out.covariance.data(), &system_condition) == 0) {
    return std::nullopt;
  }
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    out.covariance.block<15, 15>(15 * static_cast<Eigen::Index>(r),
                                 15 * static_cast<Eigen::Index>(r)) += conditional[r]->noise;
  }
  out.condition = std::max(condition, system_condition);
  out.conditional = true;
  return out;
}

Result<CombinationCovariance> CandidateEvaluator::solve_whole(
    const std::vector<Member>& chosen, const std::vector<MemberSummary>& members,
    const std::set<std::uint64_t>& new_known) const {
  std::vector<const CandidatePath*> paths;
  for (const Member& m : chosen) paths.push_back(&candidates_[m.robot][m.candidate]);
  std::vector<const std::vector<Key>*> boundary(chosen.size());
  std::vector<const std::vector<int>*> dims(chosen.size());
  std::vector<const Eigen::MatrixXd*> information(chosen.size());
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    boundary[r] = members[r].boundary;
    dims[r] = members[r].dims;
    information[r] = members[r].information;
  }
  std::vector<Key> base, rest;
  std::vector<const std::vector<Key>*> keys_of;
  for (const MemberSummary& m : members) keys_of.push_back(m.boundary);
  prior_keys_of(keys_of, base, rest);
  Layout layout;
  for (Key k : base) layout.place(k, graph::dim_of(k.kind()));
  for (Key k : rest) layout.place(k, graph::dim_of(k.kind()));
  const int prior_dim = layout.size;
  // Then the candidates' other boundary keys, and the final keys last:
  // their covariance is then the inverse of the factor's last block (no
  // solve with the whole factor).
  const std::vector<Key> targets = final_keys(paths);
  const std::set<Key> is_target(targets.begin(), targets.end());
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    for (std::size_t a = 0; a < boundary[r]->size(); ++a) {
      const Key k = (*boundary[r])[a];
      if (!is_target.count(k)) layout.place(k, (*dims[r])[a]);
    }
  }
  const int target_begin = layout.size;
  for (Key k : targets) layout.place(k, graph::dim_of(k.kind()));
  const int dim = layout.size;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
  if (Status s = prior_information(base, rest, H.topLeftCorner(prior_dim, prior_dim)); !s) {
    return s.with_context("evaluator");
  }
  for (std::size_t r = 0; r < chosen.size(); ++r) {
    const std::vector<int> idx = layout.indices(*boundary[r]);
    H(idx, idx) += *information[r];
  }
  for (std::uint64_t id : new_known) {
    const int o = layout.at.at(Key::landmark(id)).first;
    const double sigma = options_.landmarks.at(id).prior_sigma;
    H.block<3, 3>(o, o).diagonal().array() += 1.0 / (sigma * sigma);
  }
  add_relative_poses(future_relative_poses(paths, options_), paths, layout, H);
  // Jacobi-scaled Cholesky, as future_covariance.
  const Eigen::VectorXd sc = H.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::LLT<Eigen::MatrixXd> llt(sc.asDiagonal() * H * sc.asDiagonal());
  if (llt.info() != Eigen::Success) {
    // Which part is indefinite (only on failure: eigenvalues of each part,
    // scaled as the whole): the current belief's information, or a
    // candidate's summary.
    const auto smallest = [&](const Eigen::MatrixXd& part, const std::vector<int>& idx) {
      const Eigen::VectorXd s = sc(idx);
      return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(s.asDiagonal() * part * s.asDiagonal(),
                                                            Eigen::EigenvaluesOnly)
          .eigenvalues()(0);
    };
    std::vector<int> all(static_cast<std::size_t>(dim));
    std::iota(all.begin(), all.end(), 0);
    const std::vector<int> prior_rows(all.begin(), all.begin() + prior_dim);
    Eigen::MatrixXd prior(prior_dim, prior_dim);  // as added above (the same cached numbers)
    const Status prior_ok = prior_information(base, rest, prior);
    std::ostringstream why;
    why.precision(3);
    why << "evaluator: the future information matrix is not positive definite (smallest "
           "eigenvalue, Jacobi-scaled: "
        << smallest(H, all) << " of " << dim << " dimensions; the current belief's information ";
    if (prior_ok) {
      why << smallest(prior, prior_rows);
    } else {
      why << "not available (" << prior_ok.message() << ")";
    }
    for (std::size_t r = 0; r < chosen.size(); ++r) {
      why << "; robot #" << chosen[r].robot << " candidate " << chosen[r].candidate << "'s summary "
          << smallest(*information[r], layout.indices(*boundary[r]));
    }
    why << ")";
    return invalid_argument(why.str());
  }
  // A = L L^T with the targets last: their marginal information is
  // L_tt L_tt^T, so their covariance is L_tt^-T L_tt^-1 (scaled back).
  const int nt = dim - target_begin;
  const Eigen::MatrixXd L_tt = llt.matrixLLT().bottomRightCorner(nt, nt);
  const Eigen::MatrixXd Li =
      L_tt.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(nt, nt));
  const Eigen::VectorXd st = sc.tail(nt);
  Eigen::MatrixXd out = st.asDiagonal() * (Li.transpose() * Li) * st.asDiagonal();
  return CombinationCovariance{0.5 * (out + out.transpose()), 1.0 / llt.rcond()};
}

}  // namespace cobsp::planning
