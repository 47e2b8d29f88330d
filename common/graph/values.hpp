// Variables of a factor graph: keys and the values they hold.
//
// Every robot has, per keyframe k, a NavState x(r, k) and an ImuCalibration
// c(r, k); landmarks l(id) are shared by the team. Tangent layouts are those
// of geometry/nav_state.hpp.
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <variant>
#include <vector>

#include "core/status.hpp"
#include "geometry/nav_state.hpp"

namespace cobsp::graph {

using geometry::ImuCalibration;
using geometry::NavState;
using geometry::Point3;

enum class VariableKind : std::uint8_t { kNavState = 0, kCalibration = 1, kLandmark = 2 };

// kind (8 bits) | robot (16 bits) | index (40 bits)
class Key {
 public:
  constexpr Key() = default;
  static constexpr Key nav_state(std::uint32_t robot, std::uint64_t keyframe) {
    return Key(VariableKind::kNavState, robot, keyframe);
  }
  static constexpr Key calibration(std::uint32_t robot, std::uint64_t keyframe) {
    return Key(VariableKind::kCalibration, robot, keyframe);
  }
  static constexpr Key landmark(std::uint64_t id) { return Key(VariableKind::kLandmark, 0, id); }
  constexpr VariableKind kind() const { return static_cast<VariableKind>(raw_ >> 56); }
  constexpr std::uint32_t robot() const { return (raw_ >> 40) & 0xFFFF; }
  constexpr std::uint64_t index() const { return raw_ & ((1ull << 40) - 1); }
  constexpr std::uint64_t raw() const { return raw_; }
  constexpr bool operator==(const Key&) const = default;
  constexpr auto operator<=>(const Key&) const = default;
  // "x1:29" (robot 1, keyframe 29), "c1:29", "l4758".
  std::string str() const;

 private:
  constexpr Key(VariableKind kind, std::uint32_t robot, std::uint64_t index)
      : raw_((static_cast<std::uint64_t>(kind) << 56) |
             (static_cast<std::uint64_t>(robot & 0xFFFF) << 40) | (index & ((1ull << 40) - 1))) {}
  std::uint64_t raw_ = 0;
};

struct KeyHash {
  std::size_t operator()(const Key& k) const { return std::hash<std::uint64_t>()(k.raw()); }
};

using Variable = std::variant<NavState, ImuCalibration, Point3>;

int dim_of(const Variable& v);
int dim_of(VariableKind kind);

class Values {
 public:
  // Refuses a key that exists, or a value of the wrong kind for the key.
  Status insert(Key key, Variable value);
  void insert_or_assign(Key key, Variable value);
  bool contains(Key key) const { return values_.count(key) != 0; }
  std::size_t size() const { return values_.size(); }
  const Variable& at(Key key) const;  // COBSP_CHECK: present
  template <class T>
  const T& get(Key key) const {
    return std::get<T>(at(key));
  }
  // x.retract(delta) for one variable; delta has dim_of(key) entries.
  void retract_in_place(Key key, const double* delta);
  auto begin() const { return values_.begin(); }
  auto end() const { return values_.end(); }

 private:
  std::unordered_map<Key, Variable, KeyHash> values_;
};

}  // namespace cobsp::graph
