// The future belief along candidate paths equals what the smoother computes
// for the same factors: the current belief condensed onto the variables the
// future factors touch, plus those factors, gives the joint covariance the
// full graph with the future factors gives (thesis 4.5, 4.21).
#include "planning/future_belief.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdio>
#include <limits>
#include <map>
#include <set>

#include "graph/batch_solver.hpp"
#include "team_flight.hpp"

namespace cobsp::planning {
namespace {

using graph::Key;
using test::make_setup;
using test::nominal_path;
using test::TeamFlight;

// The future belief against the smoother (and a dense inverse of the whole
// H) on a flight, 25 keyframes ahead: the relative differences (future
// belief vs smoother, dense inverse vs smoother) and the condition number
// of the Jacobi-scaled H.
struct Agreement {
  double future_vs_smoother = 0, dense_vs_smoother = 0, condition = 0;
};
void future_belief_against_smoother(test::TeamFlightSpec spec, bool every_landmark,
                                    Agreement* out) {
  TeamFlight s = make_setup(spec);
  const graph::Values current = s.team->estimate();
  FutureBeliefOptions options;
  // Mapped landmarks at their estimates, known-region ones (or all) not yet
  // mapped with their prior.
  options.landmarks = test::planning_landmarks(s, every_landmark);
  options.relative_pose_distance = 80;
  const CandidatePath p1 = nominal_path(s, 1, 25), p2 = nominal_path(s, 2, 25);
  const FutureFactors future = future_factors({&p1, &p2}, s.robots, current, options).value();
  ASSERT_GT(future.factors.size(), 100u);
  int known_priors = 0, relative = 0;
  for (const auto& f : future.factors) {
    known_priors += dynamic_cast<const graph::LandmarkPriorFactor*>(f.get()) != nullptr;
    relative += dynamic_cast<const graph::RelativePoseFactor*>(f.get()) != nullptr;
  }
  EXPECT_GT(known_priors, 0) << "the candidates must reach the known region";
  EXPECT_GT(relative, 0) << "the robots pass within the relative-pose distance";

  auto joint = s.team->joint_marginal(future.touched_current);
  ASSERT_TRUE(joint) << joint.status().to_string();
  auto condensed = CondensedBelief::from_marginal(future.touched_current, *joint, current);
  ASSERT_TRUE(condensed) << condensed.status().to_string();
  const std::uint64_t last = static_cast<std::uint64_t>(p1.first_keyframe + 25);
  const std::vector<Key> targets = {Key::nav_state(1, last), Key::calibration(1, last),
                                    Key::nav_state(2, last), Key::calibration(2, last)};
  {  // Without future factors the condensed belief gives back the marginal.
    const std::vector<Key> two = {future.touched_current[0], future.touched_current[1]};
    auto round_trip = future_covariance(*condensed, FutureFactors{}, two);
    auto direct = s.team->joint_marginal(two);
    ASSERT_TRUE(round_trip && direct);
    EXPECT_LT((*round_trip - *direct).norm() / direct->norm(), 1e-10);
  }
  auto planned = future_covariance(*condensed, future, targets);
  ASSERT_TRUE(planned) << planned.status().to_string();

  // The smoother: the whole graph plus the same future factors.
  graph::FactorGraph full = s.team->graph();
  for (const auto& f : future.factors) full.add(f);
  graph::Values values = current;
  for (const auto& [k, v] : future.nominal) values.insert_or_assign(k, v);
  auto marginals = graph::Marginals::compute(full, values);
  ASSERT_TRUE(marginals) << marginals.status().to_string();
  const Eigen::MatrixXd smoother = marginals->joint(targets);
  const double rel = (*planned - smoother).norm() / smoother.norm();
  // A third way, dense inversion of the whole H, and the condition number
  // of H Jacobi-scaled (what double precision allows).
  const graph::Ordering o = graph::Ordering::of(values);
  const graph::LinearSystem sys = graph::linearize(full, values, o);
  const Eigen::MatrixXd H = Eigen::MatrixXd(sys.H).selfadjointView<Eigen::Upper>();
  const Eigen::MatrixXd inverse = H.ldlt().solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
  std::vector<int> rows;
  for (Key k : targets) {
    for (int i = 0; i < graph::dim_of(k.kind()); ++i) rows.push_back(o.offset(k) + i);
  }
  Eigen::MatrixXd dense(rows.size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t j = 0; j < rows.size(); ++j) dense(i, j) = inverse(rows[i], rows[j]);
  }
  const double dense_vs_smoother = (dense - smoother).norm() / dense.norm();
  const Eigen::VectorXd scale = H.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::VectorXd eig =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(scale.asDiagonal() * H * scale.asDiagonal(),
                                                     Eigen::EigenvaluesOnly)
          .eigenvalues();
  *out = {rel, dense_vs_smoother, eig.maxCoeff() / eig.minCoeff()};
  std::printf(
      "future belief vs smoother: relative difference %.2e (dense inverse vs smoother "
      "%.2e; Jacobi-scaled H of %td dimensions, condition %.1e) over %zu future factors (%d "
      "known-landmark priors, %d relative poses)\n",
      rel, dense_vs_smoother, H.rows(), out->condition, future.factors.size(), known_priors,
      relative);
}

// The flight of the other planning tests (condition ~4e9: 25 s of dead
// reckoning to ~1e-3 m per keyframe against metres of absolute
// uncertainty, and the near-rigid calibration chain). All three ways agree
// to what double-precision normal equations of that conditioning allow,
// ~2e-8.
TEST(FutureBelief, EqualsTheSmootherOnTheSameFactors) {
  Agreement a;
  future_belief_against_smoother({}, false, &a);
  if (HasFatalFailure()) return;
  EXPECT_LT(a.future_vs_smoother, 10 * std::max(a.dense_vs_smoother, 1e-9));
  EXPECT_LT(a.future_vs_smoother, 1e-7);
}

// The same algebra on a well-conditioned flight (a noisier IMU, a looser
// calibration walk, every landmark a planning landmark with a 0.5 m prior:
// condition ~6e4): the condensed belief equals the smoother to the issue's
// 1e-9 and beyond (measured 7.8e-13; the dense inverse 6.4e-13).
TEST(FutureBelief, EqualsTheSmootherToOneInABillionWhenWellConditioned) {
  Agreement a;
  future_belief_against_smoother(test::well_conditioned(), true, &a);
  if (HasFatalFailure()) return;
  EXPECT_LT(a.condition, 1e6);
  EXPECT_LT(a.future_vs_smoother, 1e-10);
}

// Expected observations: exactly the planning landmarks in each future
// camera's image, also banked (turns roll the camera; at 80 degrees a
// corner ray points above the horizon).
TEST(FutureBelief, ExpectedObservationsAreEveryLandmarkInView) {
  TeamFlight s = make_setup();
  const graph::Values current = s.team->estimate();
  FutureBeliefOptions options;
  options.landmarks = test::planning_landmarks(s, /*every_landmark=*/true);
  CandidatePath p = nominal_path(s, 2, 25);
  const double rolls[] = {0.0, 0.4, -0.4, 1.4, 0.0};  // rad
  for (std::size_t k = 1; k < p.keyframes.size(); ++k) {
    const double roll = rolls[k % 5];
    p.keyframes[k].x.R_WB = p.keyframes[k].x.R_WB *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
  const FutureFactors future = future_factors({&p}, s.robots, current, options).value();
  std::map<std::uint64_t, std::set<std::uint64_t>> seen;  // keyframe -> landmarks
  for (const auto& f : future.factors) {
    if (dynamic_cast<const graph::ProjectionFactor*>(f.get()) != nullptr) {
      seen[f->keys()[0].index()].insert(f->keys()[1].index());
    }
  }
  const graph::PinholeCamera& cam = s.robots.at(2).camera;
  std::size_t total = 0;
  for (std::size_t k = 1; k < p.keyframes.size(); ++k) {
    const NavState& x = p.keyframes[k].x;
    std::set<std::uint64_t> expected;
    for (const auto& [id, lm] : options.landmarks) {
      const Eigen::Vector3d p_C = cam.point_in_camera(x.R_WB, x.p_WB, lm.p_W);
      if (p_C.z() <= 0) continue;
      const Eigen::Vector2d uv = cam.pixel(p_C);
      if (uv.x() >= 0 && uv.x() < options.image_width && uv.y() >= 0 &&
          uv.y() < options.image_height) {
        expected.insert(id);
      }
    }
    const auto index = static_cast<std::uint64_t>(p.first_keyframe) + k;
    EXPECT_EQ(seen[index], expected) << "keyframe " << k << ", roll " << rolls[k % 5];
    total += expected.size();
  }
  EXPECT_GT(total, 100u);
  // Found once and given: the same factors (keys and measurements), the
  // same touched keys.
  const LandmarkIndex index(options.landmarks);
  const ExpectedObservations observed = expected_observations(p, cam, index, options);
  const FutureFactors given = future_factors({&p}, s.robots, current, options, {&observed}).value();
  ASSERT_EQ(given.factors.size(), future.factors.size());
  for (std::size_t i = 0; i < given.factors.size(); ++i) {
    EXPECT_EQ(given.factors[i]->keys(), future.factors[i]->keys()) << i;
    const auto* a = dynamic_cast<const graph::ProjectionFactor*>(given.factors[i].get());
    const auto* b = dynamic_cast<const graph::ProjectionFactor*>(future.factors[i].get());
    ASSERT_EQ(a == nullptr, b == nullptr) << i;
    if (a != nullptr) {
      EXPECT_EQ(a->measured(), b->measured()) << i;
    }
  }
  EXPECT_EQ(given.touched_current, future.touched_current);
  EXPECT_EQ(future_touched_current(p, observed, current, options), future.touched_current);
  // Observations that are not the paths': an error, not a guess.
  ExpectedObservations short_of_one = observed;
  short_of_one.pop_back();
  auto wrong = future_factors({&p}, s.robots, current, options, {&short_of_one});
  ASSERT_FALSE(wrong);
  EXPECT_NE(wrong.status().message().find("path has"), std::string::npos)
      << wrong.status().message();
  EXPECT_FALSE(future_factors({&p}, s.robots, current, options, {nullptr}));
  EXPECT_FALSE(future_factors({&p}, s.robots, current, options, {&observed, &observed}));
}

// The noiseless propagation is the derivative of the IMU's prediction
// composed along the path: on a path whose states are that prediction (each
// IMU factor at zero residual), central differences of the composed
// prediction in each of the 15 directions of [x_0, c_0] against it.
TEST(FutureBelief, NoiselessStateJacobiansAreTheComposedPredictionsDerivative) {
  TeamFlight s = make_setup();
  const graph::Values current = s.team->estimate();
  CandidatePath path = nominal_path(s, 1, 25);
  const auto c0 = current.get<geometry::ImuCalibration>(
      Key::calibration(1, static_cast<std::uint64_t>(path.first_keyframe)));
  const imu::ImuNoise& noise = s.robots.at(1).imu;
  std::vector<imu::PreintegratedImu> pims;
  for (std::size_t k = 1; k < path.keyframes.size(); ++k) {
    pims.emplace_back(noise, c0, imu::PreintegratedImu::Covariance::kNone);
    for (const auto& m : path.keyframes[k].imu) {
      ASSERT_TRUE(pims.back().integrate(m.head<3>(), m.segment<3>(3), m(6)));
    }
    path.keyframes[k].x = pims.back().predict(path.keyframes[k - 1].x, c0);
  }
  const auto composed = [&](const Eigen::Matrix<double, 15, 1>& d) {
    std::vector<NavState> x = {path.keyframes[0].x.retract(d.head<9>())};
    const geometry::ImuCalibration c = c0.retract(d.tail<6>());
    for (const auto& pim : pims) x.push_back(pim.predict(x.back(), c));
    return x;
  };
  auto phi = noiseless_state_jacobians(path, path.keyframes[0].x, c0, noise);
  ASSERT_TRUE(phi) << phi.status().to_string();
  ASSERT_EQ(phi->size(), path.keyframes.size());
  EXPECT_EQ((*phi)[0], (Eigen::Matrix<double, 9, 15>() << Eigen::Matrix<double, 9, 9>::Identity(),
                        Eigen::Matrix<double, 9, 6>::Zero())
                           .finished());
  constexpr double h = 1e-6;
  double worst = 0;
  for (int j = 0; j < 15; ++j) {
    Eigen::Matrix<double, 15, 1> d = Eigen::Matrix<double, 15, 1>::Zero();
    d(j) = h;
    const auto plus = composed(d), minus = composed(-d);
    for (std::size_t k = 1; k < path.keyframes.size(); ++k) {
      const Eigen::Matrix<double, 9, 1> numeric =
          (path.keyframes[k].x.local(plus[k]) - path.keyframes[k].x.local(minus[k])) / (2 * h);
      const double scale = std::max(1.0, (*phi)[k].col(j).norm());
      worst = std::max(worst, (numeric - (*phi)[k].col(j)).norm() / scale);
    }
  }
  EXPECT_LT(worst, 1e-6);
  std::printf("noiseless state Jacobians against central differences: %.1e\n", worst);
  // Samples that do not pre-integrate are an error naming the keyframe.
  CandidatePath bad = path;
  bad.keyframes[3].imu[0](0) = std::numeric_limits<double>::quiet_NaN();
  auto refused = noiseless_state_jacobians(bad, bad.keyframes[0].x, c0, noise);
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.status().message().find("keyframe"), std::string::npos)
      << refused.status().message();
}

TEST(FutureBelief, RefusesFactorsOutsideTheCondensedBelief) {
  TeamFlight s = make_setup();
  const graph::Values current = s.team->estimate();
  const CandidatePath p1 = nominal_path(s, 1, 3);
  const FutureFactors future = future_factors({&p1}, s.robots, current, {}).value();
  // Condense onto too few keys: the calibration is missing.
  const std::vector<Key> keys = {future.touched_current.front()};
  auto joint = s.team->joint_marginal(keys);
  ASSERT_TRUE(joint);
  auto condensed = CondensedBelief::from_marginal(keys, *joint, current);
  ASSERT_TRUE(condensed);
  auto planned = future_covariance(*condensed, future, {Key::nav_state(1, 10)});
  ASSERT_FALSE(planned);
  EXPECT_NE(planned.status().message().find("neither in the condensed belief nor future"),
            std::string::npos)
      << planned.status().message();
}

}  // namespace
}  // namespace cobsp::planning
