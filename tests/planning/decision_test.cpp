// The decision layer: exhaustive search and coordinate descent find the
// same plans on small cases, statuses say what happened, nothing hangs.
#include "planning/decision.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <set>

#include "graph/dense_kernels.hpp"
#include "planning/candidates.hpp"
#include "team_flight.hpp"

namespace cobsp::planning {
namespace {

// No time limit to hit in a slow (sanitizer, debug) build; exhaustive
// search (the reference the others are held to).
DecisionOptions unhurried() {
  DecisionOptions o;
  o.time_limit = 3600;  // s
  o.certified = false;
  return o;
}

// The flight's current joint marginal, as an evaluator asks for it.
CandidateEvaluator::JointMarginal marginal_of(const test::TeamFlight& s) {
  return [&s](const std::vector<graph::Key>& keys) { return s.team->joint_marginal(keys); };
}

DecisionOptions certified() {
  DecisionOptions o = unhurried();
  o.certified = true;
  return o;
}

// The certified plan against the naive evaluator's exhaustive search (the
// whole graph re-factored per combination), judged where they differ by
// the extended-precision reference: the same choice or a tie, both teams,
// with and without relative poses. Then the verdicts themselves, on
// disagreements made on purpose.
// The default scales make the test flight's small position traces weigh
// nearly nothing beside path lengths (every method then takes the shortest
// paths); these make them matter.
DecisionOptions weighing_uncertainty() {
  DecisionOptions o = certified();
  o.objective.beta_x = 1.0;  // m^2
  o.objective.position_scale = o.objective.beta_x;
  return o;
}

// The same options, the copies' trace lower bounds instead of the own.
DecisionOptions copies(DecisionOptions o) {
  o.lower_trace_bounds = LowerTraceBounds::kCopies;
  return o;
}

DecisionOptions descent() {
  DecisionOptions o = unhurried();
  o.max_exhaustive = 1;  // forces coordinate descent
  return o;
}

TEST(Search, CoordinateDescentFindsTheSeparableOptimum) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<std::vector<double>> table(3, std::vector<double>(5));
  for (auto& row : table) {
    for (double& v : row) v = u(rng);
  }
  auto cost = [&](const std::vector<std::size_t>& c) -> Result<double> {
    return table[0][c[0]] + table[1][c[1]] + table[2][c[2]];
  };
  const SearchResult all = search_combinations({5, 5, 5}, cost, {});
  const SearchResult cd = search_combinations({5, 5, 5}, cost, descent());
  EXPECT_EQ(all.status, PlanStatus::kSolved);
  EXPECT_TRUE(all.exhaustive);
  EXPECT_EQ(all.evaluated, 125);
  EXPECT_EQ(cd.status, PlanStatus::kSolved);
  EXPECT_FALSE(cd.exhaustive);
  EXPECT_EQ(cd.choice, all.choice);
  EXPECT_DOUBLE_EQ(cd.cost, all.cost);
  EXPECT_LT(cd.evaluated, 40);
}

TEST(Search, ThreadsGiveTheSameSearch) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> table(6 * 6 * 6);
  for (double& v : table) v = std::round(u(rng) * 20) / 20;  // ties, for the order
  auto cost = [&](const std::vector<std::size_t>& c) -> Result<double> {
    if (c[0] == 3 && c[1] == 1) return invalid_argument("refused");
    return table[36 * c[0] + 6 * c[1] + c[2]];
  };
  for (DecisionOptions options : {unhurried(), descent(), certified()}) {
    const SearchResult serial = search_combinations({6, 6, 6}, cost, options);
    options.threads = 4;
    const SearchResult parallel = search_combinations({6, 6, 6}, cost, options);
    EXPECT_EQ(parallel.status, serial.status);
    EXPECT_EQ(parallel.choice, serial.choice);
    EXPECT_EQ(parallel.cost, serial.cost);
    EXPECT_EQ(parallel.evaluated, serial.evaluated);
    EXPECT_EQ(parallel.order, serial.order);
    EXPECT_EQ(parallel.message, serial.message);
    if (serial.exhaustive) {
      EXPECT_NE(serial.message.find("refused"), std::string::npos) << serial.message;
    }
    EXPECT_EQ(static_cast<long>(serial.order.size()), serial.evaluated);
  }
}

TEST(Search, TimeLimitAndFailuresAreStatuses) {
  auto cost = [](const std::vector<std::size_t>& c) -> Result<double> {
    return static_cast<double>(c[0]);
  };
  DecisionOptions now;
  now.time_limit = 0;
  const SearchResult t = search_combinations({4, 4}, cost, now);
  EXPECT_EQ(t.status, PlanStatus::kTimeout);
  EXPECT_EQ(t.evaluated, 0);
  auto failing = [](const std::vector<std::size_t>&) -> Result<double> {
    return invalid_argument("boom");
  };
  const SearchResult f = search_combinations({2, 2}, failing, {});
  EXPECT_EQ(f.status, PlanStatus::kTimeout);
  EXPECT_NE(f.message.find("boom"), std::string::npos);
  const SearchResult empty = search_combinations({2, 0}, cost, {});
  EXPECT_NE(empty.message.find("no candidates"), std::string::npos);
  DecisionOptions bad;
  bad.time_limit = -1;
  EXPECT_NE(search_combinations({2}, cost, bad).message.find("time_limit"), std::string::npos);
  EXPECT_FALSE(planning_method_from_string("BSP-Turbo"));
  EXPECT_EQ(*planning_method_from_string("Expendable-MR"), PlanningMethod::kExpendableMr);
}

