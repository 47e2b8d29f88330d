#include "planning/candidate_evaluator.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <set>
#include <unordered_map>

#include "graph/batch_solver.hpp"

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

Result<Eigen::MatrixXd> naive_final_covariance(
    const graph::FactorGraph& graph, const graph::Values& current,
    const std::vector<const CandidatePath*>& paths,
    const std::map<std::uint32_t, estimation::RobotOptions>& robots,
    const FutureBeliefOptions& options) {
  if (Status s = options.validate(); !s) return s;
  const FutureFactors future = future_factors(paths, robots, current, options);
  graph::FactorGraph full = graph;
  for (const auto& f : future.factors) full.add(f);
  graph::Values values = current;
  for (const auto& [k, v] : future.nominal) values.insert_or_assign(k, v);
  auto marginals = graph::Marginals::compute(full, values);
  if (!marginals) return marginals.status().with_context("naive evaluation");
  return marginals->joint(final_keys(paths));
}

namespace {

// A dense information matrix over a growing and shrinking set of variables,
// each with its current dimension (a future state kept for relative poses
// keeps only its pose: kPoseComponents). Stored in a buffer with room to
// grow; eliminations compact it in place (no copies of the matrix).
class Frontier {
 public:
  Frontier() = default;
  Frontier(const std::vector<Key>& keys, const std::vector<int>& dims,
           const Eigen::MatrixXd& information) {
    for (std::size_t i = 0; i < keys.size(); ++i) append(keys[i], dims[i]);
    buffer_.topLeftCorner(n_, n_) = information;
  }
  void add_to_diagonal(Key k, double value) {
    const int o = offset(k);
    for (int i = 0; i < dims_[index_.at(k)]; ++i) buffer_(o + i, o + i) += value;
  }
  int offset(Key k) const {
    const auto it = index_.find(k);
    return it == index_.end() ? -1 : offsets_[it->second];
  }
  int add(Key k) {
    if (const int o = offset(k); o >= 0) return o;
    return append(k, graph::dim_of(k.kind()));
  }
  Status add_factor(const graph::Factor& f, const graph::Values& values) {
    (void)f.evaluate_error(values, &jacobians_);
    // The blocks side by side, whitened and multiplied at once (one product
    // of the factor's whole Jacobian instead of one per pair of blocks).
    Eigen::Index cols = 0;
    for (const Eigen::MatrixXd& J : jacobians_) cols += J.cols();
    stacked_.resize(jacobians_.front().rows(), cols);
    at_.clear();
    cols = 0;
    for (std::size_t a = 0; a < jacobians_.size(); ++a) {
      const Key k = f.keys()[a];
      if (!jacobians_[a].allFinite()) {
        return invalid_argument("future factor on " + k.str() + " has a non-finite Jacobian");
      }
      const int o = add(k);
      COBSP_CHECK(dims_[index_.at(k)] == jacobians_[a].cols(), "a factor on a whole variable");
      at_.push_back(o);
      stacked_.middleCols(cols, jacobians_[a].cols()) = jacobians_[a];
      cols += jacobians_[a].cols();
    }
    f.noise().whiten(stacked_);
    product_.noalias() = stacked_.transpose() * stacked_;
    Eigen::Index ca = 0;
    for (std::size_t a = 0; a < jacobians_.size(); ++a) {
      Eigen::Index cb = 0;
      for (std::size_t b = 0; b < jacobians_.size(); ++b) {
        buffer_.block(at_[a], at_[b], jacobians_[a].cols(), jacobians_[b].cols()) +=
            product_.block(ca, cb, jacobians_[a].cols(), jacobians_[b].cols());
        cb += jacobians_[b].cols();
      }
      ca += jacobians_[a].cols();
    }
    return Status::ok();
  }
  // Schur complement: eliminates `keys` (whole) and the velocity of the
  // (9-dimensional) states `velocity_of`, which keep their pose (relative
  // poses do not touch the velocity).
  Status eliminate(const std::vector<Key>& keys, const std::vector<Key>& velocity_of = {}) {
    std::vector<char> out(static_cast<std::size_t>(n_), 0);
    for (Key k : keys) {
      const int o = offset(k);
      COBSP_CHECK(o >= 0, "an eliminated key is in the frontier");
      std::fill_n(out.begin() + o, dims_[index_.at(k)], 1);
    }
    for (Key k : velocity_of) {
      const int o = offset(k);
      COBSP_CHECK(o >= 0 && dims_[index_.at(k)] == 9, "a whole future state in the frontier");
      std::fill_n(out.begin() + o + 3, 3, 1);  // tangent [dp, dv, dtheta]
    }
    return schur(out, keys.empty() ? velocity_of.front() : keys.front());
  }
  // Adds another frontier's information (its keys whole, added if absent).
  void add_information(const Frontier& other) {
    std::vector<int> at;
    for (std::size_t a = 0; a < other.keys_.size(); ++a) {
      const Key k = other.keys_[a];
      int o = offset(k);
      if (o < 0) o = append(k, other.dims_[a]);
      COBSP_CHECK(dims_[index_.at(k)] == other.dims_[a], "frontiers agree on a key's dimension");
      at.push_back(o);
    }
    for (std::size_t a = 0; a < at.size(); ++a) {
      for (std::size_t b = 0; b < at.size(); ++b) {
        buffer_.block(at[a], at[b], other.dims_[a], other.dims_[b]) += other.buffer_.block(
            other.offsets_[a], other.offsets_[b], other.dims_[a], other.dims_[b]);
      }
    }
  }
  const std::vector<Key>& keys() const { return keys_; }
  const std::vector<int>& dims() const { return dims_; }
  Eigen::MatrixXd information() const { return buffer_.topLeftCorner(n_, n_); }

