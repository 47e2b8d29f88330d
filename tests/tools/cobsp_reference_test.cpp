// cobsp-reference as a user runs it, on GTSAM's reference cases
// (../shared/reference/gtsam, README.txt sections 6 and 8): the exit code
// and the values of the JSON it prints. Exact Jacobians by default (the
// offsets are GTSAM's pose-prior and between shortcuts), GTSAM's with
// --gtsam-linearization (then the README's tolerances); a case without
// GTSAM's answers; unreadable input.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <ostream>

#include "reference_data.hpp"
#include "tool_run.hpp"

namespace cobsp::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kTool = COBSP_REFERENCE_TOOL;
const std::string kOut = COBSP_TEST_OUTPUT_DIR;

ToolRun run_reference(const std::string& dir, const std::vector<std::string>& args = {}) {
  std::vector<std::string> argv{kTool, dir};
  argv.insert(argv.end(), args.begin(), args.end());
  return run_tool(argv, std::chrono::seconds(300));
}

double marginal(const json& out, const std::string& name) {
  if (out.contains("gtsam") && out["gtsam"].contains("marginals_at_gtsam_map")) {
    for (const json& m : out["gtsam"]["marginals_at_gtsam_map"]) {
      if (m.value("name", "") == name) return m.value("relative_error", 1.0);
    }
  }
  ADD_FAILURE() << "no marginal " << name;
  return 1.0;
}

std::vector<std::string> marginal_names(const json& out) {
  std::vector<std::string> names;
  for (const json& m : out["gtsam"]["marginals_at_gtsam_map"]) names.push_back(m["name"]);
  return names;
}

class ReferenceTool : public ::testing::TestWithParam<std::string> {
 protected:
  std::string dir() const { return reference_dir() + "/" + GetParam(); }
};

// --gtsam-linearization: every tolerance of README.txt section 6 (and
// README-two-robot for r1, whose last state is poorly conditioned) on its
// own, and every factor linearised exactly as GTSAM does.
TEST_P(ReferenceTool, WithGtsamLinearizationEveryReadmeToleranceHolds) {
  const ToolRun run = run_reference(dir(), {"--gtsam-linearization"});
  ASSERT_EQ(run.exit_code, 0) << run.stdout_text;
  const json& out = run.json;
  EXPECT_EQ(out.value("ok", false), true);
  EXPECT_EQ(out["solve"].value("status", ""), "converged");
  const double gtsam_cost = number_at(out, "/gtsam/final_error");
  EXPECT_LT(std::abs(number_at(out, "/solve/final_cost") - gtsam_cost), 1e-6 * gtsam_cost);
  EXPECT_LT(number_at(out, "/gtsam/max_position_diff_m"), 1e-6);
  EXPECT_LT(number_at(out, "/gtsam/max_rotation_diff_rad"), 1e-8);
  EXPECT_LT(number_at(out, "/gtsam/max_velocity_diff_m_s"), 1e-7);
  EXPECT_LT(number_at(out, "/gtsam/max_calibration_diff"), 1e-9);
  EXPECT_LT(number_at(out, "/gtsam/max_landmark_diff_m"), 1e-6);
  const std::vector<std::string> names = marginal_names(out);
  EXPECT_EQ(names.size(), GetParam() == "two_robot_case" ? 7u : 4u);
  for (const std::string& name : names) {
    const bool r1_of_two = name.rfind("r1.", 0) == 0 || name.rfind("joint_cov_30x30", 0) == 0;
    EXPECT_LT(marginal(out, name), r1_of_two ? 1e-5 : 1e-6) << name;
  }
  for (const auto& [type, c] : out["gtsam"]["factor_linearization_at_gtsam_map"].items()) {
    EXPECT_LT(c.value("max_information_error", 1.0), 1e-9) << type;
    EXPECT_LT(c.value("max_gradient_error", 1.0), 1e-9) << type;
  }
}