// Certified search on a synthetic cost (c0 + 10 c1 - 3 [c == (2, 0)], with
// lower bounds c0 + 10 c1 - 3): the exhaustive minimum with few
// evaluations, equal costs as ties, bounds that are not numbers never
// pruned, statuses as search_combinations gives them.
TEST(Search, CertifiedSearchFindsTheMinimumAndSaysWhy) {
  auto cost = [](const std::vector<std::size_t>& c) -> Result<BoundedCost> {
    const double v =
        static_cast<double>(c[0] + 10 * c[1]) - (c == std::vector<std::size_t>{2, 0} ? 3.0 : 0.0);
    return BoundedCost{v, 1e-12};
  };
  auto lower = [](const std::vector<std::size_t>& c) {
    return BoundedCost{static_cast<double>(c[0] + 10 * c[1]) - 3.0, 1e-12};
  };
  DecisionOptions o;
  o.certified_batch = 1;
  const SearchResult r = certified_search({5, 5}, lower, cost, o);
  EXPECT_EQ(r.status, PlanStatus::kSolved);
  EXPECT_TRUE(r.certified);
  EXPECT_EQ(r.choice, (std::vector<std::size_t>{2, 0}));
  EXPECT_EQ(r.cost, -1.0);
  EXPECT_LT(r.evaluated, 5);  // bounds below -1 only in robot 2's first row
  EXPECT_EQ(r.evaluated + r.pruned, 25);
  // Equal best costs: the first in exhaustive order, the other a tie.
  auto flat = [](const std::vector<std::size_t>& c) -> Result<BoundedCost> {
    return BoundedCost{c[1] == 0 ? 1.0 : 2.0, 1e-12};
  };
  auto zero = [](const std::vector<std::size_t>&) { return BoundedCost{0.0, 0.0}; };
  const SearchResult tie = certified_search({2, 2}, zero, flat, o);
  EXPECT_EQ(tie.choice, (std::vector<std::size_t>{0, 0}));
  ASSERT_EQ(tie.ties.size(), 1u);
  EXPECT_EQ(tie.ties[0], (std::vector<std::size_t>{1, 0}));
  // A bound that is NaN is never pruned: the minimum behind it is found.
  auto nan_at_min = [&](const std::vector<std::size_t>& c) {
    return c == std::vector<std::size_t>{2, 0} ? BoundedCost{std::nan(""), 0.0} : lower(c);
  };
  EXPECT_EQ(certified_search({5, 5}, nan_at_min, cost, o).choice, (std::vector<std::size_t>{2, 0}));
  // A refined bound, asked for when a combination is the least left, puts
  // it back at that bound: exact here (one step, then no more), so only the
  // minimum is evaluated, and combinations whose `lower` already exceeds the
  // minimum's cost are never refined.
  std::set<std::vector<std::size_t>> asked;
  const RefinedBound exact = [&](const std::vector<std::size_t>& c,
                                 const BoundedCost&) -> std::optional<BoundedCost> {
    if (!asked.insert(c).second) return std::nullopt;
    return BoundedCost{cost(c)->cost, 1e-12};
  };
  const SearchResult refined = certified_search({5, 5}, lower, cost, o, &exact);
  EXPECT_TRUE(refined.certified);
  EXPECT_EQ(refined.choice, (std::vector<std::size_t>{2, 0}));
  EXPECT_EQ(refined.evaluated, 1);
  EXPECT_EQ(refined.evaluated + refined.pruned, 25);
  for (const auto& c : asked) EXPECT_LE(lower(c).cost, cost({2, 0})->cost);
  // It is trusted: one above the minimum's cost prunes the minimum.
  asked.clear();
  const RefinedBound wrong = [&](const std::vector<std::size_t>& c,
                                 const BoundedCost& current) -> std::optional<BoundedCost> {
    if (c == std::vector<std::size_t>{2, 0}) {
      if (!asked.insert(c).second) return std::nullopt;
      return BoundedCost{100.0, 0.0};
    }
    return exact(c, current);
  };
  EXPECT_EQ(certified_search({5, 5}, lower, cost, o, &wrong).choice,
            (std::vector<std::size_t>{0, 0}));
  DecisionOptions now = o;
  now.time_limit = 0;
  const SearchResult t = certified_search({4, 4}, lower, cost, now);
  EXPECT_EQ(t.status, PlanStatus::kTimeout);
  EXPECT_FALSE(t.certified);
  auto failing = [](const std::vector<std::size_t>&) -> Result<BoundedCost> {
    return invalid_argument("boom");
  };
  const SearchResult f = certified_search({2, 2}, lower, failing, o);
  EXPECT_EQ(f.status, PlanStatus::kTimeout);
  EXPECT_NE(f.message.find("boom"), std::string::npos);
  DecisionOptions small = o;
  small.max_certified = 10;
  EXPECT_NE(certified_search({4, 4}, lower, cost, small).message.find("max_certified"),
            std::string::npos);
  EXPECT_NE(certified_search({2, 0}, lower, cost, o).message.find("no candidates"),
            std::string::npos);
  DecisionOptions bad = o;
  bad.certified_batch = 0;
  EXPECT_NE(bad.validate().message().find("certified_batch"), std::string::npos);
}

// Both team methods planned by exhaustive search over all `combinations`
// and with `other`; `check` compares the two plans. Returns the most
// evaluations `other` took.
long against_exhaustive(
    const CandidateEvaluator& evaluator, const std::vector<TeamMember>& team, long combinations,
    const DecisionOptions& other,
    const std::function<void(PlanningMethod, const TeamPlan&, const TeamPlan&)>& check) {
  long most = 0;
  for (PlanningMethod m : {PlanningMethod::kBspMr, PlanningMethod::kExpendableMr}) {
    DecisionOptions exhaustive = unhurried();
    exhaustive.objective = other.objective;
    auto all = plan(evaluator, team, m, exhaustive);
    auto o = plan(evaluator, team, m, other);
    EXPECT_TRUE(all && o);
    if (!all || !o) continue;
    EXPECT_TRUE(all->search.exhaustive);
    EXPECT_EQ(all->search.status, PlanStatus::kSolved);
    EXPECT_EQ(all->search.evaluated, combinations);
    EXPECT_EQ(o->search.choice, all->search.choice) << to_string(m);
    EXPECT_EQ(all->outcomes.size(), team.size());
    EXPECT_GT(all->outcomes[0].position_trace, 0);
    check(m, *all, *o);
    most = std::max(most, o->search.evaluated);
  }
  return most;
}

