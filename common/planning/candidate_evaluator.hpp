// Evaluating candidate paths: the joint covariance of every robot's final
// state and calibration when each robot flies one of its candidates.
//
// Fast (CandidateEvaluator), algebraically exact for the same factors (in
// double precision both evaluators are limited by the conditioning; the
// measured agreement is in docs/planning.md):
//  1. the current belief is condensed once onto the variables any future
//     factor touches (every robot's current state and calibration, the
//     mapped landmarks in view of some candidate): one joint marginal;
//  2. each candidate's own future factors (IMU, expected observations) are
//     linearised once, when a combination or a bound first needs the
//     candidate (a certified search leaves the candidates its bounds prune
//     unsummarised), and its future states eliminated in square-root form
//     (QR of the whitened Jacobians, in an order bisecting the path's
//     keyframes) onto its boundary: the robot's
//     current variables, the landmarks it observes, its final state and
//     calibration, and the poses of the keyframes where a relative pose
//     with another robot's candidate may arise;
//  3. each summary is split once into a conditional: its final state and
//     calibration (and, for every robot but the first of a combination, its
//     poses kept for relative poses) given the rest. A relative pose's
//     whitened Jacobian on the second robot's pose is, at the nominal
//     point, a function of that pose alone (B), so the factor is
//     ||B (db - y)||^2 with y = -B^-1 A da a prediction of that pose from
//     the first robot's: the second robot's kept poses are eliminated once
//     per candidate against predictions y, whatever the first robot flies;
//     a combination maps y onto the first robot's poses (y = M da, M =
//     -B^-1 A) and a prediction without a relative pose in it stays a free
//     variable (which adds nothing);
//  4. a combination condenses that marginal further onto the keys its
//     candidates touch (a sub-block of the covariance, inverted by blocks
//     around one candidate's keys, whose inverse is cached), adds the chosen
//     candidates' conditionals' information (known landmarks only one of
//     them sees eliminated with their priors), the priors of the shared
//     known landmarks, and factors that system (the current keys, the first
//     robot's kept poses, the shared landmarks): with the final keys
//     F = G z + e, their covariance is Q + (L^-1 G^T)^T (L^-1 G^T). Where
//     the relative poses are not of that form (between two robots other
//     than the first, or at a final state) the summaries and relative poses
//     are factored together, the final keys last.
// So the current graph is never re-factored, a candidate's factors are
// linearised once however many combinations use it, and the work per
// combination is dense algebra on its boundaries.
//
// Naive (naive_final_covariance): copy the current graph, add the future
// factors, linearise and factor the whole graph, recover the marginal. The
// baseline the fast one is benchmarked against; both are measured against
// reference_final_covariance (extended precision, square-root form).
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <unordered_map>
#include <vector>

#include "planning/future_belief.hpp"

namespace cobsp::planning {

// The final keyframe's variables of each path, in order: [x (9), c (6)]
// per path.
std::vector<graph::Key> final_keys(const std::vector<const CandidatePath*>& paths);

Result<Eigen::MatrixXd> naive_final_covariance(
    const graph::FactorGraph& graph, const graph::Values& current,
    const std::vector<const CandidatePath*>& paths,
    const std::map<std::uint32_t, estimation::RobotOptions>& robots,
    const FutureBeliefOptions& options);

// A combination's joint final covariance, and an estimate of the 1-norm
// condition number of the Jacobi-scaled system it was solved from (Eigen's
// LLT::rcond, Higham's estimator): its rounding error is about condition
// times the unit roundoff, the bound the accuracy tests apply.
struct CombinationCovariance {
  Eigen::MatrixXd covariance;
  double condition = 0.0;
  // Solved on the interface of the candidates' conditionals (the default,
  // see CandidateEvaluator); false: on the whole boundary system (relative
  // poses the conditionals do not cover, or a conditional failed).
  bool conditional = false;
};

class CandidateEvaluator {
 public:
  // candidates[i]: robot i's candidates (all with that robot's id and its
  // current keyframe as first_keyframe). `joint_marginal` gives the joint
  // covariance of the current belief (e.g. the team estimator's). What
  // every candidate touches (the condensed keys) is found on `threads`
  // threads (the same evaluator for any count); its summary is made when
  // first needed (summary_of). final_covariance may be called from several
  // threads.
  using JointMarginal = std::function<Result<Eigen::MatrixXd>(const std::vector<graph::Key>&)>;
  // How combinations are solved: by the candidates' conditionals where the
  // relative poses allow (the default), or always on the whole boundary
  // system (the other route: tests and benchmarks compare the two).
  enum class Route { kConditionals, kWholeSystem };
  static Result<CandidateEvaluator> create(std::vector<std::vector<CandidatePath>> candidates,
                                           std::map<std::uint32_t, estimation::RobotOptions> robots,
                                           const graph::Values& current,
                                           FutureBeliefOptions options,
                                           const JointMarginal& joint_marginal, int threads = 1,
                                           Route route = Route::kConditionals);