 private:
  int append(Key k, int d) {
    if (n_ + d > buffer_.rows()) {
      const Eigen::Index cap = std::max<Eigen::Index>(2 * buffer_.rows(), n_ + d + 64);
      Eigen::MatrixXd grown(cap, cap);  // only the top-left n_ x n_ is read
      grown.topLeftCorner(n_, n_) = buffer_.topLeftCorner(n_, n_);
      buffer_.swap(grown);
    }
    buffer_.block(n_, 0, d, n_ + d).setZero();
    buffer_.block(0, n_, n_, d).setZero();
    index_[k] = static_cast<int>(keys_.size());
    keys_.push_back(k);
    dims_.push_back(d);
    offsets_.push_back(n_);
    n_ += d;
    return n_ - d;
  }
  // Eliminates the rows and columns marked in `out`, in place.
  Status schur(const std::vector<char>& out, Key named) {
    std::vector<int> drop, keep;
    for (int i = 0; i < n_; ++i) (out[static_cast<std::size_t>(i)] ? drop : keep).push_back(i);
    const Eigen::MatrixXd Hbb = buffer_(drop, drop);
    const Eigen::LLT<Eigen::MatrixXd> llt(Hbb);
    if (llt.info() != Eigen::Success) {
      return invalid_argument("future state " + named.str() + " is not determined by its factors");
    }
    const Eigen::MatrixXd W = llt.matrixL().solve(Eigen::MatrixXd(buffer_(drop, keep)));
    // Compact the kept rows and columns to the top left: every target
    // index is at most its source, and entries are read before written.
    const int m = static_cast<int>(keep.size());
    for (int jj = 0; jj < m; ++jj) {
      const int j = keep[static_cast<std::size_t>(jj)];
      for (int ii = jj; ii < m; ++ii)
        buffer_(ii, jj) = buffer_(keep[static_cast<std::size_t>(ii)], j);
    }
    auto kept = buffer_.topLeftCorner(m, m);
    kept.selfadjointView<Eigen::Lower>().rankUpdate(W.transpose(), -1.0);
    kept.triangularView<Eigen::StrictlyUpper>() = kept.transpose();
    // Bookkeeping: each key keeps its components that were not marked.
    std::vector<Key> keys;
    std::vector<int> dims;
    for (std::size_t a = 0; a < keys_.size(); ++a) {
      const int d = static_cast<int>(
          std::count(out.begin() + offsets_[a], out.begin() + offsets_[a] + dims_[a], 0));
      if (d > 0) {
        keys.push_back(keys_[a]);
        dims.push_back(d);
      }
    }
    keys_.clear();
    dims_.clear();
    offsets_.clear();
    index_.clear();
    n_ = 0;
    for (std::size_t a = 0; a < keys.size(); ++a) {
      index_[keys[a]] = static_cast<int>(a);
      keys_.push_back(keys[a]);
      dims_.push_back(dims[a]);
      offsets_.push_back(n_);
      n_ += dims[a];
    }
    COBSP_CHECK(n_ == m, "frontier bookkeeping after an elimination");
    return Status::ok();
  }