// Coordinate descent chooses what exhaustive search chooses.
long expect_descent_matches_exhaustive(const CandidateEvaluator& evaluator,
                                       const std::vector<TeamMember>& team, long combinations) {
  return against_exhaustive(
      evaluator, team, combinations, descent(),
      [&](PlanningMethod m, const TeamPlan& all, const TeamPlan& cd) {
        std::printf("%s, %zu robots: choice %s, cost %.6f; coordinate descent %ld evaluations\n",
                    to_string(m), team.size(), ::testing::PrintToString(all.search.choice).c_str(),
                    all.search.cost, cd.search.evaluated);
      });
}

TEST(Plan, CoordinateDescentMatchesExhaustiveOnATeam) {
  test::TeamFlight s = test::make_setup();
  const graph::Values current = s.team->estimate();
  test::FlightPlanning p = test::flight_candidates(s, 0.0);
  const Eigen::AlignedBox2d goal = p.goal;
  auto evaluator =
      CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal_of(s));
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  const std::vector<TeamMember> team = {{true, goal.center()}, {false, goal.center()}};
  EXPECT_LE(expect_descent_matches_exhaustive(*evaluator, team, 36), 36);
  auto wrong = plan(*evaluator, team, PlanningMethod::kBspCalib, {});
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.status().message().find("single robot"), std::string::npos);
}

// The certified search chooses what exhaustive search chooses, at the same
// cost to the bit (the same evaluations of the chosen combination), with a
// certificate: what it did not evaluate was pruned by bounds; what
// exhaustive search found within the margin of the best is a tie.
long expect_certified_matches_exhaustive(const CandidateEvaluator& evaluator,
                                         const std::vector<TeamMember>& team, long combinations,
                                         const DecisionOptions& options) {
  return against_exhaustive(
      evaluator, team, combinations, options,
      [&](PlanningMethod m, const TeamPlan& all, const TeamPlan& bb) {
        EXPECT_EQ(bb.search.status, PlanStatus::kSolved) << bb.search.message;
        EXPECT_TRUE(bb.search.certified) << to_string(m);
        EXPECT_EQ(bb.search.cost, all.search.cost) << to_string(m);
        EXPECT_EQ(bb.search.evaluated + bb.search.pruned, combinations);
        EXPECT_EQ(static_cast<long>(bb.evaluated.size()), bb.search.evaluated);
        for (const EvaluatedCombination& e : all.evaluated) {
          if (e.choice == all.search.choice) continue;
          if (e.cost <= all.search.cost * (1 + 2 * bb.search.margin)) {
            EXPECT_NE(std::find(bb.search.ties.begin(), bb.search.ties.end(), e.choice),
                      bb.search.ties.end());
          }
        }
        std::printf(
            "%s, %zu robots: choice %s; certified search (%s) evaluated %ld of %ld (margin "
            "%.1e, %zu ties)\n",
            to_string(m), team.size(), ::testing::PrintToString(bb.search.choice).c_str(),
            bb.search.bounds.c_str(), bb.search.evaluated, combinations, bb.search.margin,
            bb.search.ties.size());
      });
}

// Two robots (one or two strategic) and three, with and without relative
// poses.
TEST(Plan, CertifiedSearchMatchesExhaustiveOnTeamsOfTwoAndThree) {
  for (int robots : {2, 3}) {
    for (double relative_pose_distance : {0.0, 80.0}) {
      test::TeamFlight s = test::make_setup({.robots = robots});
      test::FlightPlanning p = test::flight_candidates(s, relative_pose_distance);
      auto evaluator = CandidateEvaluator::create(p.candidates, s.robots, s.team->estimate(),
                                                  p.future, marginal_of(s));
      ASSERT_TRUE(evaluator) << evaluator.status().to_string();
      const Eigen::Vector2d goal = p.goal.center();
      // The default objective (zero-trace bounds), and weighing uncertainty
      // (the trace lower bounds: the candidates' own, and the copies').
      for (const DecisionOptions& o :
           {certified(), weighing_uncertainty(), copies(weighing_uncertainty())}) {
        if (robots == 2) {
          expect_certified_matches_exhaustive(*evaluator, {{true, goal}, {false, goal}}, 36, o);
          expect_certified_matches_exhaustive(*evaluator, {{true, goal}, {true, goal}}, 36, o);
        } else {
          expect_certified_matches_exhaustive(*evaluator,
                                              {{true, goal}, {false, goal}, {false, goal}}, 216, o);
        }
      }
    }
  }
}

// Three robots, 216 combinations: coordinate descent reaches exhaustive
// search's plan with fewer exact evaluations.
TEST(Plan, CoordinateDescentMatchesExhaustiveOnAThreeRobotTeam) {
  test::TeamFlight s = test::make_setup({.robots = 3});
  const graph::Values current = s.team->estimate();
  test::FlightPlanning p = test::flight_candidates(s, 80.0);
  auto evaluator =
      CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal_of(s));
  ASSERT_TRUE(evaluator) << evaluator.status().to_string();
  const Eigen::Vector2d goal = p.goal.center();
  for (const std::vector<TeamMember>& team :
       {std::vector<TeamMember>{{true, goal}, {false, goal}, {false, goal}},
        std::vector<TeamMember>{{true, goal}, {true, goal}, {false, goal}}}) {
    EXPECT_LT(expect_descent_matches_exhaustive(*evaluator, team, 216), 216);
  }
}