  std::size_t robot_count() const { return candidates_.size(); }
  std::size_t candidate_count(std::size_t robot) const { return candidates_[robot].size(); }
  const CandidatePath& candidate(std::size_t robot, std::size_t i) const {
    return candidates_[robot][i];
  }
  // The chosen candidates' paths (choice[i] for robot i): what the naive
  // evaluator and the reference take for the same combination.
  std::vector<const CandidatePath*> paths(const std::vector<std::size_t>& choice) const {
    std::vector<const CandidatePath*> out;
    for (std::size_t r = 0; r < choice.size(); ++r) out.push_back(&candidates_[r][choice[r]]);
    return out;
  }
  // Joint covariance of the final keys of the chosen candidates (choice[i]
  // for robot i), as final_keys orders them, and the condition of the
  // system it came from.
  Result<CombinationCovariance> final_covariance(const std::vector<std::size_t>& choice) const;
  // Bounds on robot `robot`'s final position-covariance trace with its
  // candidate `candidate`, over every choice of the other robots'
  // candidates (adding information can only shrink a marginal covariance):
  //  - upper: the other robots' future factors absent (their current states
  //    stay in the belief);
  //  - lower: a relaxation that only adds information: every other robot's
  //    candidates at once, each a separate copy of its future sharing the
  //    robot's current keys, the relative poses between this candidate and
  //    each copy, and every a-priori known landmark known exactly
  //    (conditioned on). With three or more robots, relative poses between
  //    two other robots' candidates do not fit the relaxation: where any
  //    arise, lower is 0 (still a bound, pruning nothing).
  //    Another robot's candidate whose summary fails is left out of the
  //    copies: the combinations holding it cannot be evaluated, so the
  //    bound is over the ones that can. This candidate's own summary
  //    failing is an error (summary_of's).
  // Each with its system's condition estimate (rounding ~ condition x u).
  struct TraceBounds {
    double lower = 0, upper = 0;
    double lower_condition = 0, upper_condition = 0;
  };
  Result<TraceBounds> position_trace_bounds(std::size_t robot, std::size_t candidate) const;
  // The lower bound alone (upper and upper_condition 0): what a certified
  // search needs.
  Result<TraceBounds> position_trace_lower_bound(std::size_t robot, std::size_t candidate) const;
  // A looser lower bound from this candidate's summary alone (none of the
  // other robots' summaries made): a relaxation that conditions on (knows
  // exactly) every other robot's current state and calibration and every
  // landmark some candidate of theirs sees, so that their futures can add
  // nothing more through the belief, and gives each of this candidate's
  // kept poses the information of its relative poses with every other
  // robot's candidates, their poses known exactly. Its summary failing is
  // an error (summary_of's); upper and upper_condition 0. Its system is
  // the candidate's keys with its prior conditioned: a sub-block of the
  // whole belief's information (an inversion of every condensed key, made
  // once; see prior_dimension).
  Result<TraceBounds> position_trace_own_lower_bound(std::size_t robot,
                                                     std::size_t candidate) const;
  // A looser lower bound still, from the candidate's path alone (no
  // summary: its IMU pre-integrated without covariance, no elimination): a
  // relaxation that treats the IMU as noiseless (its factors held at zero
  // residual, the calibration constant: every future state a function of
  // the current state and calibration, noiseless_state_jacobians), knows
  // every other condensed key exactly (every landmark, every other robot's
  // current state and calibration) and adds the relative poses with every
  // other robot's candidates, their poses known exactly. Its system is 15
  // x 15: [x_0, c_0]. About a fifth of a summary's cost at E5's keyframe 0
  // (1.2 against 5.5-7 ms), and where dead reckoning dominates the trace (a
  // flight without landmarks) still about half of it. upper and
  // upper_condition 0.
  Result<TraceBounds> position_trace_noiseless_lower_bound(std::size_t robot,
                                                           std::size_t candidate) const;
  // Between the noiseless and the own bound: a relaxation that keeps the
  // candidate's IMU factors as they are (white noise and the calibration's
  // random walk) but knows every landmark exactly (mapped and a priori
  // known alike) and every other condensed key, with the relative poses with
  // every other robot's candidates, their poses known exactly. No landmark
  // is a variable, so its system is the chain [x_k (9), c_k (6)], k = 0..K,
  // eliminated in keyframe order in square-root form: no summary. Where a
  // trace is dead reckoning after the landmarks (E5's routes through the
  // known region) it is about the own bound; its future factors are the
  // ones the candidate's summary is made from, kept for it (the summary
  // takes them over). upper and upper_condition 0.
  Result<TraceBounds> position_trace_known_map_lower_bound(std::size_t robot,
                                                           std::size_t candidate) const;
  // The current belief's covariance of robot i's current state and
  // calibration, [x (9), c (6)].
  Eigen::Matrix<double, 15, 15> current_covariance(std::size_t robot) const;
  // Largest boundary of a candidate (tangent dimension), for the docs
  // (every summary made).
  Result<int> largest_boundary() const;
  // Each candidate's summary (its future states eliminated onto its
  // boundary) is made on first need, once, by whichever thread needs it;
  // summary_of makes it (or says why it cannot be made: every combination
  // with that candidate then fails with it; an index out of range is an
  // error). summarise_all makes them all on `threads` threads, the first
  // failure in candidate order reported.
  Status summary_of(std::size_t robot, std::size_t candidate) const;
  Status summarise_all(int threads = 1) const;
  // How many summaries have been made (or failed) so far.
  std::size_t summaries_made() const;
  // Whether that candidate's summary has been made, and could be (without
  // making it; false for a candidate out of range).
  bool has_summary(std::size_t robot, std::size_t candidate) const;
  // The tangent dimension of the condensed belief (every current key some
  // candidate touches).
  int prior_dimension() const { return static_cast<int>(prior_covariance_.rows()); }