// The default, exact Jacobians: the same cost function at GTSAM's MAP, a
// minimum of it, and marginals off by GTSAM's shortcuts only: the factors
// agree except the pose prior and between factors.
TEST_P(ReferenceTool, ExactByDefaultAndOffOnlyByGtsamsShortcuts) {
  const ToolRun run = run_reference(dir());
  ASSERT_EQ(run.exit_code, 0) << run.stdout_text;
  const json& out = run.json;
  EXPECT_EQ(out.value("linearization", ""), "exact");
  const double gtsam_cost = number_at(out, "/gtsam/final_error");
  EXPECT_LT(std::abs(number_at(out, "/gtsam/our_cost_at_gtsam_map") - gtsam_cost),
            1e-12 * gtsam_cost);
  EXPECT_LT(number_at(out, "/gtsam/newton_decrement_at_our_map"), 1e-12);
  for (const auto& [type, c] : out["gtsam"]["factor_linearization_at_gtsam_map"].items()) {
    if (type == "prior_pose" || type == "between_pose") {
      EXPECT_GT(c.value("max_information_error", 0.0), 1e-6) << type;
    } else {
      EXPECT_LT(c.value("max_information_error", 1.0), 1e-9) << type;
    }
  }
  // README.txt section 8's offsets (pose prior exchanged alone, two digits).
  if (GetParam() == "small_case") {
    EXPECT_NEAR(marginal(out, "cov_last_bias_6x6_acc_gyro"), 6.3e-6, 0.3e-6);
    EXPECT_NEAR(marginal(out, "cov_last_pose_6x6_rot_trans_body"), 7.2e-7, 0.36e-7);
  } else if (GetParam() == "small_case_turn") {
    EXPECT_NEAR(marginal(out, "cov_last_pose_6x6_rot_trans_body"), 9.1e-5, 0.45e-5);
    EXPECT_NEAR(marginal(out, "cov_last_vel_3x3_nav"), 5.5e-5, 0.28e-5);
  }
  ASSERT_TRUE(out["last_marginals_at_our_map"].is_array());
}

INSTANTIATE_TEST_SUITE_P(Gtsam, ReferenceTool,
                         ::testing::Values("small_case", "small_case_turn", "two_robot_case"),
                         [](const auto& info) { return info.param; });

// A copy of small_case without GTSAM's answers (no map_* files): the MAP and
// the last keyframe's marginals are still printed, the same as with them.
TEST(ReferenceToolNewCase, WithoutGtsamsAnswersPrintsTheMarginals) {
  const fs::path copy = fs::path(kOut) / "small_case_without_answers";
  fs::remove_all(copy);
  fs::create_directories(copy);
  for (const auto& e : fs::directory_iterator(reference_dir() + "/small_case")) {
    if (e.path().filename().string().rfind("map_", 0) != 0) {
      fs::copy_file(e.path(), copy / e.path().filename());
    }
  }
  const ToolRun bare = run_reference(copy.string());
  ASSERT_EQ(bare.exit_code, 0) << bare.stdout_text;
  EXPECT_TRUE(bare.json["gtsam"].is_null());
  const ToolRun full = run_reference(reference_dir() + "/small_case");
  ASSERT_EQ(full.exit_code, 0);
  const json& m = bare.json["last_marginals_at_our_map"];
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0]["keyframe"], 29);
  const Eigen::MatrixXd P = to_matrix(m[0]["joint_15x15"]);
  ASSERT_EQ(P.rows(), 15);
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(P).info(), Eigen::Success) << "not positive definite";
  EXPECT_LT(relative_error(P, to_matrix(full.json["last_marginals_at_our_map"][0]["joint_15x15"])),
            1e-9);
  EXPECT_EQ(to_matrix(m[0]["position_W_m2"]), P.topLeftCorner(3, 3));
}

// A malformed copy of each file a case is read from: a clear error naming
// the file (and line) and exit code 2, never a crash (also under ASan).
struct Malformed {
  std::string name;      // test label
  std::string case_dir;  // under the reference data
  std::string file;
  std::string find, replace;  // first occurrence; find empty: replace the whole file
  std::string expected;       // in the error
};

void PrintTo(const Malformed& m, std::ostream* os) { *os << m.name; }

class MalformedInput : public ::testing::TestWithParam<Malformed> {};