// Threads change nothing but the time: on the three-robot team (an
// evaluator summarised on 3 threads, exhaustive search and coordinate
// descent on 1 and 3), the same choices, the same costs to the bit, and the
// same evaluations in the same order.
TEST(Plan, TheSamePlanOnAnyNumberOfThreads) {
  test::TeamFlight s = test::make_setup({.robots = 3});
  const graph::Values current = s.team->estimate();
  test::FlightPlanning p = test::flight_candidates(s, 80.0);
  const auto marginal = marginal_of(s);
  auto one = CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal, 1);
  auto three = CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal, 3);
  ASSERT_TRUE(one && three);
  EXPECT_FALSE(CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal, 0));
  const Eigen::Vector2d goal = p.goal.center();
  const std::vector<TeamMember> team = {{true, goal}, {false, goal}, {false, goal}};
  // Weighing uncertainty: the own-bounds route, its bounds made as
  // combinations come up (some together, on the threads).
  for (DecisionOptions options : {unhurried(), descent(), certified(), weighing_uncertainty()}) {
    DecisionOptions threaded = options;
    threaded.threads = 3;
    for (PlanningMethod m : {PlanningMethod::kBspMr, PlanningMethod::kExpendableMr}) {
      auto serial = plan(*one, team, m, options);
      auto parallel = plan(*three, team, m, threaded);
      ASSERT_TRUE(serial && parallel);
      EXPECT_EQ(parallel->search.status, PlanStatus::kSolved);
      EXPECT_EQ(parallel->search.choice, serial->search.choice);
      EXPECT_EQ(parallel->search.cost, serial->search.cost);  // bitwise
      EXPECT_EQ(parallel->search.evaluated, serial->search.evaluated);
      EXPECT_EQ(parallel->search.order, serial->search.order);
      EXPECT_EQ(parallel->search.bounds, serial->search.bounds);
      EXPECT_EQ(parallel->search.noiseless_bounds, serial->search.noiseless_bounds);
      EXPECT_EQ(parallel->search.known_map_bounds, serial->search.known_map_bounds);
      if (options.objective.beta_x == weighing_uncertainty().objective.beta_x) {
        EXPECT_EQ(serial->search.bounds, "own trace bounds") << to_string(m);
        EXPECT_GT(serial->search.noiseless_bounds, 0) << to_string(m);
      }
      ASSERT_EQ(parallel->evaluated.size(), serial->evaluated.size());
      for (std::size_t i = 0; i < serial->evaluated.size(); ++i) {
        EXPECT_EQ(parallel->evaluated[i].choice, serial->evaluated[i].choice);
        EXPECT_EQ(parallel->evaluated[i].cost, serial->evaluated[i].cost);
      }
      ASSERT_EQ(parallel->outcomes.size(), 3u);
      for (std::size_t r = 0; r < 3; ++r) {
        EXPECT_EQ(parallel->outcomes[r].position_trace, serial->outcomes[r].position_trace);
      }
    }
  }
  DecisionOptions bad;
  bad.threads = 0;
  EXPECT_NE(bad.validate().message().find("threads"), std::string::npos);
}