 private:
  struct Summary {
    std::vector<graph::Key> boundary;
    // Each boundary key's dimension: its tangent's, except the states kept
    // for relative poses, which keep their pose only ([dp_W, dtheta_B], 6).
    std::vector<int> dims;
    Eigen::MatrixXd information;           // on boundary, tangent layouts
    std::vector<std::uint64_t> new_known;  // known landmarks it brings in
    // The same with those landmarks and their priors eliminated, for the
    // combinations where no other chosen candidate sees any of them (empty
    // when new_known is): made on first use (reduced_summary_of), as many
    // summaries never need it (E5 keyframe 0, BSP-MR: 8 made, none used).
    std::vector<graph::Key> reduced_boundary;
    std::vector<int> reduced_dims;
    Eigen::MatrixXd reduced_information;
    // Per pose kept for relative poses, a relative pose's whitened
    // Jacobian on it ([dp_W, dtheta_B]) when it is the second robot's: at
    // the nominal point it depends on that pose alone.
    std::vector<std::pair<graph::Key, Eigen::Matrix<double, 6, 6>>> relative_jacobians;
  };
  struct Member {
    std::size_t robot, candidate;
  };
  Result<std::vector<Member>> members_of(const std::vector<std::size_t>& choice) const;
  // A summary as a conditional: final [x, c] = gain * z + noise, z its
  // other boundary keys and, after them, one prediction (6) per eliminated
  // kept pose; `information` on z.
  struct Conditional {
    std::vector<graph::Key> keys;
    std::vector<int> dims;
    std::vector<graph::Key> predicted;  // the kept poses eliminated
    Eigen::MatrixXd information;
    Eigen::MatrixXd gain;  // 15 x dim(z)
    Eigen::Matrix<double, 15, 15> noise;
    double condition = 0;
  };
  // Per chosen candidate, the known landmarks only it sees (eliminated
  // with their priors before the combination) and so which form of its
  // summary enters: 0 as it is, 1 reduced (all of them private), 2 partly
  // reduced; the known landmarks shared (their priors added once).
  struct KnownSplit {
    std::vector<std::vector<graph::Key>> private_known;
    std::vector<int> variant;
    std::set<std::uint64_t> shared;
  };
  KnownSplit split_known(const std::vector<Member>& chosen) const;
  // A chosen candidate's summary in that form.
  struct MemberSummary {
    const std::vector<graph::Key>* boundary = nullptr;
    const std::vector<int>* dims = nullptr;
    const Eigen::MatrixXd* information = nullptr;
    std::vector<graph::Key> own_boundary;  // partly reduced: its storage
    std::vector<int> own_dims;
    Eigen::MatrixXd own_information;
  };
  // The joint final covariance of the chosen candidates (one per robot, of
  // some robots: the others' future factors are absent): by conditionals
  // where the relative poses allow, else on the whole boundary system.
  Result<CombinationCovariance> solve(const std::vector<Member>& chosen) const;
  // By conditionals; nullopt where the relative poses do not allow it or a
  // system is not positive definite (the whole system then says which).
  std::optional<CombinationCovariance> solve_by_conditionals(const std::vector<Member>& chosen,
                                                             const KnownSplit& split) const;
  Result<CombinationCovariance> solve_whole(const std::vector<Member>& chosen,
                                            const std::vector<MemberSummary>& members,
                                            const std::set<std::uint64_t>& shared_known) const;
  Result<std::vector<MemberSummary>> member_summaries(const std::vector<Member>& chosen,
                                                      const KnownSplit& split) const;
  // The current keys of a combination's prior (the members' boundaries:
  // keys_of), as [base, rest] for prior_information.
  void prior_keys_of(const std::vector<const std::vector<graph::Key>*>& keys_of,
                     std::vector<graph::Key>& base, std::vector<graph::Key>& rest) const;
  // A member's conditional of its summary as it is (variant 0) or reduced
  // (1), its kept poses kept, eliminated against predictions, or
  // eliminated as they are. Computed once per candidate.
  enum class Poses { kKept, kPredicted, kEliminated };
  Result<const Conditional*> conditional_of(const Member& m, int variant, Poses poses) const;
  // A candidate's relative-pose Jacobian on its kept pose `pose`.
  const Eigen::Matrix<double, 6, 6>& kept_jacobian(const Member& m, graph::Key pose) const;
  // A conditional with some of its known landmarks eliminated with their
  // priors.
  Result<Conditional> with_known_eliminated(const Conditional& c,
                                            const std::vector<graph::Key>& known) const;
  // The current belief's information on base + rest (keys of prior_keys_,
  // in that order), written into `out`: the inverse of their covariance
  // sub-block. `base` (a chosen candidate's current keys) is inverted once
  // and cached; `rest` then costs only the inverse of its Schur complement
  // (block inversion), not a whole inverse per combination's key set.
  Status prior_information(const std::vector<graph::Key>& base, const std::vector<graph::Key>& rest,
                           Eigen::Ref<Eigen::MatrixXd> out) const;
  // `current` gives the values of the current keys the future factors touch.
  Result<Summary> summarise(const CandidatePath& path, const FutureFactors& future,
                            const std::vector<int>& kept, const graph::Values& current) const;

