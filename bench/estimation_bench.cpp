// Estimation core speed, each against a baseline measured in the same run:
// - pre-integration (9x9 and 15x15 covariance, bias Jacobians) per sample,
//   against a plain dense 9x9 propagation P = A P A^T + ... written
//   without exploiting A's structure;
// - batch LM solve and marginals on the reference graphs;
// - the per-keyframe update of the incremental smoother against a
//   warm-started batch re-solve of the same graph, at 100, 300 and 1000
//   keyframes, for one robot and two.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <random>

#include "geometry/so3.hpp"
#include "graph/batch_solver.hpp"
#include "graph/incremental_smoother.hpp"
#include "graph/keyframe_updates.hpp"
#include "imu/preintegrated_imu.hpp"
#include "io/raw_case.hpp"
#include "io/reference_case.hpp"

namespace cobsp::bench {
namespace {

using geometry::Vector3;

std::vector<Eigen::Matrix<double, 6, 1>> samples(int n) {
  std::mt19937 g(3);
  std::normal_distribution<double> d(0.0, 1.0);
  std::vector<Eigen::Matrix<double, 6, 1>> s(n);
  for (auto& x : s) {
    x << 0.3 * d(g), 0.3 * d(g), 9.81 + 0.1 * d(g), 0.05 * d(g), 0.05 * d(g), 0.1 * d(g);
  }
  return s;
}

void BM_Preintegrate(benchmark::State& state, imu::PreintegratedImu::Covariance mode) {
  const auto s = samples(100);  // one keyframe at 100 Hz
  for (auto _ : state) {
    imu::PreintegratedImu pim(imu::ImuNoise{}, geometry::ImuCalibration{}, mode);
    for (const auto& x : s) (void)pim.integrate(x.head<3>(), x.tail<3>(), 0.01);
    benchmark::DoNotOptimize(mode == imu::PreintegratedImu::Covariance::kCombined
                                 ? pim.combined_covariance().data()
                                 : pim.covariance().data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(s.size()));
}
BENCHMARK_CAPTURE(BM_Preintegrate, delta_9x9, imu::PreintegratedImu::Covariance::kDelta);
BENCHMARK_CAPTURE(BM_Preintegrate, delta_and_combined_15x15,
                  imu::PreintegratedImu::Covariance::kDeltaAndCombined);
// The estimator's and the planner's path: the combined covariance alone
// (every factor they build is a CombinedImuFactor).
BENCHMARK_CAPTURE(BM_Preintegrate, combined_15x15, imu::PreintegratedImu::Covariance::kCombined);

// Baseline: the textbook dense propagation of the 9x9 only (no 15x15, no
// bias Jacobians): what "pre-integration with covariance" costs naively.
void BM_PreintegrateDenseBaseline(benchmark::State& state) {
  namespace so3 = geometry::so3;
  const auto s = samples(100);
  for (auto _ : state) {
    Eigen::Matrix<double, 9, 1> d = Eigen::Matrix<double, 9, 1>::Zero();
    Eigen::Matrix<double, 9, 9> P = Eigen::Matrix<double, 9, 9>::Zero();
    for (const auto& x : s) {
      const double dt = 0.01;
      const Vector3 th = d.head<3>();
      const Eigen::Matrix3d R = so3::exp(th), Jr_inv = so3::right_jacobian_inverse(th);
      Eigen::Matrix<double, 9, 9> A = Eigen::Matrix<double, 9, 9>::Identity();
      Eigen::Matrix<double, 9, 3> B = Eigen::Matrix<double, 9, 3>::Zero(), C = B;
      const Eigen::Matrix3d da = R * so3::hat(-x.head<3>()) * so3::right_jacobian(th);
      A.block<3, 3>(0, 0) -=
          Jr_inv * so3::right_jacobian_times_derivative(th, Jr_inv * x.tail<3>()) * dt;
      A.block<3, 3>(3, 0) = da * 0.5 * dt * dt;
      A.block<3, 3>(3, 6) = Eigen::Matrix3d::Identity() * dt;
      A.block<3, 3>(6, 0) = da * dt;
      B.block<3, 3>(3, 0) = R * 0.5 * dt * dt;
      B.block<3, 3>(6, 0) = R * dt;
      C.block<3, 3>(0, 0) = Jr_inv * dt;
      P = A * P * A.transpose() + B * (1e-6 / dt) * B.transpose() + C * (1e-8 / dt) * C.transpose();
      d.head<3>() += Jr_inv * x.tail<3>() * dt;
      d.segment<3>(3) += d.tail<3>() * dt + R * x.head<3>() * 0.5 * dt * dt;
      d.tail<3>() += R * x.head<3>() * dt;
    }
    benchmark::DoNotOptimize(P);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<long>(s.size()));
}
BENCHMARK(BM_PreintegrateDenseBaseline);

const io::ReferenceCase& reference(const std::string& name) {
  static std::map<std::string, io::ReferenceCase> cache;
  auto it = cache.find(name);
  if (it == cache.end()) {
    auto rc = io::load_reference_case(std::string(COBSP_REFERENCE_DIR) + "/" + name);
    if (!rc) {
      std::fprintf(stderr, "%s\n", rc.status().to_string().c_str());
      std::abort();
    }
    it = cache.emplace(name, std::move(rc).value()).first;
  }
  return it->second;
}

void BM_BatchSolve(benchmark::State& state, const char* name) {
  const io::ReferenceCase& rc = reference(name);
  for (auto _ : state) {
    graph::Values v = rc.initial;
    benchmark::DoNotOptimize(graph::solve(rc.graph, v));
  }
}
BENCHMARK_CAPTURE(BM_BatchSolve, small_case, "small_case")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BatchSolve, two_robot_case, "two_robot_case")->Unit(benchmark::kMillisecond);

// Linearisation of the 300-keyframe scenario_full graph (13719 factors):
// building H's pattern each time against reusing it (what LM iterations do).
const estimation::VisualInertialEstimator& scenario_300() {
  static std::unique_ptr<estimation::VisualInertialEstimator> est;
  if (!est) {
    auto rc = io::load_raw_case(std::string(COBSP_REFERENCE_DIR) + "/scenario_full");
    if (!rc) std::abort();
    est = std::make_unique<estimation::VisualInertialEstimator>(rc->options, rc->landmarks);
    (void)est->initialize(rc->x0, rc->pixels[0]);
    for (int kf = 1; kf < 300; ++kf) {
      for (int k = 100 * (kf - 1); k < 100 * kf; ++k) {
        (void)est->feed_imu(rc->imu[k].head<3>(), rc->imu[k].tail<3>(), 0.01);
      }
      (void)est->add_keyframe(rc->pixels[kf]);
    }
  }
  return *est;
}

void BM_LinearizeBuildingPattern(benchmark::State& state) {
  const auto& est = scenario_300();
  const graph::Values values = est.estimate();
  const graph::Ordering o = graph::Ordering::of(values);
  for (auto _ : state) benchmark::DoNotOptimize(graph::linearize(est.graph(), values, o));
}
BENCHMARK(BM_LinearizeBuildingPattern)->Unit(benchmark::kMillisecond);

void BM_LinearizeReusingPattern(benchmark::State& state) {
  const auto& est = scenario_300();
  const graph::Values values = est.estimate();
  const graph::Ordering o = graph::Ordering::of(values);
  const graph::Linearizer lin(est.graph(), o);
  for (auto _ : state) benchmark::DoNotOptimize(lin.linearize(values));
}
BENCHMARK(BM_LinearizeReusingPattern)->Unit(benchmark::kMillisecond);

void BM_Factorize300(benchmark::State& state) {
  const auto& est = scenario_300();
  const graph::Ordering o = graph::Ordering::of(est.estimate());
  const graph::LinearSystem sys = graph::linearize(est.graph(), est.estimate(), o);
  graph::SparseCholesky c;
  (void)c.factorize(sys.H);  // symbolic analysis once
  for (auto _ : state) benchmark::DoNotOptimize(c.factorize(sys.H));
}
BENCHMARK(BM_Factorize300)->Unit(benchmark::kMillisecond);

// Joint marginals on the 300-keyframe graph's factor: the states and
// calibrations of its last `count` keyframes, sparse elimination-tree
// solves against dense solves A X = E on the same factor.
void marginal_of_last_states(benchmark::State& state, bool dense, int count, int threads = 1) {
  const auto& est = scenario_300();
  const graph::Ordering o = graph::Ordering::of(est.estimate());
  const graph::LinearSystem sys = graph::linearize(est.graph(), est.estimate(), o);
  graph::SparseCholesky c;
  (void)c.factorize(sys.H);
  std::vector<int> idx;
  for (int k = 300 - count; k < 300; ++k) {
    for (graph::Key key : {est.nav_key(k), est.calibration_key(k)}) {
      for (int i = 0; i < graph::dim_of(key.kind()); ++i) idx.push_back(o.offset(key) + i);
    }
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(dense ? c.inverse_block_dense(idx) : c.inverse_block(idx, threads));
  }
  state.counters["dimensions"] = static_cast<double>(idx.size());
  state.counters["threads"] = threads;
}

// The newest state's 15x15 marginal (what the estimator records).
void BM_NewestMarginal300(benchmark::State& state, bool dense) {
  marginal_of_last_states(state, dense, 1);
}
BENCHMARK_CAPTURE(BM_NewestMarginal300, etree_paths, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_NewestMarginal300, dense_solves, true)->Unit(benchmark::kMicrosecond);

// A planner-sized one: the last 50 keyframes (750 dimensions, what a late
// plan's condensed belief asks for), also on 2 threads.
void BM_JointMarginal750(benchmark::State& state, bool dense, int threads) {
  marginal_of_last_states(state, dense, 50, threads);
}
BENCHMARK_CAPTURE(BM_JointMarginal750, etree_paths, false, 1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_JointMarginal750, etree_paths_2_threads, false, 2)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_JointMarginal750, dense_solves, true, 1)->Unit(benchmark::kMillisecond);

void BM_JointMarginalTwoRobots(benchmark::State& state) {
  const io::ReferenceCase& rc = reference("two_robot_case");
  graph::Values v = rc.initial;
  (void)graph::solve(rc.graph, v);
  auto m = graph::Marginals::compute(rc.graph, v);
  const std::vector<graph::Key> keys = {
      graph::Key::nav_state(1, 29), graph::Key::calibration(1, 29), graph::Key::nav_state(2, 29),
      graph::Key::calibration(2, 29)};
  for (auto _ : state) benchmark::DoNotOptimize(m->joint(keys));
}
BENCHMARK(BM_JointMarginalTwoRobots)->Unit(benchmark::kMicrosecond);

// scenario_full flown by `robots` robots (robot r > 1 replays robot 1's
// measurements under its own keys, sharing the landmarks: the structure of
// a team graph, correlated through common landmarks), up to `keyframes`,
// with the estimators' solutions as values: the replay below starts every
// new variable there, for the incremental and the batch path alike.
struct TeamGraph {
  graph::FactorGraph graph;
  graph::Values values;
  std::vector<graph::KeyframeUpdate> updates;
};

const TeamGraph& team_graph(int robots, int keyframes) {
  static std::map<std::pair<int, int>, std::unique_ptr<TeamGraph>> cache;
  auto& slot = cache[{robots, keyframes}];
  if (slot) return *slot;
  auto rc = io::load_raw_case(std::string(COBSP_REFERENCE_DIR) + "/scenario_full");
  if (!rc) std::abort();
  slot = std::make_unique<TeamGraph>();
  for (int r = 1; r <= robots; ++r) {
    estimation::EstimatorOptions options = rc->options;
    options.robot = static_cast<std::uint32_t>(r);
    options.solve_every = 50;
    estimation::VisualInertialEstimator est(options, rc->landmarks);
    (void)est.initialize(rc->x0, rc->pixels[0]);
    for (int kf = 1; kf < keyframes; ++kf) {
      for (int k = 100 * (kf - 1); k < 100 * kf; ++k) {
        (void)est.feed_imu(rc->imu[k].head<3>(), rc->imu[k].tail<3>(), 0.01);
      }
      (void)est.add_keyframe(rc->pixels[kf]);
    }
    (void)est.solve();
    for (const graph::FactorPtr& f : est.graph().factors()) {
      const bool landmark_only =
          f->keys().size() == 1 && f->keys()[0].kind() == graph::VariableKind::kLandmark;
      if (r == 1 || !landmark_only) slot->graph.add(f);  // one prior per known landmark
    }
    for (const auto& [k, v] : est.estimate()) slot->values.insert_or_assign(k, v);
  }
  slot->updates = graph::keyframe_updates(slot->graph, slot->values);
  return *slot;
}

// One whole re-linearisation cycle of the smoother's default options.
const int kTimedKeyframes = graph::IncrementalOptions{}.relinearize_every;

// Mean time of the updates for keyframes n .. n + kTimedKeyframes - 1, after
// 0 .. n - 1 untimed, with the smoother's defaults: exactly one timed update
// checks for re-linearisation (at these sizes that check usually becomes a
// batch step), so the mean is the amortised per-keyframe cost.
void BM_IncrementalUpdate(benchmark::State& state, int robots, int n) {
  const TeamGraph& team = team_graph(robots, n + kTimedKeyframes);
  const graph::IncrementalOptions options;
  for (auto _ : state) {
    graph::IncrementalSmoother smoother(options);
    for (int k = 0; k < n; ++k)
      (void)smoother.update(team.updates[k].factors, team.updates[k].values);
    double total = 0.0;
    for (int k = n; k < n + kTimedKeyframes; ++k) {
      const auto start = std::chrono::steady_clock::now();
      auto u = smoother.update(team.updates[k].factors, team.updates[k].values);
      total += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!u) state.SkipWithError(u.status().message().c_str());
    }
    state.SetIterationTime(total / kTimedKeyframes);
    state.counters["factor_nnz"] = static_cast<double>(smoother.factor_nonzeros());
  }
}

