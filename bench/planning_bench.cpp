// Candidate evaluation on E5 (sim/scenarios/e5_expendable_vs_bsp_mr.json,
// 'full'): two robots at keyframe 0, 20 candidates each (10 straight, 10
// through the known region), 400 combinations; and the same later in the
// passive flight (keyframes 60 and 120), on a belief with a history. The
// fast evaluator (condense the belief, summarise every candidate, solve
// each combination on its boundary) against the naive one (copy the
// graph, add the combination's future factors, factor it, recover the
// marginal), in the same run. The naive one is timed on a sample of
// combinations and reported per combination; the cost difference over that
// sample is a counter.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <optional>

#include "cobsp_sim/closed_loop.hpp"
#include "core/parallel.hpp"
#include "graph/batch_solver.hpp"
#include "graph/dense_kernels.hpp"

namespace {

using namespace cobsp;

using E5 = sim::PlanningSnapshot;

// The snapshot's belief factored once, as the closed loop's incremental
// smoother holds its factor: the evaluator's joint marginal is then the
// same selected inversion (SparseCholesky::inverse_block) the closed loop
// runs, without the batch re-factorisation TeamEstimator::joint_marginal
// makes per call in batch mode (the snapshot is batch so that the naive
// evaluator re-linearises at its estimate).
planning::CandidateEvaluator::JointMarginal factored_marginal(const E5& s) {
  static std::map<const E5*, std::shared_ptr<const graph::Marginals>> factored;
  auto& slot = factored[&s];
  if (!slot) {
    auto m = graph::Marginals::compute(s.team->graph(), s.team->estimate());
    COBSP_CHECK(static_cast<bool>(m), "the snapshot's marginals");
    slot = std::make_shared<const graph::Marginals>(std::move(*m));
  }
  return [m = slot](const std::vector<graph::Key>& keys) -> Result<Eigen::MatrixXd> {
    return m->joint(keys);
  };
}

// E5 with both robots planned at `keyframe`: keyframe 0 is every robot's
// prior and first observations; later ones come after the scenario's
// passive flight so far (robot 1 straight east, robot 2 via the known
// region), where the naive evaluator re-factors the history too.
const E5& e5(int keyframe = 0) {
  static std::map<int, std::unique_ptr<E5>> built;  // benchmarks run one at a time
  auto& slot = built[keyframe];
  if (slot) return *slot;
  auto base = sim::load_scenario(std::string(COBSP_SCENARIO_DIR) + "/e5_expendable_vs_bsp_mr.json");
  COBSP_CHECK(static_cast<bool>(base), "E5 scenario loads");
  auto snapshot = sim::planning_snapshot(*sim::with_variant(*base, "full"), keyframe);
  COBSP_CHECK(static_cast<bool>(snapshot),
              "E5 planning problem at keyframe " + std::to_string(keyframe));
  slot = std::move(*snapshot);
  (void)factored_marginal(*slot);  // factored here, outside any timing
  return *slot;
}

// The keyframes the evaluators are measured at.
void at_keyframes(benchmark::internal::Benchmark* b) {
  b->ArgName("keyframe")->Arg(0)->Arg(60)->Arg(120);
}

Result<planning::CandidateEvaluator> make_evaluator(
    const E5& s, planning::CandidateEvaluator::Route route =
                     planning::CandidateEvaluator::Route::kConditionals) {
  return planning::CandidateEvaluator::create(s.problem.candidates, s.robots, s.team->estimate(),
                                              s.problem.future, factored_marginal(s), 1, route);
}

// The dense kernels a benchmark runs on: 0 the baseline (any x86-64), 1
// AVX2 + FMA (a dispatched module), 2 OpenBLAS (loaded at run time), 3
// AVX-512 (the other dispatched module; the default where the CPU has it,
// else 1). False when they are not available here.
bool use_kernels(benchmark::State& state, long which) {
  if (which == 0) {
    graph::set_dense_kernels(graph::baseline_dense_kernels());
    return true;
  }
  std::string why;
  const CobspDenseKernels* table = which == 1   ? graph::avx2_dense_kernels(&why)
                                   : which == 3 ? graph::avx512_dense_kernels(&why)
                                                : graph::openblas_dense_kernels(&why);
  if (table == nullptr) {
    const char* what = which == 1 ? "AVX2 + FMA" : which == 3 ? "AVX-512" : "OpenBLAS";
    state.SkipWithError((std::string(what) + " kernels: " + why).c_str());
    return false;
  }
  graph::set_dense_kernels(*table);
  state.SetLabel(table->name);
  return true;
}

// Every combination, set-up included, by either route (route 0: the
// candidates' conditionals, the default; 1: the whole boundary system) on
// any of the kernels.
// Every combination's final covariance; how many.
std::size_t evaluate_all(const planning::CandidateEvaluator& ev) {
  std::size_t combos = 0;
  for (std::size_t a = 0; a < ev.candidate_count(0); ++a) {
    for (std::size_t b = 0; b < ev.candidate_count(1); ++b) {
      auto P = ev.final_covariance({a, b});
      COBSP_CHECK(static_cast<bool>(P), "combination");
      benchmark::DoNotOptimize(P->covariance.data());
      ++combos;
    }
  }
  return combos;
}

void BM_FastAllCombinations(benchmark::State& state) {
  const E5& s = e5(static_cast<int>(state.range(0)));
  const auto route = static_cast<planning::CandidateEvaluator::Route>(state.range(1));
  if (!use_kernels(state, state.range(2))) return;
  std::size_t combos = 0;
  for (auto _ : state) {
    auto ev = make_evaluator(s, route);
    COBSP_CHECK(static_cast<bool>(ev), "evaluator");
    combos = evaluate_all(*ev);
    state.counters["largest_boundary"] = ev->largest_boundary().value();
  }
  state.counters["combinations"] = static_cast<double>(combos);
  graph::set_dense_kernels(graph::default_dense_kernels());
}
BENCHMARK(BM_FastAllCombinations)
    ->ArgNames({"keyframe", "route", "kernels"})
    ->ArgsProduct({{0, 60, 120}, {0, 1}, {0, 1, 2, 3}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// The combinations alone (issue 20's "after set-up" row): the evaluator
// and all 40 summaries made with the timer paused, then every combination
// (the conditionals made on first use inside it, as in a plan).
void BM_FastAllCombinationsAfterSetUp(benchmark::State& state) {
  const E5& s = e5(static_cast<int>(state.range(0)));
  if (!use_kernels(state, state.range(1))) return;
  std::size_t combos = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto ev = std::make_unique<Result<planning::CandidateEvaluator>>(make_evaluator(s));
    COBSP_CHECK(static_cast<bool>(*ev), "evaluator");
    COBSP_CHECK((*ev)->summarise_all().is_ok(), "summaries");
    state.ResumeTiming();
    combos = evaluate_all(**ev);
    state.PauseTiming();
    ev.reset();  // its teardown untimed
    state.ResumeTiming();
  }
  state.counters["combinations"] = static_cast<double>(combos);
  graph::set_dense_kernels(graph::default_dense_kernels());
}
BENCHMARK(BM_FastAllCombinationsAfterSetUp)
    ->ArgNames({"keyframe", "kernels"})
    ->ArgsProduct({{0, 60, 120}, {0, 1, 2, 3}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// The evaluator's set-up alone: the condensed belief (the current joint
// marginal on every key a candidate touches) and, with summaries 1, all 40
// candidates' summaries (made on first need otherwise: what a certified
// search does not prune).
void BM_FastSetUp(benchmark::State& state) {
  const E5& s = e5(static_cast<int>(state.range(0)));
  if (!use_kernels(state, state.range(1))) return;
  const bool summaries = state.range(2) != 0;
  for (auto _ : state) {
    auto ev = make_evaluator(s);
    COBSP_CHECK(static_cast<bool>(ev), "evaluator");
    if (summaries) COBSP_CHECK(ev->summarise_all().is_ok(), "summaries");
    benchmark::DoNotOptimize(&ev);
  }
  graph::set_dense_kernels(graph::default_dense_kernels());
}
BENCHMARK(BM_FastSetUp)
    ->ArgNames({"keyframe", "kernels", "summaries"})
    ->ArgsProduct({{0, 60, 120}, {0, 1, 2, 3}, {1, 0}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);

// A whole BSP-MR plan (set-up + the 400 combinations through the decision
// layer) on 1 and on 2 threads, same run: the plan is the same (tested);
// the ratio of the two times is what the threads buy on this machine.
void BM_PlanThreads(benchmark::State& state) {
  const E5& s = e5();
  const int threads = static_cast<int>(state.range(0));
  planning::DecisionOptions options;
  options.time_limit = 3600;  // s
  options.threads = threads;
  options.certified = false;  // every combination: what threads share
  for (auto _ : state) {
    auto ev =
        planning::CandidateEvaluator::create(s.problem.candidates, s.robots, s.team->estimate(),
                                             s.problem.future, factored_marginal(s), threads);
    COBSP_CHECK(static_cast<bool>(ev), "evaluator");
    auto p = planning::plan(*ev, s.problem.members, planning::PlanningMethod::kBspMr, options);
    COBSP_CHECK(p && p->search.evaluated == 400, "plan of 400 combinations");
    benchmark::DoNotOptimize(p->search.cost);
  }
  state.counters["threads"] = threads;
  state.counters["hardware_threads"] = hardware_threads();
}
BENCHMARK(BM_PlanThreads)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3);

// Naive, per combination, over a sample of 8 combinations (a, 3a mod 20),
// with the largest relative difference in the position and bias traces.
void BM_NaivePerCombination(benchmark::State& state) {
  const E5& s = e5(static_cast<int>(state.range(0)));
  auto ev = make_evaluator(s);
  COBSP_CHECK(static_cast<bool>(ev), "evaluator");
  COBSP_CHECK(ev->candidate_count(0) >= 8, "8 candidates of robot 1 to sample");
  double worst = 0;
  for (auto _ : state) {
    for (std::size_t a = 0; a < 8; ++a) {
      const std::size_t b = (3 * a) % ev->candidate_count(1);
      const std::vector<const planning::CandidatePath*> paths = {&ev->candidate(0, a),
                                                                 &ev->candidate(1, b)};
      auto naive = planning::naive_final_covariance(s.team->graph(), s.team->estimate(), paths,
                                                    s.robots, s.problem.future);
      COBSP_CHECK(static_cast<bool>(naive), "naive");
      state.PauseTiming();
      auto fast = ev->final_covariance({a, b});
      for (int r = 0; r < 2; ++r) {
        for (int o : {0, 12}) {
          const double t = naive->block<3, 3>(15 * r + o, 15 * r + o).trace();
          worst = std::max(
              worst,
              std::abs(fast->covariance.block<3, 3>(15 * r + o, 15 * r + o).trace() - t) / t);
        }
      }
      state.ResumeTiming();
    }
  }
  state.counters["seconds_per_combination"] =
      benchmark::Counter(8.0 * static_cast<double>(state.iterations()),
                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["cost_rel_diff"] = worst;
}
BENCHMARK(BM_NaivePerCombination)
    ->Apply(at_keyframes)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);

// The scenario's objective, no time limit to hit.
planning::DecisionOptions decision_options(const E5& s) {
  planning::DecisionOptions options;
  options.objective = s.scenario.planning.objective;
  options.time_limit = 3600;  // s
  return options;
}

// A whole decision, set-up included (the evaluator made from the belief,
// then the plan): the certified search (trace bounds, best-first) against
// exhaustive search of every combination, in the same run. Counters: the
// combinations evaluated, and whether both chose the same; on each of the
// dense kernels (kernels 0: the baseline, 1: the dispatched AVX2 + FMA,
// 2: OpenBLAS). certified 1: the default (the noiseless lower trace bounds,
// then the known-map ones, then the candidates' own, made as combinations
// come up), 2: the copies' trace lower bounds instead, 3: without the
// noiseless and known-map bounds (the own ones of every candidate made
// first, the default before 2026-12-24), 4: without the known-map bounds
// (the default before 2026-12-25), 0: exhaustive.
void BM_Decision(benchmark::State& state) {
  const E5& s = e5(static_cast<int>(state.range(0)));
  const auto method = static_cast<planning::PlanningMethod>(state.range(1));
  planning::DecisionOptions options = decision_options(s);
  options.certified = state.range(2) != 0;
  if (state.range(2) == 2) options.lower_trace_bounds = planning::LowerTraceBounds::kCopies;
  if (state.range(2) == 3) options.noiseless_bounds = false;
  if (state.range(2) == 3 || state.range(2) == 4) options.known_map_bounds = false;
  planning::DecisionOptions exhaustive = options;
  exhaustive.certified = false;
  if (!use_kernels(state, state.range(3))) return;
  long evaluated = 0, noiseless = 0, known_map = 0;
  std::size_t summarised = 0;
  int route = -1;
  bool same = true;
  for (auto _ : state) {
    auto ev = make_evaluator(s);
    COBSP_CHECK(static_cast<bool>(ev), "evaluator");
    auto plan = planning::plan(*ev, s.problem.members, method, options);
    COBSP_CHECK(plan && plan->search.status == planning::PlanStatus::kSolved, "a solved plan");
    evaluated = plan->search.evaluated;
    noiseless = plan->search.noiseless_bounds;
    known_map = plan->search.known_map_bounds;
    summarised = ev->summaries_made();
    route = plan->search.bounds == "traces at zero"     ? 0
            : plan->search.bounds == "own trace bounds" ? 1
                                                        : 2;
    state.PauseTiming();
    auto all = planning::plan(*ev, s.problem.members, method, exhaustive);
    COBSP_CHECK(static_cast<bool>(all), "exhaustive plan");
    same = same && all->search.choice == plan->search.choice;
    state.counters["ties"] = static_cast<double>(plan->search.ties.size());
    state.ResumeTiming();
  }
  state.counters["evaluated"] = static_cast<double>(evaluated);
  // Candidates summarised by the decision (of 40), and its bounds: 0 traces
  // at zero, 1 the candidates' own trace lower bounds, 2 the copies' (-1:
  // exhaustive).
  state.counters["summarised"] = static_cast<double>(summarised);
  state.counters["noiseless_bounds"] = static_cast<double>(noiseless);
  state.counters["known_map_bounds"] = static_cast<double>(known_map);
  state.counters["bounds"] = options.certified ? route : -1;
  state.counters["same_choice"] = same ? 1 : 0;
  graph::set_dense_kernels(graph::default_dense_kernels());
}
// Every keyframe and method: certified and exhaustive on every kernel
// table, the copies' bounds, the own bounds without the cheaper ones and
// without the known-map ones on AVX2 + FMA.
void decision_args(benchmark::internal::Benchmark* b) {
  b->ArgNames({"keyframe", "method", "certified", "kernels"});
  for (long keyframe : {0, 60, 120}) {
    for (auto method :
         {planning::PlanningMethod::kExpendableMr, planning::PlanningMethod::kBspMr}) {
      const auto m = static_cast<long>(method);
      for (long certified : {1, 0}) {
        for (long kernels : {0, 1, 2, 3}) b->Args({keyframe, m, certified, kernels});
      }
      b->Args({keyframe, m, 2, 1});
      b->Args({keyframe, m, 3, 1});
      b->Args({keyframe, m, 4, 1});
    }
  }
}
BENCHMARK(BM_Decision)->Apply(decision_args)->Unit(benchmark::kMillisecond)->Iterations(1);

// The naive baseline of the decision: exhaustive search with every
// combination by the naive evaluator (the whole graph re-factored per
// combination), timed; then the certified decision against it
// (planning::compare_decisions: where they differ, the extended-precision
// reference judges). Counters: verdict (0 same, 1 tie, 2 naive wrong,
// 3 certified wrong), the reference gap and the naive error on the two.
void BM_NaiveExhaustiveDecision(benchmark::State& state) {
  const E5& s = e5(static_cast<int>(state.range(0)));
  const auto method = static_cast<planning::PlanningMethod>(state.range(1));
  planning::DecisionOptions options = decision_options(s);
  auto ev = make_evaluator(s);
  COBSP_CHECK(static_cast<bool>(ev), "evaluator");
  const graph::Values current = s.team->estimate();
  const planning::FinalCovariance naive = [&](const std::vector<std::size_t>& c) {
    return planning::naive_final_covariance(s.team->graph(), current, ev->paths(c), s.robots,
                                            s.problem.future);
  };
  std::optional<planning::TeamPlan> by_naive;
  for (auto _ : state) {
    auto p = planning::plan_with(*ev, s.problem.members, method, options, naive);
    COBSP_CHECK(p && p->search.status == planning::PlanStatus::kSolved, "the naive plan");
    by_naive = std::move(*p);
  }
  auto decision = planning::plan(*ev, s.problem.members, method, options);
  COBSP_CHECK(decision && decision->search.certified, "a certified decision");
  const planning::FinalCovariance reference = [&](const std::vector<std::size_t>& c) {
    return planning::reference_final_covariance(
        [&](const std::vector<graph::Key>& keys) { return s.team->joint_marginal(keys); }, current,
        ev->paths(c), s.robots, s.problem.future);
  };
  auto agreement = planning::compare_decisions(*ev, s.problem.members, method, options.objective,
                                               *decision, *by_naive, reference);
  COBSP_CHECK(static_cast<bool>(agreement), "the decisions compared");
  state.counters["evaluated"] = static_cast<double>(by_naive->search.evaluated);
  state.counters["verdict"] = static_cast<double>(agreement->verdict);
  state.counters["reference_gap"] = agreement->reference_gap;
  state.counters["naive_error"] = agreement->other_error;
}
BENCHMARK(BM_NaiveExhaustiveDecision)
    ->ArgNames({"keyframe", "method"})
    ->ArgsProduct({{0, 60, 120},
                   {static_cast<long>(planning::PlanningMethod::kExpendableMr),
                    static_cast<long>(planning::PlanningMethod::kBspMr)}})
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

// Both evaluators against the extended-precision reference
// (reference_final_covariance: the combination's whitened Jacobians, square
// root, long double), on four combinations (straight / via for each robot).
// Prints the relative error of each robot's position and
// accelerometer-bias trace (the test sim/evaluator_accuracy_test.cpp checks
// them against the bound).
void BM_AgainstExtendedPrecision(benchmark::State& state) {
  const E5& s = e5();
  auto ev = make_evaluator(s);
  COBSP_CHECK(static_cast<bool>(ev), "evaluator");
  for (auto _ : state) {
    for (const auto& [a, b] :
         {std::pair<std::size_t, std::size_t>{0, 0}, {0, 12}, {12, 0}, {12, 12}}) {
      const std::vector<const planning::CandidatePath*> paths = {&ev->candidate(0, a),
                                                                 &ev->candidate(1, b)};
      const graph::Values current = s.team->estimate();
      auto reference = planning::reference_final_covariance(
          [&](const std::vector<graph::Key>& keys) { return s.team->joint_marginal(keys); },
          current, paths, s.robots, s.problem.future);
      COBSP_CHECK(static_cast<bool>(reference), "extended-precision reference");
      const Eigen::MatrixXd& ref = *reference;
      auto fast = ev->final_covariance({a, b});
      auto naive = planning::naive_final_covariance(s.team->graph(), current, paths, s.robots,
                                                    s.problem.future);
      COBSP_CHECK(fast && naive, "both evaluators");
      for (int r = 0; r < 2; ++r) {
        for (const auto& [o_block, name] : {std::pair{0, "position"}, {12, "accel bias"}}) {
          const auto trace = [&](const Eigen::MatrixXd& P) {
            return P.block<3, 3>(15 * r + o_block, 15 * r + o_block).trace();
          };
          const double t = trace(ref);
          std::printf("combination (%zu, %zu), robot %d %s trace: fast %.1e, naive %.1e\n", a, b,
                      r + 1, name, std::abs(trace(fast->covariance) - t) / t,
                      std::abs(trace(*naive) - t) / t);
        }
      }
    }
  }
}
BENCHMARK(BM_AgainstExtendedPrecision)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

// How tight the two lower trace bounds are on E5: per candidate, each bound
// over the least trace that candidate has in any combination (1: exact),
// the smallest and largest ratio over all candidates of both robots. Not a
// timing (one iteration; docs/planning.md quotes the ratios).
void BM_TraceBoundTightness(benchmark::State& state) {
  const E5& s = e5(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto ev = make_evaluator(s);
    COBSP_CHECK(static_cast<bool>(ev), "evaluator");
    const std::size_t n0 = ev->candidate_count(0), n1 = ev->candidate_count(1);
    std::vector<std::vector<double>> least = {std::vector<double>(n0, 1e300),
                                              std::vector<double>(n1, 1e300)};
    for (std::size_t a = 0; a < n0; ++a) {
      for (std::size_t b = 0; b < n1; ++b) {
        auto P = ev->final_covariance({a, b});
        COBSP_CHECK(static_cast<bool>(P), "combination");
        least[0][a] = std::min(least[0][a], P->covariance.block<3, 3>(0, 0).trace());
        least[1][b] = std::min(least[1][b], P->covariance.block<3, 3>(15, 15).trace());
      }
    }
    double own_lo = 1e300, own_hi = 0, copies_lo = 1e300, copies_hi = 0;
    for (std::size_t r = 0; r < 2; ++r) {
      for (std::size_t i = 0; i < least[r].size(); ++i) {
        auto own = ev->position_trace_own_lower_bound(r, i);
        auto copies = ev->position_trace_lower_bound(r, i);
        COBSP_CHECK(own && copies, "both bounds");
        own_lo = std::min(own_lo, own->lower / least[r][i]);
        own_hi = std::max(own_hi, own->lower / least[r][i]);
        copies_lo = std::min(copies_lo, copies->lower / least[r][i]);
        copies_hi = std::max(copies_hi, copies->lower / least[r][i]);
      }
    }
    state.counters["own_min"] = own_lo;
    state.counters["own_max"] = own_hi;
    state.counters["copies_min"] = copies_lo;
    state.counters["copies_max"] = copies_hi;
  }
}
BENCHMARK(BM_TraceBoundTightness)->Apply(at_keyframes)->Unit(benchmark::kSecond)->Iterations(1);
