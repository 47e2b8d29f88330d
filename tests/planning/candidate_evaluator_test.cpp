// The fast candidate evaluator (condensed belief + per-candidate summaries)
// gives the covariance and the costs the naive one (the whole graph with the
// future factors, re-factored) gives, for every combination.
#include "planning/candidate_evaluator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <set>

#include "planning/candidates.hpp"
#include "team_flight.hpp"

namespace cobsp::planning {
namespace {

using graph::Key;

struct Problem {
  test::TeamFlight flight;
  std::vector<std::vector<CandidatePath>> candidates;
  FutureBeliefOptions future;
};

Problem make_problem(double relative_pose_distance, test::TeamFlightSpec flight = {},
                     bool every_landmark = false) {
  Problem p{test::make_setup(flight), {}, {}};
  test::FlightPlanning planning =
      test::flight_candidates(p.flight, relative_pose_distance, every_landmark);
  p.candidates = std::move(planning.candidates);
  p.future = std::move(planning.future);
  return p;
}

// The fast evaluator on the problem, condensing the team's current belief;
// by default solving combinations by conditionals.
Result<CandidateEvaluator> make_evaluator(
    const Problem& p, CandidateEvaluator::Route route = CandidateEvaluator::Route::kConditionals) {
  const estimation::TeamEstimator& team = *p.flight.team;
  return CandidateEvaluator::create(
      p.candidates, p.flight.robots, team.estimate(), p.future,
      [&](const std::vector<Key>& keys) { return team.joint_marginal(keys); }, 1, route);
}
constexpr auto kWholeSystem = CandidateEvaluator::Route::kWholeSystem;

// The chosen candidates' paths, after checking the fast evaluator's joint
// final covariance against the naive one for that choice.
std::vector<const CandidatePath*> expect_choice_equals_naive(
    const Problem& p, const CandidateEvaluator& evaluator, const CandidateEvaluator& whole_system,
    const std::vector<std::size_t>& choice) {
  std::vector<const CandidatePath*> paths;
  for (std::size_t r = 0; r < choice.size(); ++r) {
    paths.push_back(&evaluator.candidate(r, choice[r]));
  }
  const estimation::TeamEstimator& team = *p.flight.team;
  auto fast = evaluator.final_covariance(choice);
  EXPECT_TRUE(fast) << fast.status().to_string();
  auto naive =
      naive_final_covariance(team.graph(), team.estimate(), paths, p.flight.robots, p.future);
  EXPECT_TRUE(naive) << naive.status().to_string();
  auto whole = whole_system.final_covariance(choice);
  EXPECT_TRUE(whole) << whole.status().to_string();
  if (fast && naive && whole) {
    EXPECT_EQ(fast->covariance.rows(), static_cast<Eigen::Index>(15 * choice.size()));
    EXPECT_LT((fast->covariance - *naive).norm() / naive->norm(), 2e-6)
        << ::testing::PrintToString(choice);
    EXPECT_LT((whole->covariance - *naive).norm() / naive->norm(), 2e-6)
        << ::testing::PrintToString(choice);
    // By conditionals exactly when every relative pose joins the first
    // robot's pose to another's, neither a final state.
    const std::vector<Key> finals = final_keys(paths);
    bool fits = true;
    for (const auto& f : future_relative_poses(paths, p.future)) {
      fits = fits && f->keys()[0].robot() == paths[0]->robot;
      for (Key k : f->keys())
        fits = fits && std::find(finals.begin(), finals.end(), k) == finals.end();
    }
    EXPECT_EQ(fast->conditional, fits) << ::testing::PrintToString(choice);
  }
  return paths;
}

constexpr double kUnit = std::numeric_limits<double>::epsilon() / 2;  // unit roundoff

// The worst relative error of the traces the objectives use (position,
// accelerometer and gyro bias, each robot) against the reference.
struct AccuracyAgainstReference {
  double fast = 0, naive = 0;
};
AccuracyAgainstReference accuracy(const CombinationCovariance& fast, const Eigen::MatrixXd& naive,
                                  const Eigen::MatrixXd& reference) {
  AccuracyAgainstReference out;
  for (Eigen::Index r = 0; r < reference.rows() / 15; ++r) {
    for (int o : {0, 9, 12}) {  // [dp, dv, dtheta | gyro drift, accel bias]
      const auto trace = [&](const Eigen::MatrixXd& P) {
        return P.block<3, 3>(15 * r + o, 15 * r + o).trace();
      };
      const double t = trace(reference);
      out.fast = std::max(out.fast, std::abs(trace(fast.covariance) - t) / t);
      out.naive = std::max(out.naive, std::abs(trace(naive) - t) / t);
    }
  }
  return out;
}

double position_trace(const Eigen::MatrixXd& P, int robot_slot) {
  return P.block<3, 3>(15 * robot_slot, 15 * robot_slot).trace();
}

void expect_fast_equals_naive(double relative_pose_distance) {
  Problem p = make_problem(relative_pose_distance);
  const estimation::TeamEstimator& team = *p.flight.team;
  const graph::Values current = team.estimate();
  auto evaluator = make_evaluator(p);
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  auto whole_system = make_evaluator(p, kWholeSystem);
  ASSERT_TRUE(whole_system) << whole_system.status().to_string();
  ASSERT_EQ(evaluator->candidate_count(0), 6u);
  double worst_cov = 0, worst_cost = 0;
  int relative_pairs = 0;
  // Known landmarks (entering with their priors) per candidate: the fast
  // evaluator eliminates them in advance when the other candidate sees none
  // of them, and per combination those only one of the two sees when some
  // are shared; all three cases must occur here.
  auto known_of = [&](const CandidatePath& c) {
    std::set<std::uint64_t> ids;
    FutureBeliefOptions own = p.future;
    own.relative_pose_distance = 0;
    const FutureFactors future = future_factors({&c}, p.flight.robots, current, own).value();
    for (const auto& f : future.factors) {
      if (dynamic_cast<const graph::LandmarkPriorFactor*>(f.get()))
        ids.insert(f->keys()[0].index());
    }
    return ids;
  };
  int disjoint_known = 0, shared_known = 0, shared_and_private_known = 0;
  // Mapped landmarks: a combination whose candidates each see some the other
  // does not has a prior neither candidate's keys cover alone (the fast
  // evaluator inverts it by blocks from one of them).
  auto mapped_of = [&](const CandidatePath& c) {
    const auto touched =
        future_factors({&c}, p.flight.robots, current, p.future).value().touched_current;
    std::set<Key> out;
    for (Key k : touched) {
      if (k.kind() == graph::VariableKind::kLandmark) out.insert(k);
    }
    return out;
  };
  int neither_covers = 0;
  double worst_fast = 0, worst_naive = 0, worst_ratio = 0, worst_bound_share = 0,
         worst_condition = 0, worst_whole = 0;
  int by_conditionals = 0;
  auto cost_error = [](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
    double worst = 0;
    for (int r = 0; r < 2; ++r) {
      const double t = position_trace(b, r);
      worst = std::max(worst, std::abs(position_trace(a, r) - t) / t);
      const double bt = b.block<3, 3>(15 * r + 12, 15 * r + 12).trace();
      worst = std::max(worst, std::abs(a.block<3, 3>(15 * r + 12, 15 * r + 12).trace() - bt) / bt);
    }
    return worst;
  };
  for (std::size_t a = 0; a < evaluator->candidate_count(0); ++a) {
    for (std::size_t b = 0; b < evaluator->candidate_count(1); ++b) {
      auto fast = evaluator->final_covariance({a, b});
      ASSERT_TRUE(fast) << fast.status().to_string();
      const std::vector<const CandidatePath*> paths = {&evaluator->candidate(0, a),
                                                       &evaluator->candidate(1, b)};
      relative_pairs += !future_relative_poses(paths, p.future).empty();
      {
        const auto ka = known_of(*paths[0]), kb = known_of(*paths[1]);
        bool overlap = false, private_a = false;
        for (std::uint64_t id : ka) {
          overlap = overlap || kb.count(id) > 0;
          private_a = private_a || kb.count(id) == 0;
        }
        shared_known += overlap;
        shared_and_private_known += overlap && private_a;
        disjoint_known += !overlap && (!ka.empty() || !kb.empty());
        const auto ma = mapped_of(*paths[0]), mb = mapped_of(*paths[1]);
        neither_covers += !std::includes(ma.begin(), ma.end(), mb.begin(), mb.end()) &&
                          !std::includes(mb.begin(), mb.end(), ma.begin(), ma.end());
      }
      auto naive = naive_final_covariance(team.graph(), current, paths, p.flight.robots, p.future);
      ASSERT_TRUE(naive) << naive.status().to_string();
      worst_cov = std::max(worst_cov, (fast->covariance - *naive).norm() / naive->norm());
      worst_cost = std::max(worst_cost, cost_error(fast->covariance, *naive));
      // Both against the extended-precision reference, every combination.
      auto ref_or = reference_final_covariance(
          [&](const std::vector<Key>& keys) { return team.joint_marginal(keys); }, current, paths,
          p.flight.robots, p.future);
      ASSERT_TRUE(ref_or) << ref_or.status().to_string();
      const AccuracyAgainstReference acc = accuracy(*fast, *naive, *ref_or);
      worst_bound_share = std::max(worst_bound_share, acc.fast / (10 * fast->condition * kUnit));
      worst_fast = std::max(worst_fast, acc.fast);
      worst_naive = std::max(worst_naive, acc.naive);
      worst_ratio = std::max(worst_ratio, acc.fast / acc.naive);
      worst_condition = std::max(worst_condition, fast->condition);
      EXPECT_LE(acc.fast, 10 * fast->condition * kUnit) << "combination " << a << ", " << b;
      EXPECT_LE(acc.fast, 3 * acc.naive) << "combination " << a << ", " << b;
      // The other route (the whole boundary system) to the same bound.
      by_conditionals += fast->conditional;
      auto whole = whole_system->final_covariance({a, b});
      ASSERT_TRUE(whole) << whole.status().to_string();
      EXPECT_FALSE(whole->conditional);
      const AccuracyAgainstReference whole_acc = accuracy(*whole, *naive, *ref_or);
      worst_whole = std::max(worst_whole, whole_acc.fast);
      EXPECT_LE(whole_acc.fast, 10 * whole->condition * kUnit) << "combination " << a << ", " << b;
    }
  }
  std::printf("%d of 36 by conditionals; the whole boundary system's worst trace error %.1e\n",
              by_conditionals, worst_whole);
  // Every combination here fits the conditionals (no relative pose at a
  // final state, two robots).
  EXPECT_EQ(by_conditionals, 36);
  std::printf(
      "against the extended-precision reference, every combination: fast %.1e, naive %.1e "
      "(worst trace error; fast/naive at most %.2f); fast at most %.1e of its 10 kappa u bound "
      "(kappa up to %.1e)\n",
      worst_fast, worst_naive, worst_ratio, worst_bound_share, worst_condition);
  if (relative_pose_distance > 0) {
    EXPECT_GT(relative_pairs, 0);
  }
  EXPECT_GT(disjoint_known, 0);
  EXPECT_GT(shared_known, 0);
  EXPECT_GT(shared_and_private_known, 0);
  EXPECT_GT(neither_covers, 0);
  std::printf(
      "fast vs naive over 36 combinations (%d with relative poses; %d where one robot's known "
      "landmarks are its own, %d sharing some, %d of them also with some of robot 1's own; %d "
      "where each candidate sees mapped landmarks the other does not): covariance "
      "%.2e, position and bias traces %.2e relative; largest boundary %d\n",
      relative_pairs, disjoint_known, shared_known, shared_and_private_known, neither_covers,
      worst_cov, worst_cost, evaluator->largest_boundary().value());
  // Both are double-precision normal equations of a problem of condition
  // ~1e9: they agree to what that allows (docs/planning.md).
  EXPECT_LT(worst_cost, 2e-6);
  EXPECT_LT(worst_cov, 2e-6);
}

TEST(CandidateEvaluator, EqualsNaiveOnEveryCombination) { expect_fast_equals_naive(0.0); }

TEST(CandidateEvaluator, EqualsNaiveWithFutureRelativePoses) { expect_fast_equals_naive(80.0); }

// The same algebra on a well-conditioned flight (test::well_conditioned(),
// every landmark a planning landmark): fast and naive agree to the issue's
// 1e-9 and beyond on every combination, with relative poses, in the joint
// final covariance and in every robot's position and bias traces.
TEST(CandidateEvaluator, EqualsNaiveToOneInABillionWhenWellConditioned) {
  Problem p = make_problem(80.0, test::well_conditioned(), /*every_landmark=*/true);
  const estimation::TeamEstimator& team = *p.flight.team;
  auto evaluator = make_evaluator(p);
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  double worst_cov = 0, worst_trace = 0;
  int relative_pairs = 0;
  for (std::size_t a = 0; a < evaluator->candidate_count(0); ++a) {
    for (std::size_t b = 0; b < evaluator->candidate_count(1); ++b) {
      const std::vector<const CandidatePath*> paths = {&evaluator->candidate(0, a),
                                                       &evaluator->candidate(1, b)};
      relative_pairs += !future_relative_poses(paths, p.future).empty();
      auto fast = evaluator->final_covariance({a, b});
      auto naive =
          naive_final_covariance(team.graph(), team.estimate(), paths, p.flight.robots, p.future);
      ASSERT_TRUE(fast && naive);
      worst_cov = std::max(worst_cov, (fast->covariance - *naive).norm() / naive->norm());
      for (int r = 0; r < 2; ++r) {
        for (int o : {0, 12}) {  // position, accelerometer bias
          const double t = naive->block<3, 3>(15 * r + o, 15 * r + o).trace();
          worst_trace = std::max(
              worst_trace,
              std::abs(fast->covariance.block<3, 3>(15 * r + o, 15 * r + o).trace() - t) / t);
        }
      }
    }
  }
  EXPECT_GT(relative_pairs, 0);
  std::printf(
      "well-conditioned: fast vs naive over 36 combinations (%d with relative poses): "
      "covariance %.2e, traces %.2e relative\n",
      relative_pairs, worst_cov, worst_trace);
  EXPECT_LT(worst_cov, 1e-10);
  EXPECT_LT(worst_trace, 1e-10);
}

// Candidates no longer than the relative-pose horizon: the robots are
// within the distance at their final keyframes, so relative poses touch the
// final states (on the boundary whole, not as kept poses). Found in the E5
// closed loop near the goal, where it failed a check.
TEST(CandidateEvaluator, RelativePosesAtTheFinalKeyframesEqualNaive) {
  Problem p = make_problem(80.0);
  p.future.relative_pose_keyframes = 10;
  for (auto& list : p.candidates) {
    for (CandidatePath& c : list) c.keyframes.resize(4);  // a prefix is a path
  }
  auto evaluator = make_evaluator(p);
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  auto whole_system = make_evaluator(p, kWholeSystem);
  ASSERT_TRUE(whole_system) << whole_system.status().to_string();
  int at_final = 0;
  for (std::size_t a = 0; a < evaluator->candidate_count(0); a += 2) {
    for (std::size_t b = 0; b < evaluator->candidate_count(1); b += 2) {
      const auto paths = expect_choice_equals_naive(p, *evaluator, *whole_system, {a, b});
      const std::vector<Key> finals = final_keys(paths);
      for (const auto& f : future_relative_poses(paths, p.future)) {
        at_final += std::find(finals.begin(), finals.end(), f->keys()[0]) != finals.end();
      }
    }
  }
  EXPECT_GT(at_final, 0);
}

// Robots at different current keyframes (robot 2 two behind): relative
// poses pair keyframes of the same index, which are at different steps of
// the two candidates.
TEST(CandidateEvaluator, RobotsAtDifferentKeyframesEqualNaive) {
  Problem p = make_problem(80.0, {.robot2_behind = 2});
  p.future.relative_pose_keyframes = 4;
  auto evaluator = make_evaluator(p);
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  auto whole_system = make_evaluator(p, kWholeSystem);
  ASSERT_TRUE(whole_system) << whole_system.status().to_string();
  ASSERT_NE(evaluator->candidate(0, 0).first_keyframe, evaluator->candidate(1, 0).first_keyframe);
  int relative = 0;
  for (std::size_t a = 0; a < evaluator->candidate_count(0); ++a) {
    for (std::size_t b = 0; b < evaluator->candidate_count(1); ++b) {
      const auto paths = expect_choice_equals_naive(p, *evaluator, *whole_system, {a, b});
      relative += static_cast<int>(future_relative_poses(paths, p.future).size());
    }
  }
  EXPECT_GT(relative, 0);
}

// Three robots (robot 3 starts 40 m beside robot 1, robot 2 40 m on the
// other side): relative poses between robot 1 and both others.
TEST(CandidateEvaluator, ThreeRobotsEqualNaive) {
  Problem p = make_problem(80.0, {.robots = 3});
  auto evaluator = make_evaluator(p);
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  auto whole_system = make_evaluator(p, kWholeSystem);
  ASSERT_TRUE(whole_system) << whole_system.status().to_string();
  ASSERT_EQ(evaluator->robot_count(), 3u);
  std::set<std::pair<std::uint32_t, std::uint32_t>> related;
  // A sample of the 216 combinations (each naive solve re-factors the graph).
  for (std::size_t a = 0; a < 6; a += 1) {
    for (std::size_t b = (a + 1) % 6, n = 0; n < 2; b = (b + 3) % 6, ++n) {
      const auto paths =
          expect_choice_equals_naive(p, *evaluator, *whole_system, {a, b, (a + b) % 6});
      for (const auto& f : future_relative_poses(paths, p.future)) {
        related.insert({f->keys()[0].robot(), f->keys()[1].robot()});
      }
    }
  }
  EXPECT_GE(related.size(), 2u);  // robot 1 with both others
}

// Every robot's position-trace bounds per candidate bracket its trace in
// every combination (within the rounding both sides carry), and are not
// vacuous: the lower bound is positive where the relaxation applies (it
// does not with relative poses between two other robots) and does not
// exceed the candidate alone. The own lower bound (from the candidate's
// summary alone) bounds every combination too, is positive, and is no
// tighter than the lower bound where that applies (its relaxation adds
// more). The known-map bound (landmarks known, the IMU as it is) lies
// between the noiseless and the own one. Prints how tight they are.
void expect_bounds_bracket_every_combination(const Problem& p, bool relaxation_applies = true) {
  auto evaluator = make_evaluator(p);
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  auto whole_system = make_evaluator(p, kWholeSystem);
  ASSERT_TRUE(whole_system) << whole_system.status().to_string();
  const std::size_t robots = evaluator->robot_count();
  std::vector<std::vector<CandidateEvaluator::TraceBounds>> bounds(robots), own(robots),
      noiseless(robots), known_map(robots);
  double tightest_known_map_own = 1;
  for (std::size_t r = 0; r < robots; ++r) {
    for (std::size_t i = 0; i < evaluator->candidate_count(r); ++i) {
      auto b = evaluator->position_trace_bounds(r, i);
      ASSERT_TRUE(b) << b.status().to_string();
      bounds[r].push_back(*b);
      if (relaxation_applies) {
        EXPECT_GT(b->lower, 0.0) << "robot " << r << " candidate " << i;
      }
      EXPECT_LE(b->lower, b->upper * (1 + 1e-9)) << "robot " << r << " candidate " << i;
      auto o = evaluator->position_trace_own_lower_bound(r, i);
      ASSERT_TRUE(o) << o.status().to_string();
      own[r].push_back(*o);
      EXPECT_GT(o->lower, 0.0) << "robot " << r << " candidate " << i;
      if (relaxation_applies) {
        const double slack = 10 * kUnit * std::max(o->lower_condition, b->lower_condition);
        EXPECT_LE(o->lower, b->lower * (1 + slack)) << "robot " << r << " candidate " << i;
      }
      // The noiseless one adds more still: no tighter than the own one.
      auto n = evaluator->position_trace_noiseless_lower_bound(r, i);
      ASSERT_TRUE(n) << n.status().to_string();
      noiseless[r].push_back(*n);
      EXPECT_GT(n->lower, 0.0) << "robot " << r << " candidate " << i;
      EXPECT_LE(n->lower,
                o->lower * (1 + 10 * kUnit * std::max(o->lower_condition, n->lower_condition)))
          << "robot " << r << " candidate " << i;
      auto k = evaluator->position_trace_known_map_lower_bound(r, i);
      ASSERT_TRUE(k) << k.status().to_string();
      known_map[r].push_back(*k);
      const double slack_k =
          10 * kUnit * std::max({o->lower_condition, n->lower_condition, k->lower_condition});
      EXPECT_LE(n->lower, k->lower * (1 + slack_k)) << "robot " << r << " candidate " << i;
      EXPECT_LE(k->lower, o->lower * (1 + slack_k)) << "robot " << r << " candidate " << i;
      tightest_known_map_own = std::min(tightest_known_map_own, k->lower / o->lower);
    }
  }
  EXPECT_FALSE(evaluator->position_trace_known_map_lower_bound(robots, 0));
  // The same bounds by the other route (copies without conditionals).
  double worst_route = 0;
  for (std::size_t r = 0; r < robots; ++r) {
    for (std::size_t i = 0; i < evaluator->candidate_count(r); ++i) {
      auto b = whole_system->position_trace_bounds(r, i);
      ASSERT_TRUE(b) << b.status().to_string();
      const CandidateEvaluator::TraceBounds& a = bounds[r][i];
      const double slack =
          10 * kUnit *
          std::max({a.lower_condition, a.upper_condition, b->lower_condition, b->upper_condition});
      EXPECT_NEAR(a.lower, b->lower, slack * b->lower) << "robot " << r << " candidate " << i;
      EXPECT_NEAR(a.upper, b->upper, slack * b->upper) << "robot " << r << " candidate " << i;
      if (b->lower > 0)
        worst_route = std::max(worst_route, std::abs(a.lower - b->lower) / b->lower);
    }
  }
  std::vector<std::size_t> c(robots, 0);
  double tightest_low = 1, tightest_high = 1e300, tightest_own = 1, tightest_noiseless = 1,
         loosest_noiseless = 0, tightest_known_map = 1;
  int combinations = 0;
  for (bool more = true; more; ++combinations) {
    // Against the other route's trace (the whole boundary system).
    auto P = whole_system->final_covariance(c);
    ASSERT_TRUE(P) << P.status().to_string();
    for (std::size_t r = 0; r < robots; ++r) {
      const double t = position_trace(P->covariance, static_cast<int>(r));
      const CandidateEvaluator::TraceBounds& b = bounds[r][c[r]];
      const double slack =
          10 * kUnit * std::max({P->condition, b.lower_condition, b.upper_condition});
      EXPECT_LE(b.lower, t * (1 + slack)) << "robot " << r << ", " << ::testing::PrintToString(c);
      EXPECT_LE(t, b.upper * (1 + slack)) << "robot " << r << ", " << ::testing::PrintToString(c);
      const CandidateEvaluator::TraceBounds& o = own[r][c[r]];
      EXPECT_LE(o.lower, t * (1 + 10 * kUnit * std::max(P->condition, o.lower_condition)))
          << "own bound, robot " << r << ", " << ::testing::PrintToString(c);
      tightest_own = std::min(tightest_own, o.lower / t);
      const CandidateEvaluator::TraceBounds& n = noiseless[r][c[r]];
      EXPECT_LE(n.lower, t * (1 + 10 * kUnit * std::max(P->condition, n.lower_condition)))
          << "noiseless bound, robot " << r << ", " << ::testing::PrintToString(c);
      const CandidateEvaluator::TraceBounds& k = known_map[r][c[r]];
      EXPECT_LE(k.lower, t * (1 + 10 * kUnit * std::max(P->condition, k.lower_condition)))
          << "known-map bound, robot " << r << ", " << ::testing::PrintToString(c);
      tightest_known_map = std::min(tightest_known_map, k.lower / t);
      tightest_noiseless = std::min(tightest_noiseless, n.lower / t);
      loosest_noiseless = std::max(loosest_noiseless, n.lower / t);
      tightest_low = std::min(tightest_low, b.lower / t);
      tightest_high = std::min(tightest_high, b.upper / t);
    }
    more = false;
    for (std::size_t r = 0; r < robots && !more; ++r) {  // odometer
      if (++c[r] < evaluator->candidate_count(r)) {
        more = true;
      } else {
        c[r] = 0;
      }
    }
  }
  std::printf(
      "bounds over %d combinations: lower / trace >= %.3f, own lower / trace >= %.3f, noiseless "
      "lower / trace in [%.3g, %.3g], known-map lower / trace >= %.3f (/ own "
      ">= %.3f), upper / trace >= %.3f; the two routes' lower bounds within %.1e\n",
      combinations, tightest_low, tightest_own, tightest_noiseless, loosest_noiseless,
      tightest_known_map, tightest_known_map_own, tightest_high, worst_route);
}

TEST(CandidateEvaluator, TraceBoundsBracketEveryCombination) {
  expect_bounds_bracket_every_combination(make_problem(0.0));
}

TEST(CandidateEvaluator, TraceBoundsBracketEveryCombinationWithRelativePoses) {
  expect_bounds_bracket_every_combination(make_problem(80.0));
}

TEST(CandidateEvaluator, TraceBoundsBracketEveryCombinationOfThreeRobots) {
  expect_bounds_bracket_every_combination(make_problem(0.0, {.robots = 3}));
  // With relative poses between every pair: robot 1's lower bounds are 0.
  expect_bounds_bracket_every_combination(make_problem(80.0, {.robots = 3}), false);
}

TEST(CandidateEvaluator, BadChoicesAreErrors) {
  Problem p = make_problem(0.0);
  const estimation::TeamEstimator& team = *p.flight.team;
  auto evaluator = make_evaluator(p);
  ASSERT_TRUE(evaluator);
  EXPECT_FALSE(evaluator->final_covariance({0}));
  EXPECT_FALSE(evaluator->final_covariance({0, 99}));
  // Candidates out of range are errors naming them (summary_of threw
  // std::out_of_range), and nothing is summarised for them.
  for (const auto& [robot, candidate] : {std::pair<std::size_t, std::size_t>{0, 99}, {5, 0}}) {
    const std::string named =
        "no candidate " + std::to_string(candidate) + " of robot #" + std::to_string(robot);
    const Status summary = evaluator->summary_of(robot, candidate);
    ASSERT_FALSE(summary);
    EXPECT_FALSE(evaluator->has_summary(robot, candidate));
    EXPECT_NE(summary.message().find(named), std::string::npos) << summary.message();
    for (const auto& bound : {evaluator->position_trace_lower_bound(robot, candidate),
                              evaluator->position_trace_own_lower_bound(robot, candidate)}) {
      ASSERT_FALSE(bound);
      EXPECT_NE(bound.status().message().find(named), std::string::npos);
    }
  }
  EXPECT_EQ(evaluator->summaries_made(), 0u);
  auto robots = p.flight.robots;
  robots.erase(2);
  auto missing = CandidateEvaluator::create(
      p.candidates, robots, team.estimate(), p.future,
      [&](const std::vector<Key>& keys) { return team.joint_marginal(keys); });
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.status().message().find("no options for robot 2"), std::string::npos);
  FutureBeliefOptions nan = p.future;
  nan.landmarks.begin()->second.p_W.x() = std::numeric_limits<double>::quiet_NaN();
  auto refused = CandidateEvaluator::create(
      p.candidates, p.flight.robots, team.estimate(), nan,
      [&](const std::vector<Key>& keys) { return team.joint_marginal(keys); });
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("non-finite"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::planning
