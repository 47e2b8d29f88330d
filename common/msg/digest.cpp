#include "msg/digest.hpp"

#include <bit>
#include <cstring>

namespace cobsp::msg {
namespace {

class Fnv1a {
 public:
  explicit Fnv1a(std::uint64_t seed = kDigestSeed) : h_(seed) {}
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) {
      h_ ^= p[i];
      h_ *= 0x100000001b3ull;  // FNV prime
    }
  }
  void u64(std::uint64_t x) { bytes(&x, sizeof x); }
  void f64(double x) { u64(std::bit_cast<std::uint64_t>(x)); }
  template <class Derived>
  void matrix(const Eigen::DenseBase<Derived>& m) {
    // Row by row whatever the storage order: the wire order.
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) f64(m(r, c));
    }
  }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_;
};

}  // namespace

std::uint64_t digest(const MeasurementBatch& b) {
  Fnv1a h;
  h.u64(b.robot_id);
  h.u64(b.incarnation);
  h.u64(b.seq);
  h.u64(b.keyframe);
  h.f64(b.stamp);
  h.u64(b.has_initial_state);
  if (b.has_initial_state) {
    h.matrix(b.initial_state.R_WB);
    h.matrix(b.initial_state.p_WB);
    h.matrix(b.initial_state.v_WB);
  }
  h.u64(b.has_imu);
  if (b.has_imu) {
    const PreintegratedImu& m = b.imu;
    h.f64(m.delta_t);
    h.matrix(m.delta_theta);
    h.matrix(m.delta_p);
    h.matrix(m.delta_v);
    h.matrix(m.covariance);
    h.matrix(m.lin_gyro_drift);
    h.matrix(m.lin_accel_bias);
    h.matrix(m.bias_jacobian);
  }
  h.u64(b.raw_imu.size());
  for (const ImuIncrement& s : b.raw_imu) {
    h.f64(s.dt);
    h.matrix(s.specific_force_B);
    h.matrix(s.angular_rate_B);
  }
  h.u64(b.observations.size());
  for (const LandmarkObservation& o : b.observations) {
    h.u64(o.landmark_id);
    h.matrix(o.uv);
  }
  h.u64(b.relative_poses.size());
  for (const RelativePose& r : b.relative_poses) {
    h.u64(r.other_robot_id);
    h.u64(r.other_keyframe);
    h.matrix(r.p_AB);
    h.matrix(r.R_AB);
    h.matrix(r.covariance);
  }
  return h.value();
}

std::uint64_t digest_chain(std::uint64_t chain, std::uint64_t batch_digest) {
  Fnv1a h(chain);
  h.u64(batch_digest);
  return h.value();
}

}  // namespace cobsp::msg