// A certified search bounds first with every trace at zero (no belief
// needed): where the combinations those bounds leave against the lowest
// one's cost do not need every candidate, only those are summarised, and
// the plan is exhaustive search's to the bit (choice and cost). With the
// default objective the traces weigh little (alpha_x ~ 1): route lengths
// prune; weighing uncertainty (beta_x = 1 m^2), the zero bounds leave every
// candidate and the trace lower bounds run (the candidates' own, made as
// combinations need them after the noiseless ones; or the copies').
TEST(Plan, CertifiedSearchSummarisesOnlyTheCandidatesItsBoundsLeave) {
  test::TeamFlight s = test::make_setup();
  const graph::Values current = s.team->estimate();
  test::FlightPlanning p = test::flight_candidates(s, 80.0);
  const auto fresh = [&] {
    auto ev = CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal_of(s));
    EXPECT_TRUE(ev) << ev.status().to_string();
    return std::move(*ev);
  };
  const Eigen::Vector2d goal = p.goal.center();
  const std::size_t all = p.candidates[0].size() + p.candidates[1].size();
  struct Case {
    PlanningMethod method;
    DecisionOptions options;
    const char* bounds;
  };
  for (const Case& c :
       {Case{PlanningMethod::kExpendableMr, certified(), "traces at zero"},
        Case{PlanningMethod::kBspMr, certified(), "traces at zero"},
        Case{PlanningMethod::kBspMr, weighing_uncertainty(), "own trace bounds"},
        Case{PlanningMethod::kBspMr, copies(weighing_uncertainty()), "trace lower bounds"}}) {
    const std::vector<TeamMember> team = {{true, goal}, {c.method == PlanningMethod::kBspMr, goal}};
    const CandidateEvaluator ev = fresh();
    EXPECT_EQ(ev.summaries_made(), 0u);
    auto bb = plan(ev, team, c.method, c.options);
    ASSERT_TRUE(bb) << bb.status().to_string();
    EXPECT_EQ(bb->search.status, PlanStatus::kSolved) << bb->search.message;
    EXPECT_TRUE(bb->search.certified);
    EXPECT_EQ(bb->search.bounds, c.bounds) << to_string(c.method);
    const std::size_t made = ev.summaries_made();
    long without_own = bb->search.evaluated;
    if (std::string(c.bounds) == "traces at zero") {
      EXPECT_LT(made, all) << to_string(c.method);
      EXPECT_EQ(bb->search.noiseless_bounds, 0) << "not on traces at zero";
      // Without the own bounds (and so the known-map ones), or without the
      // known-map ones: the same plan, no fewer evaluations or summaries.
      DecisionOptions zero_only = c.options, no_known_map = c.options;
      zero_only.own_bounds_max_prior = 0;
      no_known_map.known_map_bounds = false;
      const CandidateEvaluator plain = fresh(), own_only = fresh();
      auto z = plan(plain, team, c.method, zero_only);
      auto o = plan(own_only, team, c.method, no_known_map);
      ASSERT_TRUE(z) << z.status().to_string();
      ASSERT_TRUE(o) << o.status().to_string();
      EXPECT_EQ(z->search.known_map_bounds, 0);
      EXPECT_EQ(o->search.known_map_bounds, 0);
      for (const SearchResult* other : {&z->search, &o->search}) {
        EXPECT_TRUE(other->certified);
        EXPECT_EQ(other->choice, bb->search.choice) << to_string(c.method);
        EXPECT_EQ(other->cost, bb->search.cost) << to_string(c.method);
        EXPECT_LE(bb->search.evaluated, other->evaluated) << to_string(c.method);
      }
      EXPECT_LE(made, own_only.summaries_made()) << to_string(c.method);
      without_own = z->search.evaluated;
      std::printf("traces at zero, %s: %ld known-map bounds, %zu summarised (%zu without them)\n",
                  to_string(c.method), bb->search.known_map_bounds, made,
                  own_only.summaries_made());
    } else if (std::string(c.bounds) == "own trace bounds") {
      // Made as combinations need them, after the noiseless and the
      // known-map ones: no more summaries than the own bounds of every
      // candidate made first (the form without the cheaper bounds) or than
      // with the noiseless ones alone, the same plan.
      DecisionOptions eager = c.options;
      eager.noiseless_bounds = false;
      eager.known_map_bounds = false;
      const CandidateEvaluator first = fresh();
      auto e = plan(first, team, c.method, eager);
      ASSERT_TRUE(e) << e.status().to_string();
      EXPECT_TRUE(e->search.certified);
      EXPECT_EQ(e->search.bounds, "own trace bounds");
      EXPECT_EQ(first.summaries_made(), all);
      EXPECT_EQ(e->search.noiseless_bounds, 0);
      EXPECT_EQ(e->search.known_map_bounds, 0);
      DecisionOptions noiseless_only = c.options;
      noiseless_only.known_map_bounds = false;
      const CandidateEvaluator second = fresh();
      auto n = plan(second, team, c.method, noiseless_only);
      ASSERT_TRUE(n) << n.status().to_string();
      EXPECT_TRUE(n->search.certified);
      EXPECT_EQ(n->search.known_map_bounds, 0);
      EXPECT_GT(n->search.noiseless_bounds, 0);
      EXPECT_GT(bb->search.noiseless_bounds, 0);
      EXPECT_LE(bb->search.noiseless_bounds, static_cast<long>(all));
      EXPECT_GT(bb->search.known_map_bounds, 0);
      EXPECT_LE(bb->search.known_map_bounds, static_cast<long>(all));
      EXPECT_LT(made, all);
      EXPECT_LE(made, second.summaries_made());
      for (const SearchResult* other : {&e->search, &n->search}) {
        EXPECT_EQ(other->choice, bb->search.choice);
        EXPECT_EQ(other->cost, bb->search.cost);
      }
      std::printf(
          "own route: %zu summarised with known-map bounds (%ld made, %ld noiseless), %zu "
          "with noiseless ones alone (%ld), %zu eager\n",
          made, bb->search.known_map_bounds, bb->search.noiseless_bounds, second.summaries_made(),
          n->search.noiseless_bounds, first.summaries_made());
    } else {
      EXPECT_EQ(made, all);
    }
    DecisionOptions exhaustive = c.options;
    exhaustive.certified = false;
    const CandidateEvaluator other = fresh();
    auto ex = plan(other, team, c.method, exhaustive);
    ASSERT_TRUE(ex);
    EXPECT_EQ(ex->search.evaluated, 36);
    EXPECT_EQ(other.summaries_made(), all);
    EXPECT_EQ(bb->search.choice, ex->search.choice) << to_string(c.method);
    EXPECT_EQ(bb->search.cost, ex->search.cost) << to_string(c.method);
    std::printf(
        "%s: bounds %s, %zu of %zu candidates summarised, %ld of 36 evaluated (%ld without own "
        "bounds)\n",
        to_string(c.method), bb->search.bounds.c_str(), made, all, bb->search.evaluated,
        without_own);
  }
}

