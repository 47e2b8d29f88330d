// Field copies shared by the vendors' converters (fastdds_convert.cpp,
// cyclone_convert.cpp): Eigen <-> flat double arrays, quaternions as
// [w, x, y, z], length and enum checks with messages naming the field.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <string>

#include "core/status.hpp"

namespace cobsp::transport::convert {

// Domain matrices are row-major, so data() is the wire order.
template <class Derived>
void copy_out(const Eigen::DenseBase<Derived>& m, double* dst) {
  static_assert(Derived::IsRowMajor || Derived::ColsAtCompileTime == 1,
                "wire matrices are row-major");
  std::copy(m.derived().data(), m.derived().data() + m.size(), dst);
}

template <class Derived>
void copy_in(const double* src, Eigen::DenseBase<Derived>& m) {
  std::copy(src, src + m.size(), m.derived().data());
}

// Copies a sequence that must have exactly m.size() elements.
template <class Derived>
Status copy_in_exact(const double* src, std::size_t length, Eigen::DenseBase<Derived>& m,
                     const char* what) {
  if (length != static_cast<std::size_t>(m.size())) {
    return invalid_argument(std::string(what) + " has " + std::to_string(length) +
                            " elements, expected " + std::to_string(m.size()) + " (" +
                            std::to_string(m.rows()) + "x" + std::to_string(m.cols()) +
                            " row-major)");
  }
  copy_in(src, m);
  return Status::ok();
}

inline void quaternion_out(const Eigen::Quaterniond& q, double* wxyz) {
  wxyz[0] = q.w();
  wxyz[1] = q.x();
  wxyz[2] = q.y();
  wxyz[3] = q.z();
}

inline Eigen::Quaterniond quaternion_in(const double* wxyz) {
  return {wxyz[0], wxyz[1], wxyz[2], wxyz[3]};
}

// An IDL enum received as an integer must name one of its `count` values.
template <class DomainEnum>
Result<DomainEnum> enum_in(std::uint32_t value, std::uint32_t count, const char* what) {
  if (value >= count) {
    return invalid_argument(std::string(what) + " has unknown value " + std::to_string(value) +
                            " (known: 0.." + std::to_string(count - 1) + ")");
  }
  return static_cast<DomainEnum>(value);
}

}  // namespace cobsp::transport::convert
