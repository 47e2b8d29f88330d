#include "msg/digest.hpp"

#include <cstring>
#include <type_traits>

#include "msg/limits.hpp"

namespace cobsp::msg {
namespace {

std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;  // FNV prime
  }
  return h;
}

class Writer {
 public:
  template <class T>
  void scalar(const T& x) {
    static_assert(std::is_arithmetic_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&x), sizeof x);
  }
  void flag(const bool& b) { scalar(static_cast<std::uint8_t>(b)); }
  template <class Derived>
  void matrix(const Eigen::DenseBase<Derived>& m) {
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) scalar(double(m(r, c)));
    }
  }
  template <class V, class F>
  void sequence(const V& v, std::size_t, F&& each) {
    scalar(static_cast<std::uint64_t>(v.size()));
    for (const auto& x : v) each(x);
  }
  std::string bytes_;
};

class Reader {
 public:
  explicit Reader(std::string_view bytes) : bytes_(bytes) {}
  template <class T>
  void scalar(T& x) {
    static_assert(std::is_arithmetic_v<T>);
    if (!ok_ || bytes_.size() - at_ < sizeof x) {
      ok_ = false;
      return;
    }
    std::memcpy(&x, bytes_.data() + at_, sizeof x);
    at_ += sizeof x;
  }
  void flag(bool& b) {
    std::uint8_t v = 0;
    scalar(v);
    ok_ = ok_ && v <= 1;
    b = v == 1;
  }
  template <class Derived>
  void matrix(Eigen::DenseBase<Derived>& m) {
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) {
        double x = 0;
        scalar(x);
        m(r, c) = x;
      }
    }
  }
  template <class V, class F>
  void sequence(V& v, std::size_t bound, F&& each) {
    std::uint64_t n = 0;
    scalar(n);
    if (!ok_ || n > bound) {
      ok_ = false;
      return;
    }
    v.resize(n);
    for (auto& x : v) each(x);
  }
  bool done() const { return ok_ && at_ == bytes_.size(); }

 private:
  std::string_view bytes_;
  std::size_t at_ = 0;
  bool ok_ = true;
};

// Every field, in order; B is MeasurementBatch or const MeasurementBatch.
template <class Io, class B>
void fields(Io& io, B& b) {
  io.scalar(b.robot_id);
  io.scalar(b.incarnation);
  io.scalar(b.seq);
  io.scalar(b.keyframe);
  io.scalar(b.stamp);
  io.flag(b.has_initial_state);
  io.matrix(b.initial_state.R_WB);
  io.matrix(b.initial_state.p_WB);
  io.matrix(b.initial_state.v_WB);
  io.flag(b.has_imu);
  auto& m = b.imu;
  io.scalar(m.delta_t);
  io.matrix(m.delta_theta);
  io.matrix(m.delta_p);
  io.matrix(m.delta_v);
  io.matrix(m.covariance);
  io.matrix(m.lin_gyro_drift);
  io.matrix(m.lin_accel_bias);
  io.matrix(m.bias_jacobian);
  io.sequence(b.raw_imu, kMaxImuSamples, [&](auto& s) {
    io.scalar(s.dt);
    io.matrix(s.specific_force_B);
    io.matrix(s.angular_rate_B);
  });
  io.sequence(b.observations, kMaxObservations, [&](auto& o) {
    io.scalar(o.landmark_id);
    io.matrix(o.uv);
  });
  io.sequence(b.relative_poses, kMaxRelativePoses, [&](auto& r) {
    io.scalar(r.other_robot_id);
    io.scalar(r.other_keyframe);
    io.matrix(r.p_AB);
    io.matrix(r.R_AB);
    io.matrix(r.covariance);
  });
}

}  // namespace

std::string encode(const MeasurementBatch& batch) {
  Writer w;
  fields(w, batch);
  return std::move(w.bytes_);
}

Result<MeasurementBatch> decode(std::string_view bytes) {
  MeasurementBatch b;
  Reader r(bytes);
  fields(r, b);
  if (!r.done()) {
    return invalid_argument("MeasurementBatch bytes (" + std::to_string(bytes.size()) +
                            "): truncated, over a bound, or followed by more");
  }
  return b;
}

std::uint64_t digest(const MeasurementBatch& batch) {
  const std::string bytes = encode(batch);
  return fnv1a(kDigestSeed, bytes.data(), bytes.size());
}

std::uint64_t digest_chain(std::uint64_t chain, std::uint64_t batch_digest) {
  return fnv1a(chain, &batch_digest, sizeof batch_digest);
}

}  // namespace cobsp::msg