// Every table of dense kernels (baseline, AVX2 + FMA, OpenBLAS: they agree
// to rounding, graph/dense_kernels.hpp) makes the same certified plans on
// the test flight: the same choices; costs within the decisions' margins,
// the chosen combination's traces within 10 kappa u of the reference each
// (so within twice that of each other; kappa ~1e8 here: ~1e-8 relative).
TEST(Plan, EveryDenseKernelTableMakesTheSamePlans) {
  test::TeamFlight s = test::make_setup();
  const graph::Values current = s.team->estimate();
  test::FlightPlanning p = test::flight_candidates(s, 80.0);
  const Eigen::Vector2d goal = p.goal.center();
  const CobspDenseKernels& before = graph::dense_kernels();
  const auto tables = graph::available_dense_kernels();
  EXPECT_GE(tables.size(), 2u) << "only the baseline loads here";
  const auto chosen_condition = [](const TeamPlan& t) {
    for (const EvaluatedCombination& e : t.evaluated) {
      if (e.choice == t.search.choice) return e.condition;
    }
    ADD_FAILURE() << "the choice was not evaluated";
    return 0.0;
  };
  struct Case {
    PlanningMethod method;
    DecisionOptions options;
  };
  for (const Case& c : {Case{PlanningMethod::kExpendableMr, weighing_uncertainty()},
                        Case{PlanningMethod::kBspMr, weighing_uncertainty()},
                        Case{PlanningMethod::kBspMr, certified()}}) {
    const std::vector<TeamMember> team = {{true, goal}, {c.method == PlanningMethod::kBspMr, goal}};
    std::optional<TeamPlan> first;
    for (const CobspDenseKernels* k : tables) {
      SCOPED_TRACE(std::string(k->name) + ", " + to_string(c.method));
      graph::set_dense_kernels(*k);
      auto ev =
          CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal_of(s));
      ASSERT_TRUE(ev) << ev.status().to_string();
      auto made = plan(*ev, team, c.method, c.options);
      ASSERT_TRUE(made) << made.status().to_string();
      EXPECT_EQ(made->search.status, PlanStatus::kSolved) << made->search.message;
      if (!first) {
        first = std::move(*made);
        continue;
      }
      EXPECT_EQ(made->search.choice, first->search.choice);
      const double margin = std::max(made->search.margin, first->search.margin);
      EXPECT_GT(margin, 0);
      EXPECT_NEAR(made->search.cost, first->search.cost, 2 * margin * std::abs(first->search.cost));
      const double kappa = std::max(chosen_condition(*made), chosen_condition(*first));
      const double traces = 2 * 10 * kappa * std::numeric_limits<double>::epsilon() / 2;
      EXPECT_GT(kappa, 1);
      ASSERT_EQ(made->outcomes.size(), first->outcomes.size());
      for (std::size_t r = 0; r < first->outcomes.size(); ++r) {
        EXPECT_NEAR(made->outcomes[r].position_trace, first->outcomes[r].position_trace,
                    traces * first->outcomes[r].position_trace);
      }
      std::printf(
          "%s, %s: the baseline's choice; cost within %.1e, traces within %.1e (kappa %.1e)\n",
          k->name, to_string(c.method),
          std::abs(made->search.cost - first->search.cost) / std::abs(first->search.cost),
          std::abs(made->outcomes[0].position_trace - first->outcomes[0].position_trace) /
              first->outcomes[0].position_trace,
          kappa);
    }
  }
  graph::set_dense_kernels(before);
}

// Candidates that are not paths are refused when the evaluator is made,
// naming the robot, candidate and keyframe: no IMU samples into a keyframe,
// a state that is not finite, a sample with dt <= 0.
TEST(Plan, TheEvaluatorRefusesCandidatesThatAreNotPaths) {
  test::TeamFlight s = test::make_setup();
  const graph::Values current = s.team->estimate();
  const test::FlightPlanning p = test::flight_candidates(s, 80.0);
  const auto marginal = marginal_of(s);
  const std::uint32_t robot = p.candidates[1][2].robot;
  const long keyframe = p.candidates[1][2].first_keyframe + 3;
  const std::string where = "robot " + std::to_string(robot) +
                            " candidate 2: candidate path of robot " + std::to_string(robot) +
                            ", keyframe " + std::to_string(keyframe);
  struct Case {
    std::function<void(NominalKeyframe&)> spoil;
    std::string why;
  };
  for (const Case& c :
       {Case{[](NominalKeyframe& k) { k.imu.clear(); }, "no IMU samples"},
        Case{[](NominalKeyframe& k) { k.x.p_WB.y() = std::numeric_limits<double>::quiet_NaN(); },
             "the nominal state is not finite"},
        Case{[](NominalKeyframe& k) { k.imu[4](6) = 0.0; }, "IMU sample 4 is not finite or"}}) {
    auto candidates = p.candidates;
    c.spoil(candidates[1][2].keyframes[3]);
    auto ev = CandidateEvaluator::create(candidates, s.robots, current, p.future, marginal);
    ASSERT_FALSE(ev) << c.why;
    EXPECT_NE(ev.status().message().find(where), std::string::npos) << ev.status().message();
    EXPECT_NE(ev.status().message().find(c.why), std::string::npos) << ev.status().message();
  }
}