// Baseline: add keyframe n's factors and re-solve the whole graph with LM,
// warm-started at the previous solution (mean over keyframes n .. n + 2).
void BM_BatchResolve(benchmark::State& state, int robots, int n) {
  const TeamGraph& team = team_graph(robots, n + kTimedKeyframes);
  for (auto _ : state) {
    graph::FactorGraph g;
    graph::Values v;
    for (int k = 0; k < n; ++k) {
      for (const auto& f : team.updates[k].factors) g.add(f);
      for (const auto& [key, x] : team.updates[k].values) v.insert_or_assign(key, x);
    }
    (void)graph::solve(g, v);
    double total = 0.0;
    const int timed = 3;
    for (int k = n; k < n + timed; ++k) {
      for (const auto& f : team.updates[k].factors) g.add(f);
      for (const auto& [key, x] : team.updates[k].values) v.insert_or_assign(key, x);
      const auto start = std::chrono::steady_clock::now();
      const graph::SolveSummary s = graph::solve(g, v);
      total += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!s.ok()) state.SkipWithError(s.message.c_str());
    }
    state.SetIterationTime(total / timed);
  }
}

const bool keyframe_benchmarks_registered = [] {
  for (int robots : {1, 2}) {
    for (const auto& [n, label] : {std::pair{100, "100kf"}, {300, "300kf"}, {975, "975kf"}}) {
      const std::string suffix = "/" + std::to_string(robots) + "_robot/" + label;
      benchmark::RegisterBenchmark(("BM_IncrementalUpdate" + suffix).c_str(), BM_IncrementalUpdate,
                                   robots, n)
          ->UseManualTime()
          ->Iterations(1)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("BM_BatchResolve" + suffix).c_str(), BM_BatchResolve, robots, n)
          ->UseManualTime()
          ->Iterations(1)
          ->Unit(benchmark::kMillisecond);
    }
  }
  return true;
}();

}  // namespace
}  // namespace cobsp::bench
