// Pre-integration against GTSAM (../shared/reference/gtsam): the four
// stand-alone cases and every interval of small_case. Conversion applied:
// GTSAM's bias is [acc, gyro], ours [gyro drift, accel bias]; the
// combined covariance's calibration blocks are swapped accordingly. Scheme:
// GTSAM's tangent-space integration (theta += Jr^-1 w dt), so the bound is
// the README's 1e-9 relative for every case.
#include <gtest/gtest.h>

#include "graph/factors.hpp"
#include "imu/preintegrated_imu.hpp"
#include "reference_data.hpp"

namespace cobsp::imu {
namespace {

using testing::relative_error;
using testing::to_matrix;

ImuCalibration calibration_from_gtsam(const nlohmann::json& acc_gyro) {
  const Eigen::VectorXd b = to_matrix(acc_gyro);
  return {b.segment<3>(3), b.head<3>()};
}

// Our [drift, bias] column / row order from GTSAM's [acc, gyro].
Eigen::MatrixXd swap_calibration_blocks(const Eigen::MatrixXd& cov15) {
  Eigen::VectorXi perm(15);
  for (int i = 0; i < 9; ++i) perm(i) = i;
  for (int i = 0; i < 3; ++i) {
    perm(9 + i) = 12 + i;  // our drift rows are GTSAM's gyro rows
    perm(12 + i) = 9 + i;
  }
  Eigen::MatrixXd out(15, 15);
  for (int r = 0; r < 15; ++r) {
    for (int c = 0; c < 15; ++c) out(r, c) = cov15(perm(r), perm(c));
  }
  return out;
}

void expect_matches(const PreintegratedImu& pim, const nlohmann::json& ref, double tol,
                    const std::string& name) {
  SCOPED_TRACE(name);
  EXPECT_NEAR(pim.delta_t(), ref["deltaTij"].get<double>(), 1e-12);
  EXPECT_LT(relative_error(pim.theta(), to_matrix(ref["theta"])), tol);
  EXPECT_LT(relative_error(pim.delta_R(), to_matrix(ref["deltaR"])), tol);
  EXPECT_LT(relative_error(pim.delta_p(), to_matrix(ref["deltaP"])), tol);
  EXPECT_LT(relative_error(pim.delta_v(), to_matrix(ref["deltaV"])), tol);
  const Eigen::MatrixXd H_acc = to_matrix(ref["H_biasAcc_9x3"]);
  const Eigen::MatrixXd H_gyro = to_matrix(ref["H_biasOmega_9x3"]);
  EXPECT_LT(relative_error(pim.bias_jacobian().rightCols<3>(), H_acc), tol);
  EXPECT_LT(relative_error(pim.bias_jacobian().leftCols<3>(), H_gyro), tol);
  EXPECT_LT(relative_error(pim.covariance(), to_matrix(ref["cov9_ImuFactor"])), tol);
  if (ref.contains("cov15_CombinedImuFactor")) {
    EXPECT_LT(relative_error(pim.combined_covariance(),
                             swap_calibration_blocks(to_matrix(ref["cov15_CombinedImuFactor"]))),
              tol);
  }
}

ImuNoise noise_from(const nlohmann::json& c) {
  ImuNoise n;
  n.accel_cov = c["accelerometerCovariance"].get<double>();
  n.gyro_cov = c["gyroscopeCovariance"].get<double>();
  n.integration_cov = c["integrationCovariance"].get<double>();
  n.accel_bias_rw_cov = c["biasAccCovariance"].get<double>();
  n.gyro_drift_rw_cov = c["biasOmegaCovariance"].get<double>();
  n.gravity_W = to_matrix(c["gravity_nav"]);
  return n;
}

TEST(Preintegration, MatchesGtsamUnitCases) {
  const auto cases = testing::load_jsonl(testing::reference_dir() + "/unit_preintegration.jsonl");
  ASSERT_EQ(cases.size(), 4u);
  for (const auto& c : cases) {
    const std::string name = c["name"];
    if (c["biasAccOmegaInt"].get<double>() != 0.0) {
      // GTSAM's extra biasAccOmegaInt terms are not modelled by cobsp (the
      // calibration model is a random constant with its own noise); the
      // 9x9 part, deltas and Jacobians must still match.
    }
    PreintegratedImu pim(noise_from(c), calibration_from_gtsam(c["biasHat_acc_gyro"]));
    // The combined covariance alone (the planner's mode) is the same
    // computation without the 9x9 one: bit for bit the same result.
    PreintegratedImu combined(noise_from(c), calibration_from_gtsam(c["biasHat_acc_gyro"]),
                              PreintegratedImu::Covariance::kCombined);
    // No covariance at all: the same delta and bias Jacobian.
    PreintegratedImu none(noise_from(c), calibration_from_gtsam(c["biasHat_acc_gyro"]),
                          PreintegratedImu::Covariance::kNone);
    const double dt = c["dt"].get<double>();
    for (const auto& s : c["samples_ax_ay_az_wx_wy_wz"]) {
      const Eigen::VectorXd x = to_matrix(s);
      ASSERT_TRUE(pim.integrate(x.head<3>(), x.tail<3>(), dt));
      ASSERT_TRUE(combined.integrate(x.head<3>(), x.tail<3>(), dt));
      ASSERT_TRUE(none.integrate(x.head<3>(), x.tail<3>(), dt));
    }
    EXPECT_EQ(none.delta(), pim.delta()) << name;
    EXPECT_EQ(none.bias_jacobian(), pim.bias_jacobian()) << name;
    EXPECT_EQ(none.delta_t(), pim.delta_t()) << name;
    EXPECT_FALSE(none.has_delta_covariance());
    EXPECT_FALSE(none.has_combined_covariance());
    EXPECT_DEATH((void)none.covariance(), "Covariance::kNone");
    EXPECT_DEATH((void)none.combined_covariance(), "Covariance::kNone");
    nlohmann::json ref = c;
    if (c["biasAccOmegaInt"].get<double>() != 0.0) ref.erase("cov15_CombinedImuFactor");
    expect_matches(pim, ref, 1e-9, name);
    EXPECT_TRUE(combined.has_combined_covariance());
    EXPECT_EQ(combined.combined_covariance(), pim.combined_covariance()) << name;
    EXPECT_EQ(combined.delta(), pim.delta()) << name;
    EXPECT_EQ(combined.bias_jacobian(), pim.bias_jacobian()) << name;
    EXPECT_DEATH((void)combined.covariance(), "Covariance::kCombined");
  }
}

geometry::NavState state_from(const nlohmann::json& s) {
  return {to_matrix(s["pose"]["R"]), to_matrix(s["pose"]["t"]), to_matrix(s["vel"])};
}

// The IMU factors' errors at GTSAM's test states (ImuFactor_error9 and
// CombinedImuFactor_error15 of each unit case, unwhitened): an independent
// check of the factors' formulas, which the factor tests only compare with
// a prediction built the same way. GTSAM's error rows [rot, pos, vel,
// b_acc, b_gyro] against ours [e_R, e_p, e_v, drift, bias].
TEST(Preintegration, ImuFactorErrorsAreGtsamsAtItsTestStates) {
  const auto cases = testing::load_jsonl(testing::reference_dir() + "/unit_preintegration.jsonl");
  for (const auto& c : cases) {
    SCOPED_TRACE(c["name"].get<std::string>());
    PreintegratedImu pim(noise_from(c), calibration_from_gtsam(c["biasHat_acc_gyro"]));
    for (const auto& s : c["samples_ax_ay_az_wx_wy_wz"]) {
      const Eigen::VectorXd x = to_matrix(s);
      ASSERT_TRUE(pim.integrate(x.head<3>(), x.tail<3>(), c["dt"].get<double>()));
    }
    const graph::Key xi = graph::Key::nav_state(1, 0), xj = graph::Key::nav_state(1, 1);
    const graph::Key ci = graph::Key::calibration(1, 0), cj = graph::Key::calibration(1, 1);
    graph::Values v;
    v.insert_or_assign(xi, state_from(c["test_state_i"]));
    v.insert_or_assign(xj, state_from(c["test_state_j"]));
    v.insert_or_assign(ci, calibration_from_gtsam(c["test_state_i"]["bias_acc_gyro"]));
    v.insert_or_assign(cj, calibration_from_gtsam(c["test_state_j"]["bias_acc_gyro"]));
    const Eigen::VectorXd e9 =
        graph::ImuFactor::create(xi, xj, ci, pim).value()->evaluate_error(v, nullptr);
    EXPECT_LT(relative_error(e9, to_matrix(c["ImuFactor_error9"])), 1e-9);
    const Eigen::VectorXd e15 =
        graph::CombinedImuFactor::create(xi, xj, ci, cj, pim).value()->evaluate_error(v, nullptr);
    const Eigen::VectorXd g15 = to_matrix(c["CombinedImuFactor_error15"]);
    Eigen::VectorXd expected(15);
    expected << g15.head<9>(), g15.tail<3>(), g15.segment<3>(9);  // [acc, gyro] -> [drift, bias]
    EXPECT_LT(relative_error(e15, expected), 1e-9);
    EXPECT_GT(e9.norm(), 1e-3) << "the test states are off the prediction";
  }
}

TEST(Preintegration, MatchesGtsamOnEverySmallCaseInterval) {
  const std::string dir = testing::reference_dir() + "/small_case";
  const auto params = testing::load_json(dir + "/params.json");
  ImuNoise noise;
  noise.accel_cov = params["gtsam_accelerometerCovariance"].get<double>();
  noise.gyro_cov = params["gtsam_gyroscopeCovariance"].get<double>();
  noise.integration_cov = params["gtsam_integrationCovariance"].get<double>();
  noise.accel_bias_rw_cov = params["gtsam_biasAccCovariance"].get<double>();
  noise.gyro_drift_rw_cov = params["gtsam_biasOmegaCovariance"].get<double>();
  // imu.txt: k t fx fy fz wx wy wz (then the true values)
  std::ifstream in(dir + "/imu.txt");
  ASSERT_TRUE(in) << dir;
  std::vector<Eigen::Matrix<double, 6, 1>> samples;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double k, t;
    Eigen::Matrix<double, 6, 1> s;
    ls >> k >> t >> s(0) >> s(1) >> s(2) >> s(3) >> s(4) >> s(5);
    samples.push_back(s);
  }
  const auto intervals = testing::load_jsonl(dir + "/preintegrated.jsonl");
  ASSERT_EQ(intervals.size(), 29u);
  for (const auto& ref : intervals) {
    PreintegratedImu pim(noise, calibration_from_gtsam(ref["biasHat_acc_gyro"]));
    for (int k = ref["imu_k_first"]; k <= ref["imu_k_last"].get<int>(); ++k) {
      ASSERT_TRUE(pim.integrate(samples[k].head<3>(), samples[k].tail<3>(), 0.01));
    }
    expect_matches(pim, ref, 1e-9, "interval " + std::to_string(ref["i"].get<int>()));
  }
}

// integrate() propagates the covariances and the bias Jacobian by the
// blocks of its Jacobians (StepJacobians). The reference: the textbook
// dense recursion, P <- F P F^T + G_n Q G_n^T and H <- A H - [C, B], with
// F = [[A, G], [0, I]] (15 x 15) and G_n the noise inputs' 15 x 6, in
// long double from the same start. Two starts: a fresh pre-integration
// (both covariances) and a measurement with a dense calibration block
// (every block of the combined covariance non-zero), integrated further.
using Matrix15L = Eigen::Matrix<long double, 15, 15>;
using Matrix9x6L = Eigen::Matrix<long double, 9, 6>;

struct DenseReference {
  Matrix15L P;
  Matrix9x6L H;
  bool calibration = true;  // false: the delta's covariance (F's calibration columns 0)
  // One sample at the delta before it, as integrate() applies it.
  void step(const Vector9& delta, const ImuCalibration& bias_hat, const ImuNoise& noise,
            const Vector3& f, const Vector3& w_meas, double dt) {
    namespace so3 = geometry::so3;
    const Vector3 theta = delta.head<3>();
    const Vector3 a = f - bias_hat.accel_bias, w = w_meas - bias_hat.gyro_drift;
    const Matrix3 R = so3::exp(theta), Jr = so3::right_jacobian(theta),
                  Jr_inv = so3::right_jacobian_inverse(theta);
    Eigen::Matrix<double, 15, 15> F = Eigen::Matrix<double, 15, 15>::Identity();
    const Matrix3 da = R * so3::hat(-a) * Jr;
    F.block<3, 3>(0, 0) -= Jr_inv * so3::right_jacobian_times_derivative(theta, Jr_inv * w) * dt;
    F.block<3, 3>(3, 0) = da * 0.5 * dt * dt;
    F.block<3, 3>(3, 6) = Matrix3::Identity() * dt;
    F.block<3, 3>(6, 0) = da * dt;
    F.block<3, 3>(0, 9) = Jr_inv * dt;         // drift
    F.block<3, 3>(3, 12) = R * 0.5 * dt * dt;  // bias
    F.block<3, 3>(6, 12) = R * dt;
    Eigen::Matrix<double, 15, 6> Gn = Eigen::Matrix<double, 15, 6>::Zero();  // [accel, rate]
    Gn.block<3, 3>(3, 0) = R * 0.5 * dt * dt;
    Gn.block<3, 3>(6, 0) = R * dt;
    Gn.block<3, 3>(0, 3) = Jr_inv * dt;
    Eigen::Matrix<long double, 6, 6> Q = Eigen::Matrix<long double, 6, 6>::Zero();
    Q.diagonal() << noise.accel_cov / dt, noise.accel_cov / dt, noise.accel_cov / dt,
        noise.gyro_cov / dt, noise.gyro_cov / dt, noise.gyro_cov / dt;
    Matrix15L FL = F.cast<long double>();
    const Eigen::Matrix<long double, 9, 6> G = FL.topRightCorner<9, 6>();
    if (!calibration) FL.topRightCorner<9, 6>().setZero();
    const Eigen::Matrix<long double, 15, 6> GL = Gn.cast<long double>();
    P = (FL * P * FL.transpose() + GL * Q * GL.transpose()).eval();
    for (int i = 0; i < 3; ++i) {
      P(3 + i, 3 + i) += static_cast<long double>(noise.integration_cov) * dt;
      P(9 + i, 9 + i) += static_cast<long double>(noise.gyro_drift_rw_cov) * dt;
      P(12 + i, 12 + i) += static_cast<long double>(noise.accel_bias_rw_cov) * dt;
    }
    H = (FL.topLeftCorner<9, 9>() * H - G).eval();
  }
};

template <typename A, typename B>
double relative_difference(const A& ours, const B& reference) {
  const Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic> d =
      ours.template cast<long double>() - reference;
  return static_cast<double>(d.norm() / reference.norm());
}

TEST(Preintegration, CovariancesAndBiasJacobianAreTheDenseRecursionInExtendedPrecision) {
  ImuNoise noise;
  noise.integration_cov = 1e-8;
  const ImuCalibration bias_hat{Vector3(1e-4, -2e-4, 3e-4), Vector3(0.02, -0.01, 0.03)};
  const auto sample = [](int k) {
    return std::pair{Vector3(0.3 * std::sin(k), 0.2 * std::cos(k), 9.81),
                     Vector3(0.5 * std::cos(k), 0.4, 0.8 * std::sin(0.3 * k))};
  };
  {
    SCOPED_TRACE("fresh, both covariances");
    PreintegratedImu pim(noise, bias_hat, PreintegratedImu::Covariance::kDeltaAndCombined);
    DenseReference ref{Matrix15L::Zero(), Matrix9x6L::Zero()};
    DenseReference ref9{Matrix15L::Zero(), Matrix9x6L::Zero(), false};
    for (int k = 0; k < 100; ++k) {
      const auto [f, w] = sample(k);
      ref.step(pim.delta(), bias_hat, noise, f, w, 0.01);
      ref9.step(pim.delta(), bias_hat, noise, f, w, 0.01);
      ASSERT_TRUE(pim.integrate(f, w, 0.01));
    }
    EXPECT_LT(relative_difference(pim.combined_covariance(), ref.P), 1e-14);
    EXPECT_LT(relative_difference(pim.covariance(),
                                  Eigen::Matrix<long double, 9, 9>(ref9.P.topLeftCorner<9, 9>())),
              1e-14);
    EXPECT_LT(relative_difference(pim.bias_jacobian(), ref.H), 1e-14);
    EXPECT_EQ(pim.combined_covariance(), pim.combined_covariance().transpose());
    EXPECT_EQ(pim.covariance(), pim.covariance().transpose());
  }
  {
    SCOPED_TRACE("a measurement with a dense calibration block, integrated further");
    Eigen::Matrix<double, 15, 15> M = Eigen::Matrix<double, 15, 15>::Random();
    Matrix15 P = 1e-4 * M * M.transpose() + 1e-6 * Matrix15::Identity();
    Vector9 delta;
    delta << 0.01, -0.02, 0.03, 1.0, 2.0, -0.5, 3.0, -1.0, 0.2;
    const Matrix9x6 H = 0.1 * Eigen::Matrix<double, 9, 6>::Random();
    auto pim = PreintegratedImu::from_combined_measurement(noise, bias_hat, 0.5, delta, H, P);
    DenseReference ref{P.cast<long double>(), H.cast<long double>()};
    for (int k = 0; k < 20; ++k) {
      const auto [f, w] = sample(k);
      ref.step(pim.delta(), bias_hat, noise, f, w, 0.05);
      ASSERT_TRUE(pim.integrate(f, w, 0.05));
    }
    EXPECT_LT(relative_difference(pim.combined_covariance(), ref.P), 1e-14);
    EXPECT_LT(relative_difference(pim.bias_jacobian(), ref.H), 1e-14);
  }
}

TEST(Preintegration, RefusesBadSamples) {
  PreintegratedImu pim(ImuNoise{}, ImuCalibration{});
  EXPECT_FALSE(pim.integrate(Vector3(0, 0, NAN), Vector3::Zero(), 0.01));
  const Status s = pim.integrate(Vector3::Zero(), Vector3::Zero(), 0.0);
  EXPECT_NE(s.message().find("dt must be finite and > 0"), std::string::npos);
  EXPECT_EQ(pim.delta_t(), 0.0);  // nothing was integrated
}

}  // namespace
}  // namespace cobsp::imu