// A candidate whose summary fails (finite samples so large that the
// pre-integrated covariance overflows: found only when it is summarised)
// fails the combinations holding it, with its error in the plan's message;
// the plan goes on with the others: exhaustive search's choice and cost to
// the bit among them, by either search, the certified one still certified.
TEST(Plan, ACandidateWhoseSummaryFailsFailsOnlyItsCombinations) {
  test::TeamFlight s = test::make_setup();
  const graph::Values current = s.team->estimate();
  const test::FlightPlanning p = test::flight_candidates(s, 80.0);
  const auto marginal = marginal_of(s);
  const std::size_t broken = 1;  // of robot slot 1
  auto candidates = p.candidates;
  for (int n = 1; n < 3; ++n)
    candidates[1][broken].keyframes[3].imu[n].head<3>().setConstant(1e200);
  const Eigen::Vector2d goal = p.goal.center();
  for (const bool weighing : {false, true}) {
    const DecisionOptions options = weighing ? weighing_uncertainty() : certified();
    for (PlanningMethod m : {PlanningMethod::kExpendableMr, PlanningMethod::kBspMr}) {
      SCOPED_TRACE(std::string(to_string(m)) + (weighing ? ", weighing uncertainty" : ""));
      const std::vector<TeamMember> team = {{true, goal}, {m == PlanningMethod::kBspMr, goal}};
      DecisionOptions exhaustive = options;
      exhaustive.certified = false;
      // The healthy evaluator's exhaustive search, without the broken
      // candidate's combinations: what both searches must find.
      auto healthy =
          CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal);
      ASSERT_TRUE(healthy);
      auto all = plan(*healthy, team, m, exhaustive);
      ASSERT_TRUE(all);
      const EvaluatedCombination* best = nullptr;
      for (const EvaluatedCombination& e : all->evaluated) {
        if (e.choice[1] != broken && (best == nullptr || e.cost < best->cost)) best = &e;
      }
      ASSERT_NE(best, nullptr);
      auto ev = CandidateEvaluator::create(candidates, s.robots, current, p.future, marginal);
      ASSERT_TRUE(ev) << ev.status().to_string();
      auto without = plan(*ev, team, m, exhaustive);
      ASSERT_TRUE(without) << without.status().to_string();
      EXPECT_EQ(without->search.status, PlanStatus::kSolved);
      EXPECT_EQ(without->search.evaluated, 36);
      EXPECT_EQ(without->evaluated.size(), 30u) << "the broken candidate's 6 failed";
      EXPECT_NE(without->search.message.find("some failed: evaluator: robot " +
                                             std::to_string(candidates[1][broken].robot) +
                                             " candidate 1"),
                std::string::npos)
          << without->search.message;
      EXPECT_NE(without->search.message.find("noise covariance is not finite"), std::string::npos)
          << without->search.message;
      EXPECT_EQ(without->search.choice, best->choice);
      EXPECT_EQ(without->search.cost, best->cost);
      // The certified search, certified still: by zero-trace bounds it may
      // prune the broken candidate unsummarised; the trace bounds leave it
      // out of the others' relaxations and bound its own combinations at
      // infinity (or evaluate them, for a robot whose trace is not
      // weighed), and say why.
      auto fresh = CandidateEvaluator::create(candidates, s.robots, current, p.future, marginal);
      ASSERT_TRUE(fresh);
      auto bb = plan(*fresh, team, m, options);
      ASSERT_TRUE(bb) << bb.status().to_string();
      EXPECT_EQ(bb->search.status, PlanStatus::kSolved) << bb->search.message;
      EXPECT_TRUE(bb->search.certified) << bb->search.message;
      EXPECT_EQ(bb->search.choice, best->choice);
      EXPECT_EQ(bb->search.cost, best->cost);
      EXPECT_EQ(bb->search.evaluated + bb->search.pruned, 36);
      if (weighing) {
        EXPECT_EQ(bb->search.bounds, "own trace bounds");
        EXPECT_NE(bb->search.message.find("noise covariance is not finite"), std::string::npos)
            << bb->search.message;
      }
      std::printf("%s%s: %s; %s\n", to_string(m), weighing ? " weighing uncertainty" : "",
                  bb->search.certified ? "certified" : "not certified",
                  bb->search.message.empty() ? "(no message)" : bb->search.message.c_str());
    }
  }
}