  std::vector<Key> keys_;
  std::vector<int> dims_, offsets_;
  std::unordered_map<Key, int, graph::KeyHash> index_;
  Eigen::MatrixXd buffer_;  // the information is its top-left n_ x n_
  int n_ = 0;
  std::vector<Eigen::MatrixXd> jacobians_;  // scratch of add_factor
  Eigen::MatrixXd stacked_, product_;
  std::vector<int> at_;
};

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

}  // namespace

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
  // Each keyframe's IMU factor first (the gaps below take it alone).
  for (std::size_t j = 1; j <= K; ++j) {
    const auto imu = std::find_if(at[j].begin(), at[j].end(), [](const graph::Factor* f) {
      return dynamic_cast<const graph::CombinedImuFactor*>(f) != nullptr;
    });
    COBSP_CHECK(imu != at[j].end(), "every future keyframe has its IMU factor");
    std::rotate(at[j].begin(), imu, imu + 1);
  }
  const std::set<int> keep(kept.begin(), kept.end());
  const auto state = [&](std::size_t k) {
    return Key::nav_state(path.robot, static_cast<std::uint64_t>(path.first_keyframe) + k);
  };
  const auto calibration = [&](std::size_t k) {
    return Key::calibration(path.robot, static_cast<std::uint64_t>(path.first_keyframe) + k);
  };
  // A gap: a run of keyframes that only the IMU chain touches (no
  // observations, not kept, not the last). Its states are eliminated first,
  // along the gap, onto the states at its two ends (a frontier of three
  // states); the main pass then crosses the gap in one step instead of
  // carrying every landmark seen beyond it through each of its keyframes.
  // gap_from[j] = i when keyframes i+1 .. j-1 form a gap.
  std::vector<std::size_t> gap_from(K + 1);
  for (std::size_t j = 0; j <= K; ++j) gap_from[j] = j;
  std::vector<Frontier> gap(K + 1);
  for (std::size_t i = 0; i + 1 < K;) {
    std::size_t j = i + 1;
    while (j < K && at[j].size() == 1 && keep.count(static_cast<int>(j)) == 0) ++j;
    if (j >= i + 2) {
      // Keyframes i+1 .. j-1 only have their IMU factor (the first of at[]).
      Frontier& g = gap[j];
      for (std::size_t k = i + 1; k <= j; ++k) {
        if (Status st = g.add_factor(*at[k].front(), values); !st) return st;
        if (k > i + 1) {
          if (Status st = g.eliminate({state(k - 1), calibration(k - 1)}); !st) return st;
        }
      }
      gap_from[j] = i;
    }
    i = j;
  }
  // The keyframes left once the gaps are collapsed, n_0 = 0 < ... = K; the
  // factors "at" n_t are a gap's information (when one ends there) and
  // the rest of at[n_t]. State n_t has all its factors once those at n_t
  // and n_t+1 are in.
  std::vector<std::size_t> node;
  for (std::size_t k = K;; k = gap_from[k] + 1 < k ? gap_from[k] : k - 1) {
    node.push_back(k);
    if (k == 0) break;
  }
  std::reverse(node.begin(), node.end());
  const auto add_factors_at = [&](Frontier& fr, std::size_t k) -> Status {
    std::size_t first = 0;
    if (gap_from[k] + 1 < k) {
      fr.add_information(gap[k]);
      first = 1;  // the IMU factor is in the gap's information
    }
    for (std::size_t f = first; f < at[k].size(); ++f) {
      if (Status st = fr.add_factor(*at[k][f], values); !st) return st;
    }
    return Status::ok();
  };
  // A kept keyframe keeps its pose only (relative poses touch neither its
  // velocity nor the calibration).
  const auto eliminate_state = [&](Frontier& fr, std::size_t k) {
    if (keep.count(static_cast<int>(k)) != 0) return fr.eliminate({calibration(k)}, {state(k)});
    return fr.eliminate({state(k), calibration(k)});
  };
  // The keyframes up to the last kept one (m) forwards, the rest from the
  // end backwards, meeting at m: the kept poses and the landmarks seen near
  // the start are then not carried with the landmarks seen later (and the
  // other way round), and along stretches without observations the
  // frontier holds only the final state, the chain's state and the
  // landmarks beyond.
  const std::size_t m = kept.empty() ? 0 : static_cast<std::size_t>(*keep.rbegin());
  std::size_t t_m = 0;
  while (node[t_m] != m) ++t_m;
  Frontier frontier;
  frontier.add(state(K));
  frontier.add(calibration(K));
  for (std::size_t t = node.size() - 1; t > t_m; --t) {
    if (Status st = add_factors_at(frontier, node[t]); !st) return st;
    if (node[t] < K) {
      if (Status st = eliminate_state(frontier, node[t]); !st) return st;
    }
  }
  if (m > 0) {
    Frontier forward;
    for (std::size_t t = 1; t <= t_m; ++t) {
      if (Status st = add_factors_at(forward, node[t]); !st) return st;
      if (t >= 2) {
        if (Status st = eliminate_state(forward, node[t - 1]); !st) return st;
      }
    }
    frontier.add_information(forward);
    if (Status st = eliminate_state(frontier, m); !st) return st;
  }
  s.boundary = frontier.keys();
  s.dims = frontier.dims();
  s.information = frontier.information();
  return s;
}

