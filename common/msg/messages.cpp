#include "msg/messages.hpp"

namespace cobsp::msg {
namespace {
// Quaternions compare by coefficients: q and -q are different messages.
bool same(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.coeffs() == b.coeffs();
}
}  // namespace

const char* to_string(EstimatorHealth health) {
  switch (health) {
    case EstimatorHealth::kOk:
      return "ok";
    case EstimatorHealth::kDegraded:
      return "degraded";
    case EstimatorHealth::kLost:
      return "lost";
  }
  return "unknown";
}

const char* to_string(PlanMethod method) {
  switch (method) {
    case PlanMethod::kBsp:
      return "BSP";
    case PlanMethod::kBspCalib:
      return "BSP-Calib";
    case PlanMethod::kShortestPath:
      return "Shortest-Path";
    case PlanMethod::kExpendableMr:
      return "Expendable-MR";
    case PlanMethod::kBspMr:
      return "BSP-MR";
  }
  return "unknown";
}

const char* to_string(RobotRole role) {
  switch (role) {
    case RobotRole::kStrategic:
      return "strategic";
    case RobotRole::kExpendable:
      return "expendable";
  }
  return "unknown";
}

bool Belief::operator==(const Belief& o) const {
  return robot_id == o.robot_id && seq == o.seq && stamp == o.stamp && keyframe == o.keyframe &&
         p_WB == o.p_WB && v_WB == o.v_WB && same(q_WB, o.q_WB) && gyro_drift == o.gyro_drift &&
         accel_bias == o.accel_bias && covariance == o.covariance && cross == o.cross &&
         health == o.health && digest == o.digest;
}

bool CameraModel::operator==(const CameraModel& o) const {
  return fx == o.fx && fy == o.fy && cx == o.cx && cy == o.cy && width == o.width &&
         height == o.height && pixel_sigma == o.pixel_sigma && same(q_BC, o.q_BC) && p_BC == o.p_BC;
}

}  // namespace cobsp::msg