TEST(Plan, CertifiedDecisionAgreesWithNaiveExhaustiveSearch) {
  for (double relative_pose_distance : {0.0, 80.0}) {
    test::TeamFlight s = test::make_setup();
    const graph::Values current = s.team->estimate();
    test::FlightPlanning p = test::flight_candidates(s, relative_pose_distance);
    const auto marginal = marginal_of(s);
    auto ev = CandidateEvaluator::create(p.candidates, s.robots, current, p.future, marginal);
    ASSERT_TRUE(ev) << ev.status().to_string();
    const FinalCovariance naive = [&](const std::vector<std::size_t>& c) {
      return naive_final_covariance(s.team->graph(), current, ev->paths(c), s.robots, p.future);
    };
    const FinalCovariance reference = [&](const std::vector<std::size_t>& c) {
      return reference_final_covariance(marginal, current, ev->paths(c), s.robots, p.future);
    };
    const Eigen::Vector2d goal = p.goal.center();
    for (const std::vector<TeamMember>& team :
         {std::vector<TeamMember>{{true, goal}, {false, goal}},
          std::vector<TeamMember>{{true, goal}, {true, goal}}}) {
      for (PlanningMethod m : {PlanningMethod::kBspMr, PlanningMethod::kExpendableMr}) {
        SCOPED_TRACE(std::string(to_string(m)) + ", relative poses within " +
                     std::to_string(relative_pose_distance));
        auto decision = plan(*ev, team, m, weighing_uncertainty());
        auto by_naive = plan_with(*ev, team, m, weighing_uncertainty(), naive);
        ASSERT_TRUE(decision && by_naive);
        ASSERT_TRUE(decision->search.certified);
        EXPECT_FALSE(by_naive->search.certified);
        EXPECT_EQ(by_naive->search.evaluated, 36);
        auto agreement = compare_decisions(*ev, team, m, weighing_uncertainty().objective,
                                           *decision, *by_naive, reference);
        ASSERT_TRUE(agreement) << agreement.status().to_string();
        std::printf("%s: %s (naive %s, reference gap %.1e, naive error %.1e)\n", to_string(m),
                    to_string(agreement->verdict),
                    ::testing::PrintToString(agreement->other_choice).c_str(),
                    agreement->reference_gap, agreement->other_error);
        EXPECT_TRUE(agreement->verdict == DecisionAgreement::Verdict::kSame ||
                    agreement->verdict == DecisionAgreement::Verdict::kTie)
            << to_string(agreement->verdict);
      }
    }
  }
  // Made to disagree: an "other" evaluator whose covariances are the fast
  // one's but a millionth of it on the runner-up chooses the runner-up;
  // the reference (the fast evaluator) says the decision was right, and,
  // the plans swapped, that it was wrong.
  test::TeamFlight s = test::make_setup();
  test::FlightPlanning p = test::flight_candidates(s, 0.0);
  auto ev = CandidateEvaluator::create(p.candidates, s.robots, s.team->estimate(), p.future,
                                       marginal_of(s));
  ASSERT_TRUE(ev);
  const std::vector<TeamMember> team = {{true, p.goal.center()}, {false, p.goal.center()}};
  const FinalCovariance fast = [&](const std::vector<std::size_t>& c) -> Result<Eigen::MatrixXd> {
    auto P = ev->final_covariance(c);
    if (!P) return P.status();
    return P->covariance;
  };
  auto decision = plan(*ev, team, PlanningMethod::kBspMr, weighing_uncertainty());
  DecisionOptions all = weighing_uncertainty();
  all.certified = false;
  auto exhaustive = plan(*ev, team, PlanningMethod::kBspMr, all);
  ASSERT_TRUE(decision && exhaustive);
  std::vector<std::size_t> target;
  double runner_up = std::numeric_limits<double>::infinity();
  for (const EvaluatedCombination& e : exhaustive->evaluated) {
    if (e.choice != decision->search.choice && e.cost < runner_up) {
      runner_up = e.cost;
      target = e.choice;
    }
  }
  const FinalCovariance skewed = [&](const std::vector<std::size_t>& c) -> Result<Eigen::MatrixXd> {
    auto P = fast(c);
    if (P && c == target) *P *= 1e-6;
    return P;
  };
  auto other = plan_with(*ev, team, PlanningMethod::kBspMr, weighing_uncertainty(), skewed);
  ASSERT_TRUE(other);
  ASSERT_EQ(other->search.choice, target);
  const ObjectiveOptions objective = weighing_uncertainty().objective;
  auto right =
      compare_decisions(*ev, team, PlanningMethod::kBspMr, objective, *decision, *other, fast);
  ASSERT_TRUE(right);
  EXPECT_EQ(right->verdict, DecisionAgreement::Verdict::kOtherWrong);
  EXPECT_LT(right->reference_gap, 0.0);
  EXPECT_GT(right->other_error, -right->reference_gap / 2);  // its error explains its choice
  // Swapped: the skewed plan against the fast exhaustive one.
  auto wrong =
      compare_decisions(*ev, team, PlanningMethod::kBspMr, objective, *other, *exhaustive, fast);
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->verdict, DecisionAgreement::Verdict::kDecisionWrong);
  // Within twice the decision's margin a tie, beyond it not.
  std::printf("the runner-up's gap: %.2e\n", wrong->reference_gap);
  for (double half : {0.51, 0.49}) {
    TeamPlan loose = *other;
    loose.search.margin = half * wrong->reference_gap;
    auto tie =
        compare_decisions(*ev, team, PlanningMethod::kBspMr, objective, loose, *exhaustive, fast);
    ASSERT_TRUE(tie);
    EXPECT_EQ(tie->verdict, half > 0.5 ? DecisionAgreement::Verdict::kTie
                                       : DecisionAgreement::Verdict::kDecisionWrong);
  }
  // The other plan must be exhaustive (it holds the decision's choice).
  TeamPlan partial = *exhaustive;
  partial.evaluated.clear();
  EXPECT_FALSE(
      compare_decisions(*ev, team, PlanningMethod::kBspMr, objective, *other, partial, fast));
  // And finished: one its time limit cut short is no check, even where it
  // chose the same.
  DecisionOptions hurried = weighing_uncertainty();
  hurried.time_limit = 0;
  auto cut = plan_with(*ev, team, PlanningMethod::kBspMr, hurried, fast);
  ASSERT_TRUE(cut);
  EXPECT_NE(cut->search.status, PlanStatus::kSolved);
  TeamPlan cut_same = *cut;
  cut_same.search.choice = decision->search.choice;
  auto refused =
      compare_decisions(*ev, team, PlanningMethod::kBspMr, objective, *decision, cut_same, fast);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("not a complete exhaustive search"), std::string::npos)
      << refused.status().message();
  EXPECT_FALSE(combination_cost(*ev, team, PlanningMethod::kBspMr, objective, {0, 99}, fast));
  // A reference that is not finite is an error, not a verdict.
  const FinalCovariance not_finite = [&](const std::vector<std::size_t>& c) {
    auto P = fast(c);
    if (P) P->setConstant(std::numeric_limits<double>::quiet_NaN());
    return P;
  };
  auto nan = compare_decisions(*ev, team, PlanningMethod::kBspMr, objective, *decision, *other,
                               not_finite);
  ASSERT_FALSE(nan);
  EXPECT_NE(nan.status().message().find("not finite"), std::string::npos);
}

}  // namespace
}  // namespace cobsp::planning

namespace cobsp::planning {
namespace {

// Re-planning on a new belief watches the weights the cost uses.
TEST(Plan, AdaptiveWeightsUsedFollowTheMethod) {
  ObjectiveOptions o;
  const auto used = [&](PlanningMethod m, bool strategic) {
    const AdaptiveWeightsUsed u = adaptive_weights_used(m, strategic, o);
    return std::make_pair(u.alpha_x, u.alpha_c);
  };
  EXPECT_EQ(used(PlanningMethod::kShortestPath, true), std::make_pair(false, false));
  EXPECT_EQ(used(PlanningMethod::kBsp, true), std::make_pair(true, false));
  EXPECT_EQ(used(PlanningMethod::kBspCalib, true), std::make_pair(true, true));
  EXPECT_EQ(used(PlanningMethod::kBspMr, false), std::make_pair(true, false));
  EXPECT_EQ(used(PlanningMethod::kExpendableMr, true), std::make_pair(true, false));
  EXPECT_EQ(used(PlanningMethod::kExpendableMr, false), std::make_pair(false, false));
  o.bsp_mr_fixed_weights = true;
  EXPECT_EQ(used(PlanningMethod::kBspMr, true), std::make_pair(false, false));
  o.alpha_from = AlphaFrom::kCandidate;
  EXPECT_EQ(used(PlanningMethod::kBspCalib, true), std::make_pair(false, false));
}

}  // namespace
}  // namespace cobsp::planning
