// Content checks for every message: finite numbers, unit quaternions,
// symmetric positive semi-definite covariances, bounds, ordering. Publishers
// run them before sending and subscribers on every received sample, so a
// malformed or hostile sample is refused with a message naming the field.
#pragma once

#include "core/status.hpp"
#include "msg/messages.hpp"

namespace cobsp::msg {

Status validate(const Belief& belief);
Status validate(const MeasurementBatch& batch);
Status validate(const Plan& plan);
Status validate(const TeamMember& member);
Status validate(const KnownRegion& region);
Status validate(const ImuSamples& samples);
Status validate(const CameraFrame& frame);
Status validate(const SensorFrame& frame);
Status validate(const TeamDecision& decision);
Status validate(const RepairRequest& request);
Status validate(const GroundTruth& truth);

// Building blocks, exposed for the estimator's own inputs.
// `what` names the field in the message, e.g. "Belief.covariance".
Status check_finite(const Eigen::Ref<const Eigen::MatrixXd>& m, const std::string& what);
Status check_unit_quaternion(const Eigen::Quaterniond& q, const std::string& what);
// Symmetric to 1e-9 relative and positive semi-definite to 1e-9 relative.
Status check_covariance(const Eigen::Ref<const Eigen::MatrixXd>& cov, const std::string& what);

}  // namespace cobsp::msg