Result<CandidateEvaluator> CandidateEvaluator::create(
    std::vector<std::vector<CandidatePath>> candidates,
    std::map<std::uint32_t, estimation::RobotOptions> robots, const graph::Values& current,
    FutureBeliefOptions options, const JointMarginal& joint_marginal) {
  if (candidates.empty()) return invalid_argument("evaluator: no robots");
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
    for (const CandidatePath& c : candidates[r]) {
      if (c.robot != id || c.first_keyframe != candidates[r].front().first_keyframe ||
          c.keyframes.size() < 2) {
        return invalid_argument("evaluator: robot " + std::to_string(id) +
                                "'s candidates must share its id and current keyframe and have "
                                ">= 2 keyframes");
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
  e.robots_ = std::move(robots);
  e.options_ = std::move(options);
  // Each candidate's summary, from its own future factors (dropped once
  // summarised), and the condensed keys: current states and calibrations,
  // and the mapped landmarks some candidate sees.
  std::set<Key> touched;
  FutureBeliefOptions own = e.options_;
  own.relative_pose_distance = 0;  // pair-specific: added per combination
  // Keyframes where a relative pose with another robot's candidate may arise.
  const double d = e.options_.relative_pose_distance;
  e.summaries_.resize(e.candidates_.size());
  for (std::size_t a = 0; a < e.candidates_.size(); ++a) {
    for (std::size_t ci = 0; ci < e.candidates_[a].size(); ++ci) {
      const CandidatePath& c = e.candidates_[a][ci];
      const FutureFactors future = future_factors({&c}, e.robots_, current, own);
      touched.insert(future.touched_current.begin(), future.touched_current.end());
      std::vector<int> kept;
      const auto horizon =
          static_cast<std::size_t>(std::max(0, e.options_.relative_pose_keyframes));
      for (std::size_t k = 1; d > 0 && k + 1 < c.keyframes.size() && k <= horizon; ++k) {
        bool near = false;
        for (std::size_t b = 0; b < e.candidates_.size() && !near; ++b) {
          if (b == a) continue;
          for (const CandidatePath& o : e.candidates_[b]) {
            const long kb = c.first_keyframe + static_cast<long>(k) - o.first_keyframe;
            if (kb >= 1 && kb < static_cast<long>(o.keyframes.size()) &&
                (c.keyframes[k].x.p_WB - o.keyframes[static_cast<std::size_t>(kb)].x.p_WB).norm() <=
                    d) {
              near = true;
              break;
            }
          }
        }
        if (near) kept.push_back(static_cast<int>(k));
      }
      auto s = e.summarise(c, future, kept, current);
      if (!s) return s.status().with_context("evaluator: robot " + std::to_string(c.robot));
      if (!s->new_known.empty()) {
        Frontier reduced(s->boundary, s->dims, s->information);
        std::vector<Key> gone;
        for (std::uint64_t id : s->new_known) {
          const double sigma = e.options_.landmarks.at(id).prior_sigma;
          reduced.add_to_diagonal(Key::landmark(id), 1.0 / (sigma * sigma));
          gone.push_back(Key::landmark(id));
        }
        if (Status st = reduced.eliminate(gone); !st) {
          return st.with_context("evaluator: robot " + std::to_string(c.robot));
        }
        s->reduced_boundary = reduced.keys();
        s->reduced_dims = reduced.dims();
        s->reduced_information = reduced.information();
      }
      e.summaries_[a].push_back(std::move(*s));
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

int CandidateEvaluator::largest_boundary() const {
  long n = 0;
  for (const auto& list : summaries_) {
    for (const Summary& s : list) n = std::max(n, static_cast<long>(s.information.rows()));
  }
  return static_cast<int>(n);
}

Result<Eigen::MatrixXd> CandidateEvaluator::final_covariance(
    const std::vector<std::size_t>& choice) const {
  if (choice.size() != candidates_.size()) {
    return invalid_argument("evaluator: a choice needs one candidate per robot (" +
                            std::to_string(candidates_.size()) + "), got " +
                            std::to_string(choice.size()));
  }
  Layout layout;
  std::vector<const CandidatePath*> paths;
  std::set<std::uint64_t> new_known;
  for (std::size_t r = 0; r < choice.size(); ++r) {
    if (choice[r] >= candidates_[r].size()) {
      return invalid_argument("evaluator: robot #" + std::to_string(r) + " has no candidate " +
                              std::to_string(choice[r]));
    }
    paths.push_back(&candidates_[r][choice[r]]);
  }
  // Known landmarks a single chosen candidate sees are private to it: they
  // enter already eliminated with their priors (the same algebra in another
  // order, on a smaller combination): in advance when none of its known
  // landmarks is shared (its reduced summary), else here, on its summary
  // alone. Only the shared ones stay in the combination, with their priors
  // added once.
  std::map<std::uint64_t, int> seen_by;
  for (std::size_t r = 0; r < choice.size(); ++r) {
    for (std::uint64_t id : summaries_[r][choice[r]].new_known) ++seen_by[id];
  }
  std::vector<const std::vector<Key>*> boundary(choice.size());
  std::vector<const std::vector<int>*> dims(choice.size());
  std::vector<const Eigen::MatrixXd*> information(choice.size());
  std::vector<Frontier> partly_reduced(choice.size());
  std::vector<std::vector<Key>> partly_reduced_keys(choice.size());
  std::vector<std::vector<int>> partly_reduced_dims(choice.size());
  std::vector<Eigen::MatrixXd> partly_reduced_information(choice.size());
  for (std::size_t r = 0; r < choice.size(); ++r) {
    const Summary& s = summaries_[r][choice[r]];
    std::vector<Key> private_known;
    for (std::uint64_t id : s.new_known) {
      if (seen_by.at(id) == 1) {
        private_known.push_back(Key::landmark(id));
      } else {
        new_known.insert(id);
      }
    }
    if (!s.new_known.empty() && private_known.size() == s.new_known.size()) {
      boundary[r] = &s.reduced_boundary;
      dims[r] = &s.reduced_dims;
      information[r] = &s.reduced_information;
    } else if (!private_known.empty()) {
      Frontier& f = partly_reduced[r];
      f = Frontier(s.boundary, s.dims, s.information);
      for (Key l : private_known) {
        const double sigma = options_.landmarks.at(l.index()).prior_sigma;
        f.add_to_diagonal(l, 1.0 / (sigma * sigma));
      }
      if (Status st = f.eliminate(private_known); !st) return st.with_context("evaluator");
      partly_reduced_keys[r] = f.keys();
      partly_reduced_dims[r] = f.dims();
      partly_reduced_information[r] = f.information();
      boundary[r] = &partly_reduced_keys[r];
      dims[r] = &partly_reduced_dims[r];
      information[r] = &partly_reduced_information[r];
    } else {
      boundary[r] = &s.boundary;
      dims[r] = &s.dims;
      information[r] = &s.information;
    }
  }
  // The final keys last: their covariance is then the inverse of the
  // factor's last block (no solve with the whole factor).
  const std::vector<Key> targets = final_keys(paths);
  const std::set<Key> is_target(targets.begin(), targets.end());
  for (std::size_t r = 0; r < choice.size(); ++r) {
    for (std::size_t a = 0; a < boundary[r]->size(); ++a) {
      const Key k = (*boundary[r])[a];
      if (!is_target.count(k)) layout.place(k, (*dims[r])[a]);
    }
  }
  // The current belief on this combination's current keys: every robot's
  // state and calibration (correlated through the past) and the mapped
  // landmarks its candidates see.
  std::vector<Key> current_keys;
  for (Key k : prior_keys_) {
    if (k.kind() != graph::VariableKind::kLandmark) layout.place(k, graph::dim_of(k.kind()));
    if (layout.at.count(k)) current_keys.push_back(k);
  }
  const int target_begin = layout.size;
  for (Key k : targets) layout.place(k, graph::dim_of(k.kind()));
  const int dim = layout.size;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
  const std::vector<int> p = layout.indices(current_keys);
  {
    const std::lock_guard<std::mutex> lock(prior_cache_->mutex);
    auto cached = prior_cache_->information.find(current_keys);
    if (cached == prior_cache_->information.end()) {
      std::vector<int> from;
      for (Key k : current_keys) {
        for (int i = 0; i < graph::dim_of(k.kind()); ++i) from.push_back(prior_offset_.at(k) + i);
      }
      auto prior =
          CondensedBelief::from_marginal(current_keys, prior_covariance_(from, from), values_);
      if (!prior) return prior.status().with_context("evaluator");
      cached = prior_cache_->information.emplace(current_keys, std::move(prior->information)).first;
    }
    H(p, p) += cached->second;
  }
  for (std::size_t r = 0; r < choice.size(); ++r) {
    const std::vector<int> idx = layout.indices(*boundary[r]);
    H(idx, idx) += *information[r];
  }
  for (std::uint64_t id : new_known) {
    const int o = layout.at.at(Key::landmark(id)).first;
    const double sigma = options_.landmarks.at(id).prior_sigma;
    H.block<3, 3>(o, o).diagonal().array() += 1.0 / (sigma * sigma);
  }
  const auto relative = future_relative_poses(paths, options_);
  if (!relative.empty()) {
    graph::Values nominal;
    for (const CandidatePath* path : paths) {
      for (std::size_t k = 1; k < path->keyframes.size(); ++k) {
        nominal.insert_or_assign(
            Key::nav_state(path->robot, static_cast<std::uint64_t>(path->first_keyframe) + k),
            path->keyframes[k].x);
      }
    }
    std::vector<Eigen::MatrixXd> J;
    // The kept states' poses: tangent components [dp (0-2), dtheta (6-8)].
    const std::vector<int> pose = {0, 1, 2, 6, 7, 8};
    for (const auto& f : relative) {
      (void)f->evaluate_error(nominal, &J);
      std::vector<int> at;
      for (std::size_t a = 0; a < J.size(); ++a) {
        f->noise().whiten(J[a]);
        const auto it = layout.at.find(f->keys()[a]);
        COBSP_CHECK(it != layout.at.end() && it->second.second == 6,
                    "relative-pose keyframe kept on the boundary with its pose");
        COBSP_CHECK(J[a].middleCols<3>(3).isZero(0.0), "relative poses do not touch velocity");
        J[a] = Eigen::MatrixXd(J[a](Eigen::all, pose));
        at.push_back(it->second.first);
      }
      for (std::size_t a = 0; a < J.size(); ++a) {
        for (std::size_t b = 0; b < J.size(); ++b) {
          H.block(at[a], at[b], J[a].cols(), J[b].cols()).noalias() += J[a].transpose() * J[b];
        }
      }
    }
  }
  // Jacobi-scaled Cholesky, as future_covariance.
  const Eigen::VectorXd sc = H.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  const Eigen::LLT<Eigen::MatrixXd> llt(sc.asDiagonal() * H * sc.asDiagonal());
  if (llt.info() != Eigen::Success) {
    return invalid_argument("evaluator: the future information matrix is not positive definite");
  }
  // A = L L^T with the targets last: their marginal information is
  // L_tt L_tt^T, so their covariance is L_tt^-T L_tt^-1 (scaled back).
  const int nt = dim - target_begin;
  const Eigen::MatrixXd L_tt = llt.matrixLLT().bottomRightCorner(nt, nt);
  const Eigen::MatrixXd Li =
      L_tt.triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(nt, nt));
  const Eigen::VectorXd st = sc.tail(nt);
  Eigen::MatrixXd out = st.asDiagonal() * (Li.transpose() * Li) * st.asDiagonal();
  return Eigen::MatrixXd(0.5 * (out + out.transpose()));
}

}  // namespace cobsp::planning