TEST_P(MalformedInput, IsAClearErrorWithExitCode2) {
  const Malformed& m = GetParam();
  const fs::path copy = fs::path(kOut) / ("malformed_" + m.name);
  fs::remove_all(copy);
  fs::create_directories(copy.parent_path());
  fs::copy(reference_dir() + "/" + m.case_dir, copy, fs::copy_options::recursive);
  std::string text;
  {
    std::ifstream in(copy / m.file);
    ASSERT_TRUE(in) << m.file;
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  if (m.find.empty()) {
    text = m.replace;
  } else {
    const auto at = text.find(m.find);
    ASSERT_NE(at, std::string::npos) << m.find;
    text.replace(at, m.find.size(), m.replace);
  }
  std::ofstream(copy / m.file, std::ios::trunc) << text;
  const ToolRun run = run_reference(copy.string());
  EXPECT_EQ(run.exit_code, 2) << run.stdout_text;
  EXPECT_EQ(run.json.value("ok", true), false);
  const std::string error = run.json.value("error", "");
  EXPECT_NE(error.find(m.file), std::string::npos) << error;
  EXPECT_NE(error.find(m.expected), std::string::npos) << error;
}

const std::string kPose = "prior_pose x0 mean=truth_keyframes[0] sigmas=0.01,0.01,0.01,1,1,1";

INSTANTIATE_TEST_SUITE_P(
    EveryFile, MalformedInput,
    ::testing::Values(
        Malformed{"zero_pixel_sigma", "small_case", "factors.txt", "sigma=0.5", "sigma=0",
                  "factors.txt:35: sigma: 0 must be finite and > 0"},
        Malformed{"two_pose_sigmas", "small_case", "factors.txt", kPose,
                  "prior_pose x0 mean=truth_keyframes[0] sigmas=0.01,0.01",
                  "sigmas needs 6 values, got 2"},
        Malformed{"nan_pose_sigma", "small_case", "factors.txt", "sigmas=0.01,", "sigmas=nan,",
                  "must be finite and > 0"},
        Malformed{"pixel_not_a_number", "small_case", "factors.txt", "582.66812570853585", "x",
                  "finite pixel coordinates"},
        Malformed{"wrong_key_kind", "small_case", "factors.txt", "projection x0", "projection v0",
                  "must be of kind x"},
        Malformed{"unknown_factor", "small_case", "factors.txt", "prior_vel v0", "prior_acc v0",
                  "unknown factor type 'prior_acc'"},
        Malformed{"preintegration_index", "small_case", "factors.txt", "preintegrated.jsonl[i=0]",
                  "preintegrated.jsonl[i=999]", "out of range"},
        Malformed{"landmark_without_value", "small_case", "factors.txt", "projection x0 l4758",
                  "projection x0 l1", "l1 has no initial value"},
        Malformed{"between_three_q", "two_robot_case", "factors.txt", "measured_q_wxyz=1,0,0,0",
                  "measured_q_wxyz=1,0,0", "measured_q_wxyz needs 4 values"},
        Malformed{"between_zero_q", "two_robot_case", "factors.txt", "measured_q_wxyz=1,0,0,0",
                  "measured_q_wxyz=0,0,0,0", "zero norm"},
        Malformed{"between_two_t", "two_robot_case", "factors.txt", "measured_t=0,-30,0",
                  "measured_t=0,-30", "measured_t needs 3 values"},
        Malformed{"state_short_row", "small_case", "initial_values.txt",
                  "0 0 0 100 1 0 0 0 15 0 0 0 0 0 0 0 0", "0 0 0 100 1 0 0 0 15 0 0 0 0 0 0 0",
                  "initial_values.txt:3: a state row needs 17 columns, got 16"},
        Malformed{"state_nan", "small_case", "initial_values.txt",
                  "0 0 0 100 1 0 0 0 15 0 0 0 0 0 0 0 0", "0 0 0 100 1 0 0 0 nan 0 0 0 0 0 0 0 0",
                  "initial_values.txt:3: not a number"},
        Malformed{"truth_zero_quaternion", "small_case", "truth_keyframes.txt", "100 1 0 0 0 15",
                  "100 0 0 0 0 15", "zero norm"},
        Malformed{"landmark_short_row", "small_case", "landmarks.txt",
                  "4758 -40.361733816743559 -65.643167495131749 -0.0063289349808862694 1",
                  "4758 -40.361733816743559 -65.643167495131749", "a landmark row needs 8 columns"},
        Malformed{"preintegration_not_json", "small_case", "preintegrated.jsonl", "{", "[{",
                  "preintegrated.jsonl:1"},
        Malformed{"preintegration_short_theta", "small_case", "preintegrated.jsonl", "\"theta\":[",
                  "\"theta\":[1,", "theta must be 3x1"},
        Malformed{"params_zero_gyro_noise", "small_case", "params.json",
                  "\"gtsam_gyroscopeCovariance\":", "\"gtsam_gyroscopeCovariance\":0,\"x\":",
                  "gyro_cov must be finite and > 0"},
        Malformed{"params_missing_camera", "small_case", "params.json", "\"camera\"", "\"kamera\"",
                  "camera must be an object"},
        Malformed{"params_not_json", "small_case", "params.json", "",
                  "{\"speed_m_s\":", "params.json"},
        Malformed{"map_estimate_short_row", "small_case", "map_estimate.txt",
                  "0 0.070829408688628845", "0", "map_estimate.txt:3: a state row needs 17"},
        Malformed{"map_summary_not_json", "small_case", "map_summary.json", "", "{",
                  "map_summary.json"},
        Malformed{"map_summary_wrong_size", "small_case", "map_summary.json",
                  "\"cov_last_vel_3x3_nav\": [", "\"cov_last_vel_3x3_nav\": [[1],",
                  "cov_last_vel_3x3_nav must be 3x3"},
        Malformed{"linearization_not_json", "small_case", "map_linearization.jsonl", "{\"i\":0",
                  "{\"i\":", "map_linearization.jsonl:1"},
        Malformed{"raw_two_pose_sigmas", "scenario_full", "params.json",
                  "\"prior_pose_sigmas_rot_rad_then_pos_m\":[0.01,0.01,0.01,1,1,1]",
                  "\"prior_pose_sigmas_rot_rad_then_pos_m\":[0.01,0.01]",
                  "params.json: prior_pose_sigmas_rot_rad_then_pos_m needs 6 numbers"},
        Malformed{"raw_zero_pixel_sigma", "scenario_full", "params.json", "\"pixel_sigma\":0.5",
                  "\"pixel_sigma\":0", "sigmas must be > 0"},
        Malformed{"raw_zero_imu_per_keyframe", "scenario_full", "params.json",
                  "\"imu_per_keyframe\":100", "\"imu_per_keyframe\":0", "imu_per_keyframe >= 1"},
        Malformed{"raw_imu_not_a_number", "scenario_full", "imu.txt", "0 0.00 0.10496823639179326",
                  "0 0.00 x", "imu.txt:2: expected k t fx fy fz wx wy wz"},
        Malformed{"raw_pixel_far_keyframe", "scenario_full", "pixels.txt", "0 4695 348.8",
                  "99999999 4695 348.8", "pixels.txt:2: keyframe 99999999 is after the last"},
        Malformed{"raw_landmark_negative_id", "scenario_full", "landmarks.txt",
                  "0 -2130.7681010971323", "-7 -2130.7681010971323",
                  "landmarks.txt:2: id must be a non-negative integer"},
        Malformed{"linearization_block_size", "small_case", "map_linearization.jsonl",
                  "\"A\":{\"x0\":[[100,0,0,0,0,0],", "\"A\":{\"x0\":[[100,0,0,0,0],",
                  "wrong size"}),
    [](const auto& info) { return info.param.name; });

// The raw layout, keyframe by keyframe: incremental ends where batch does.
TEST(ReferenceToolRaw, IncrementalEndsAtTheBatchEstimate) {
  const std::string dir = reference_dir() + "/scenario_full";
  const ToolRun batch = run_reference(dir, {"--keyframes", "40", "--batch"});
  const ToolRun incremental = run_reference(dir, {"--keyframes", "40"});  // the default
  ASSERT_EQ(batch.exit_code, 0) << batch.stdout_text;
  ASSERT_EQ(incremental.exit_code, 0) << incremental.stdout_text;
  EXPECT_EQ(batch.json["keyframes"], 40);
  EXPECT_EQ(incremental.json["incremental"], true);
  EXPECT_EQ(batch.json["incremental"], false);
  EXPECT_NEAR(number_at(incremental.json, "/final_cost"), number_at(batch.json, "/final_cost"),
              1e-6 * number_at(batch.json, "/final_cost"));
  for (int i = 0; i < 3; ++i) {
    const std::string p = "/last_state/p_WB/" + std::to_string(i);
    EXPECT_NEAR(number_at(incremental.json, p), number_at(batch.json, p), 1e-3);
  }
}

}  // namespace
}  // namespace cobsp::testing
