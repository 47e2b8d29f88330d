// The simulator's evidence (issue 4), on the scenario files of
// sim/scenarios with fixed seeds: estimator consistency over 50 Monte Carlo
// runs, the known-region study (E1) and indirect cooperation (E4).
#include <gtest/gtest.h>

#include <limits>

#include "cobsp_sim/monte_carlo.hpp"

namespace cobsp::sim {
namespace {

const std::string kDir = COBSP_SCENARIO_DIR;

Scenario scenario(const std::string& file, const std::string& variant = "") {
  auto s = load_scenario(kDir + "/" + file);
  EXPECT_TRUE(s) << s.status().to_string();
  if (variant.empty()) return *s;
  auto v = with_variant(*s, variant);
  EXPECT_TRUE(v) << v.status().to_string();
  return *v;
}

RunResult run_once(const Scenario& s) {
  auto world = generate_world(s.world, s.seed);
  EXPECT_TRUE(world);
  auto run = run_passive(s, *world, run_seed(s, 0));
  EXPECT_TRUE(run) << run.status().to_string();
  return *run;
}

std::vector<const KeyframeRecord*> of_robot(const RunResult& r, std::uint32_t robot) {
  std::vector<const KeyframeRecord*> out;
  for (const auto& rec : r.records) {
    if (rec.robot == robot) out.push_back(&rec);
  }
  return out;
}

double sigma(const KeyframeRecord& r) { return std::sqrt(r.P_position.trace() / 3); }
double bias_sigma(const KeyframeRecord& r) { return std::sqrt(r.P_bias.trace() / 3); }
double drift_sigma(const KeyframeRecord& r) { return std::sqrt(r.P_drift.trace() / 3); }

TEST(Simulation, SameSeedSameNumbers) {
  const Scenario s = scenario("e1_known_region.json");
  const RunResult a = run_once(s), b = run_once(s);
  ASSERT_EQ(a.records.size(), b.records.size());
  for (std::size_t i = 0; i < a.records.size(); ++i) {
    ASSERT_EQ(a.records[i].p_est, b.records[i].p_est);
    ASSERT_EQ(a.records[i].P_bias, b.records[i].P_bias);
  }
}

// The team handed over mid-flight (a belief to plan from) is the passive
// run's at that keyframe: the same estimate and marginals, bit for bit.
TEST(Simulation, TeamAfterPassiveFlightIsTheRunAtThatKeyframe) {
  Scenario s = scenario("e4_indirect_cooperation.json", "highest_correlation");
  s.duration = 12;  // s
  auto world = generate_world(s.world, s.seed);
  ASSERT_TRUE(world);
  const std::uint64_t seed = run_seed(s, 0);
  auto run = run_passive(s, *world, seed);
  ASSERT_TRUE(run) << run.status().to_string();
  const int last = s.keyframes() / 2;
  auto team = team_after_passive(s, *world, seed, last);
  ASSERT_TRUE(team) << team.status().to_string();
  ASSERT_GE(s.robots.size(), 2u);
  std::vector<graph::Key> keys;
  for (const RobotScenario& r : s.robots) {
    keys.push_back(graph::Key::nav_state(r.id, static_cast<std::uint64_t>(last)));
    keys.push_back(graph::Key::calibration(r.id, static_cast<std::uint64_t>(last)));
  }
  auto joint = (*team)->joint_marginal(keys);
  ASSERT_TRUE(joint) << joint.status().to_string();
  const graph::Values estimate = (*team)->estimate();
  int compared = 0;
  for (const KeyframeRecord& rec : run->records) {
    if (rec.keyframe != last) continue;
    std::size_t i = 0;
    while (s.robots[i].id != rec.robot) ++i;
    EXPECT_EQ(estimate.get<geometry::NavState>(keys[2 * i]).p_WB, rec.p_est);
    EXPECT_EQ(Eigen::Matrix3d(joint->block<3, 3>(15 * i, 15 * i)), rec.P_position);
    ++compared;
  }
  EXPECT_EQ(compared, static_cast<int>(s.robots.size()));
  // Nothing beyond that keyframe, and a keyframe outside the flight is an
  // error, not a clamp.
  EXPECT_FALSE(estimate.contains(graph::Key::nav_state(s.robots[0].id, last + 1)));
  auto beyond = team_after_passive(s, *world, seed, s.keyframes());
  ASSERT_FALSE(beyond);
  EXPECT_NE(beyond.status().message().find("outside"), std::string::npos)
      << beyond.status().to_string();
}

// Over 50 runs of a landmark-rich straight flight the average NEES of the
// position and of the accelerometer bias stays inside the two-sided 95%
// chi-square band at (nearly) every keyframe.
TEST(Simulation, EstimatorIsConsistentOverFiftyRuns) {
  const Scenario s = scenario("consistency_straight.json");
  auto world = generate_world(s.world, s.seed);
  ASSERT_TRUE(world);
  ASSERT_EQ(s.monte_carlo_runs, 50);
  auto mc = run_monte_carlo(s, *world, s.monte_carlo_runs);
  ASSERT_TRUE(mc) << mc.status().to_string();
  int inside_p = 0, inside_b = 0;
  double mean_p = 0, mean_b = 0;
  for (const KeyframeStats& k : mc->stats) {
    inside_p +=
        k.mean_nees_position >= mc->nees_band_low && k.mean_nees_position <= mc->nees_band_high;
    inside_b += k.mean_nees_bias >= mc->nees_band_low && k.mean_nees_bias <= mc->nees_band_high;
    mean_p += k.mean_nees_position / static_cast<double>(mc->stats.size());
    mean_b += k.mean_nees_bias / static_cast<double>(mc->stats.size());
  }
  const double n = static_cast<double>(mc->stats.size());
  EXPECT_GE(inside_p / n, 0.9) << "keyframes with the average position NEES in the band";
  EXPECT_GE(inside_b / n, 0.9) << "keyframes with the average accel-bias NEES in the band";
  EXPECT_GT(mean_p, mc->nees_band_low);
  EXPECT_LT(mean_p, mc->nees_band_high);
  EXPECT_GT(mean_b, mc->nees_band_low);
  EXPECT_LT(mean_b, mc->nees_band_high);
  std::printf(
      "50 runs: band [%.2f, %.2f]; average NEES position %.2f (%.0f%% of keyframes in band), "
      "accel bias %.2f (%.0f%%)\n",
      mc->nees_band_low, mc->nees_band_high, mean_p, 100 * inside_p / n, mean_b,
      100 * inside_b / n);
}

// 5% of the observations replaced by uniform pixels. Without defences the
// estimator breaks: a landmark triangulated from an outlier lands behind
// the camera and the system turns singular (or, if it survives, the
// estimate is pulled far off). With the 30 px gate and a Huber loss the
// error stays that of clean data.
TEST(Simulation, OutlierGateAndHuberLossContainOutliers) {
  const auto rms = [](const RunResult& r) {
    double sum = 0;
    for (const auto& rec : r.records) sum += (rec.p_est - rec.p_true).squaredNorm();
    return std::sqrt(sum / static_cast<double>(r.records.size()));
  };
  const double clean = rms(run_once(scenario("consistency_straight.json")));
  const double defended =
      rms(run_once(scenario("consistency_straight.json", "outliers_5pct_gate_huber")));
  EXPECT_LT(defended, 1.5 * clean);
  // The same outliers without gate and robust loss.
  const Scenario base = scenario("consistency_straight.json");
  nlohmann::json patched = base.source;
  patched.erase("variants");
  patched["camera"] = {{"outlier_fraction", 0.05}};
  auto parsed = parse_scenario(patched, "consistency_straight.json + 5% outliers");
  ASSERT_TRUE(parsed) << parsed.status().to_string();
  const Scenario& plain_scenario = *parsed;
  auto world = generate_world(plain_scenario.world, plain_scenario.seed);
  ASSERT_TRUE(world);
  auto plain = run_passive(plain_scenario, *world, run_seed(plain_scenario, 0));
  if (plain) {
    EXPECT_GT(rms(*plain), 2 * clean);
  } else {
    EXPECT_NE(plain.status().message().find("singular"), std::string::npos)
        << plain.status().message();
  }
  std::printf(
      "RMS position error: clean %.2f m; 5%% outliers with gate and Huber %.2f m; without: "
      "%s\n",
      clean, defended,
      plain ? std::to_string(rms(*plain)).c_str() : plain.status().message().c_str());
}

// Run `run` of a scenario variant with the incremental smoother and in
// batch (Levenberg-Marquardt at every keyframe).
std::pair<Result<RunResult>, Result<RunResult>> incremental_and_batch(
    Scenario s, int run, double iterate_above = graph::IncrementalOptions{}.iterate_above) {
  auto world = generate_world(s.world, s.seed);
  if (!world) return {world.status(), world.status()};
  s.estimator.incremental = true;
  s.estimator.incremental_options.iterate_above = iterate_above;
  auto incremental = run_passive(s, *world, run_seed(s, run));
  s.estimator.incremental = false;
  return {std::move(incremental), run_passive(s, *world, run_seed(s, run))};
}

// The run incremental and batch: both complete, neither retires a landmark
// (TeamEstimator's safety net for landmarks thrown behind their cameras),
// and every robot ends at the same final sigma and estimate (within the
// given fractions of the batch sigma).
void expect_incremental_ends_at_batch(
    const std::string& name, const Scenario& s, int run, double sigma_tolerance,
    double estimate_tolerance, double iterate_above = graph::IncrementalOptions{}.iterate_above) {
  auto [incremental, batch] = incremental_and_batch(s, run, iterate_above);
  ASSERT_TRUE(incremental) << incremental.status().to_string();
  ASSERT_TRUE(batch) << batch.status().to_string();
  EXPECT_EQ(incremental->retired_landmarks, 0);
  EXPECT_EQ(batch->retired_landmarks, 0);
  for (const RobotScenario& r : s.robots) {
    const std::uint32_t robot = r.id;
    const KeyframeRecord& a = *of_robot(*incremental, robot).back();
    const KeyframeRecord& b = *of_robot(*batch, robot).back();
    std::printf(
        "%s run %d robot %u: final sigma %.3f m (incremental) vs %.3f m (batch), estimates "
        "%.3f m apart, errors %.2f vs %.2f m, %ld vs %ld retired\n",
        name.c_str(), run, robot, sigma(a), sigma(b), (a.p_est - b.p_est).norm(),
        (a.p_est - a.p_true).norm(), (b.p_est - b.p_true).norm(), incremental->retired_landmarks,
        batch->retired_landmarks);
    EXPECT_NEAR(sigma(a), sigma(b), sigma_tolerance * sigma(b));
    EXPECT_LT((a.p_est - b.p_est).norm(), estimate_tolerance * sigma(b));
  }
}

Scenario e2_reaching_goal() { return scenario("e2_goal_vs_calibration.json", "reaching_goal"); }

// Run 7 of E2's reaching-goal flight drifts ~13 m in 100 s. With unknown
// landmarks initialised at the map's guesses (true frame) the incremental
// smoother's undamped Gauss-Newton put one behind every camera and the run
// failed; triangulated from the current estimates, the incremental run
// ends where the batch (LM) one does.
TEST(Simulation, LongDriftingFlightIncrementalEqualsBatch) {
  expect_incremental_ends_at_batch("E2", e2_reaching_goal(), 7, 1e-3, 0.01);
}

// E2 run 6 meets a bad initial value at keyframe ~94 (the cost at the
// linearisation point jumps ~300-fold): the smoother iterates, and falls
// back to Levenberg-Marquardt when a step goes uphill, so it ends where the
// batch estimator does.
TEST(Simulation, IncrementalRecoversFromABadInitialValueAsBatchDoes) {
  expect_incremental_ends_at_batch("E2", e2_reaching_goal(), 6, 1e-2, 0.05);
}

// The same run with one undamped step per update (no iterating): that step
// threw landmarks behind their cameras, where projections used to cost
// nothing, and the run diverged (8 landmarks retired, 526 m error). A point
// behind its camera now costs more than any in front, and a step that goes
// uphill is never linearised at, so even this mode ends at the batch
// estimate.
TEST(Simulation, UndampedStepThatThrowsLandmarksBehindTheCamerasIsRefused) {
  expect_incremental_ends_at_batch("E2 (undamped)", e2_reaching_goal(), 6, 1e-2, 0.05,
                                   std::numeric_limits<double>::infinity());
}

// E2 run 3: at keyframe ~93 an incremental step that lowered the total cost
// from a lagging linearisation point threw a new landmark behind both its
// cameras, and the batch step there found the system singular. The step is
// now measured against the estimate the update started from, so it is
// refused as uphill and Levenberg-Marquardt takes over.
TEST(Simulation, StepThrowingANewLandmarkBehindItsCamerasIsRefused) {
  expect_incremental_ends_at_batch("E2", e2_reaching_goal(), 3, 1e-2, 0.05);
}

// E4's uncorrelated variant, run 13, the two-robot reproducer of the same
// breakdown.
TEST(Simulation, TwoRobotFlightThatThrewALandmarkBehindItsCamerasEndsAtBatch) {
  expect_incremental_ends_at_batch(
      "E4 uncorrelated", scenario("e4_indirect_cooperation.json", "uncorrelated"), 13, 1e-2, 0.05);
}

TEST(Simulation, ChiSquareQuantilesMatchTables) {
  EXPECT_NEAR(chi_square_quantile(0.025, 150), 117.98, 0.05);
  EXPECT_NEAR(chi_square_quantile(0.975, 150), 185.80, 0.05);
  EXPECT_NEAR(chi_square_quantile(0.5, 30), 29.336, 0.01);
}

// E1: after the flight, an accurately known region (1e-5 m) has calibrated
// the accelerometers by a large factor; a coarse one (10 m) has not; the
// gyro drift is not calibrated by either.
TEST(Simulation, E1OnlyAnAccurateRegionCalibratesTheAccelerometers) {
  const auto last = [](const RunResult& r) { return *of_robot(r, 1).back(); };
  const KeyframeRecord none = last(run_once(scenario("e1_known_region.json", "no_region")));
  const KeyframeRecord accurate = last(run_once(scenario("e1_known_region.json", "sigma_1e-5")));
  const KeyframeRecord coarse = last(run_once(scenario("e1_known_region.json", "sigma_10")));
  const double accurate_factor = bias_sigma(none) / bias_sigma(accurate);
  const double coarse_factor = bias_sigma(none) / bias_sigma(coarse);
  EXPECT_GT(accurate_factor, 10.0);
  EXPECT_LT(coarse_factor, 1.5);
  EXPECT_LT(drift_sigma(none) / drift_sigma(accurate), 1.5) << "gyro drift not calibrated";
  EXPECT_GT(sigma(none) / sigma(coarse), 1.5) << "a coarse region still updates position";
  std::printf(
      "E1: accel-bias sigma %.4f (no region), %.4f (1e-5 m: %.1fx smaller), %.4f (10 m: "
      "%.2fx); gyro drift sigma %.2e vs %.2e; position sigma %.2f / %.2f / %.2f m\n",
      bias_sigma(none), bias_sigma(accurate), accurate_factor, bias_sigma(coarse), coarse_factor,
      drift_sigma(none), drift_sigma(accurate), sigma(none), sigma(accurate), sigma(coarse));
}

// First keyframe at which robot 1's position sigma falls by 20% from one
// keyframe to the next: an update from elsewhere (its own sigma only grows
// along a straight flight over unknown landmarks).
int drop_keyframe(const RunResult& r) {
  const auto rec = of_robot(r, 1);
  for (std::size_t k = 1; k < rec.size(); ++k) {
    if (sigma(*rec[k]) < 0.8 * sigma(*rec[k - 1])) return static_cast<int>(k);
  }
  return -1;
}

int first_known_observation(const RunResult& r, std::uint32_t robot) {
  for (const KeyframeRecord* rec : of_robot(r, robot)) {
    if (rec->known_observations > 0) return rec->keyframe;
  }
  return -1;
}

// E4: robot 1 never sees the known region. Its position covariance drops
// when robot 2, elsewhere, observes it, only if the two were correlated
// before, and earlier than through a common scene.
TEST(Simulation, E4IndirectUpdateComesOnlyThroughCorrelationAndEarlier) {
  const auto e4 = [](const std::string& variant) {
    return run_once(scenario("e4_indirect_cooperation.json", variant));
  };
  const RunResult alone = e4("robot1_alone");
  const RunResult hc = e4("highest_correlation");
  const RunResult cc = e4("common_cooperation");
  const RunResult un = e4("uncorrelated");
  for (const RunResult* r : {&alone, &hc, &cc, &un}) {
    for (const KeyframeRecord* rec : of_robot(*r, 1)) ASSERT_EQ(rec->known_observations, 0);
  }
  // Uncorrelated: robot 2 crosses the known region, robot 1 is unchanged.
  const auto a = of_robot(alone, 1), u = of_robot(un, 1);
  ASSERT_EQ(a.size(), u.size());
  double worst = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    worst = std::max(worst, std::abs(sigma(*u[k]) / sigma(*a[k]) - 1));
  }
  EXPECT_LT(worst, 1e-3) << "robot 1 without correlation: same covariance as alone";
  EXPECT_GE(first_known_observation(un, 2), 0);
  EXPECT_EQ(drop_keyframe(un), -1);
  // Correlated: the drop comes at the very keyframe robot 2 first sees the
  // known region (docs/results.md).
  const int seen = first_known_observation(hc, 2), drop_hc = drop_keyframe(hc);
  ASSERT_GE(seen, 0);
  EXPECT_EQ(drop_hc, seen);
  const double before = sigma(*of_robot(hc, 1)[static_cast<std::size_t>(drop_hc - 1)]);
  const double after = sigma(*of_robot(hc, 1)[static_cast<std::size_t>(drop_hc)]);
  // Common scene: robot 2 saw the region earlier, robot 1 gains only later.
  const int drop_cc = drop_keyframe(cc);
  EXPECT_LT(first_known_observation(cc, 2), seen);
  EXPECT_GT(drop_cc, first_known_observation(cc, 2) + 10);
  EXPECT_LT(drop_hc, drop_cc) << "the indirect update comes earlier than the common scene";
  std::printf(
      "E4: robot 2 sees the region at keyframe %d, robot 1's sigma drops there %.2f -> "
      "%.2f m (highest correlation); common cooperation: region at %d, robot 1 drops at "
      "%d; uncorrelated: largest relative change %.1e\n",
      seen, before, after, first_known_observation(cc, 2), drop_cc, worst);
}

}  // namespace
}  // namespace cobsp::sim