  std::vector<std::vector<CandidatePath>> candidates_;
  Route route_ = Route::kConditionals;
  std::map<std::uint32_t, estimation::RobotOptions> robots_;
  FutureBeliefOptions options_;
  graph::Values values_;  // current estimate of the condensed keys
  // The current joint covariance of every key a candidate touches; a
  // combination condenses it onto the keys its candidates touch (the
  // marginal of a subset is a sub-block; its information, the inverse).
  std::vector<graph::Key> prior_keys_;
  std::unordered_map<graph::Key, int, graph::KeyHash> prior_offset_;
  Eigen::MatrixXd prior_covariance_;
  // Made by summary_of: per robot, per candidate.
  struct SummaryCache {
    struct Entry {
      std::vector<int> kept;  // keyframe steps kept for relative poses (set at create)
      // Its relative poses with every other robot's candidates, their poses
      // known exactly: each one's whitened Jacobian on this candidate's state
      // (what both lower bounds that know the partners' poses add), made once.
      std::once_flag partner_once;
      std::vector<std::pair<graph::Key, Eigen::Matrix<double, 6, 9>>> partner_poses;
      // Its future factors where the known-map bound made them before the
      // summary (which takes them over: future_taken, then never kept).
      std::mutex future_mutex;
      std::shared_ptr<const FutureFactors> future;
      bool future_taken = false;
      std::once_flag once;
      std::optional<Result<Summary>> value;
      std::atomic<bool> ok{false};  // value made and ok (has_summary)
      std::once_flag reduced_once;  // its reduced_* made (reduced_summary_of)
      Status reduced_status;
    };
    std::vector<std::vector<std::unique_ptr<Entry>>> entries;
    std::atomic<std::size_t> made{0};
  };
  std::shared_ptr<SummaryCache> summary_cache_;
  // A summary summary_of has made (a broken invariant otherwise).
  const Summary& summary(std::size_t robot, std::size_t candidate) const;
  // Its reduced form made (once), after summary_of made it.
  Status reduced_summary_of(std::size_t robot, std::size_t candidate) const;
  // SummaryCache::Entry::partner_poses of a candidate (made on first need).
  const std::vector<std::pair<graph::Key, Eigen::Matrix<double, 6, 9>>>& known_partner_poses(
      std::size_t robot, std::size_t candidate) const;
  // A candidate's future factors alone (what its summary is made from).
  Result<std::shared_ptr<const FutureFactors>> future_of(std::size_t robot,
                                                         std::size_t candidate) const;
  // The same, kept in its SummaryCache::Entry for its summary (unless that
  // has been made: then made again and not kept).
  Result<std::shared_ptr<const FutureFactors>> kept_future_of(std::size_t robot,
                                                              std::size_t candidate) const;
  // The belief's information on a robot's current [x_0 (9), c_0 (6)] with
  // every other condensed key known: a sub-block of the whole information.
  Result<Eigen::Matrix<double, 15, 15>> current_state_information(graph::Key x0,
                                                                  graph::Key c0) const;
  // An error naming them unless robot #robot has that candidate.
  Status check_candidate(std::size_t robot, std::size_t candidate) const;
  // related_[a][b]: some candidates of robots a and b have relative poses.
  std::vector<std::vector<bool>> related_;
  // Per robot, per candidate: what it is expected to observe (found once).
  std::vector<std::vector<ExpectedObservations>> observations_;
  // Per robot, the current keys some candidate of it touches.
  std::vector<std::set<graph::Key>> touched_by_robot_;
  // The information form of the current belief by key set: the bases (one
  // per candidate) always, combinations' key sets (at keyframe 0 they
  // mostly share one) up to kMaxCachedCombinations of them (late in a
  // flight nearly every combination has its own and each is megabytes).
  static constexpr std::size_t kMaxCachedCombinations = 32;
  // An entry is computed once (threads needing it meanwhile wait for it)
  // and never changed after; the lock covers the map only.
  struct PriorEntry {
    std::once_flag once;
    Status status;
    Eigen::MatrixXd information;
    // For a base: its information times the covariance of the base with
    // each other key (the block inversion's costliest product, the same in
    // every combination on this base), as combinations need them.
    std::mutex columns_mutex;
    std::unordered_map<graph::Key, Eigen::MatrixXd, graph::KeyHash> columns;
  };
  struct PriorCache {
    std::mutex mutex;
    std::map<std::vector<graph::Key>, std::unique_ptr<PriorEntry>> entries;
    std::size_t combinations = 0;
    std::size_t column_doubles = 0;  // in every base's columns (under mutex)
    // The information on every condensed key (the lower trace bounds'
    // prior, conditioned on what they leave out: a sub-block of it).
    std::once_flag whole_once;
    Status whole_status;
    Eigen::MatrixXd whole;
  };
  Result<const Eigen::MatrixXd*> whole_prior_information() const;
  // The prior information on base + rest into `out` (only the base's
  // columns cached, up to kMaxColumnDoubles in all).
  static constexpr std::size_t kMaxColumnDoubles = std::size_t{1} << 22;  // 32 MiB
  Status block_prior_information(PriorEntry& base, const std::vector<int>& a_rows,
                                 const std::vector<graph::Key>& rest,
                                 const std::vector<int>& b_rows,
                                 Eigen::Ref<Eigen::MatrixXd> out) const;
  std::shared_ptr<PriorCache> prior_cache_ = std::make_shared<PriorCache>();
  // What each candidate leaves on the current keys as a copy in another
  // robot's lower trace bound, without relative poses: computed once.
  struct CopyCache;
  static std::shared_ptr<CopyCache> make_copy_cache(
      const std::vector<std::vector<CandidatePath>>& candidates);
  std::shared_ptr<CopyCache> copy_cache_;
  struct ConditionalCache;
  std::shared_ptr<ConditionalCache> conditional_cache_;
};

// The reference for both: the same joint covariance from the combination's
// whitened Jacobians and the current belief's joint marginal on the keys its
// future factors touch, in extended precision and square-root form
// (extended_precision_future_covariance). Its cost grows with the paths'
// length and the landmarks they carry, not with the graph: usable on E5.
Result<Eigen::MatrixXd> reference_final_covariance(
    const CandidateEvaluator::JointMarginal& joint_marginal, const graph::Values& current,
    const std::vector<const CandidatePath*>& paths,
    const std::map<std::uint32_t, estimation::RobotOptions>& robots,
    const FutureBeliefOptions& options);

}  // namespace cobsp::planning
