#include "graph/values.hpp"

namespace cobsp::graph {

std::string Key::str() const {
  // Built by appending: GCC 12's -Wrestrict misfires on "x" + to_string().
  std::string s;
  switch (kind()) {
    case VariableKind::kNavState:
      s = "x";
      break;
    case VariableKind::kCalibration:
      s = "c";
      break;
    case VariableKind::kLandmark:
      s = "l";
      break;
  }
  if (kind() != VariableKind::kLandmark) {
    s.append(std::to_string(robot()));
    s.push_back(':');
  }
  s.append(std::to_string(index()));
  return s;
}

int dim_of(VariableKind kind) {
  switch (kind) {
    case VariableKind::kNavState:
      return NavState::kDim;
    case VariableKind::kCalibration:
      return ImuCalibration::kDim;
    case VariableKind::kLandmark:
      return Point3::kDim;
  }
  return 0;
}

int dim_of(const Variable& v) {
  return std::visit([](const auto& x) { return std::decay_t<decltype(x)>::kDim; }, v);
}

namespace {
bool kind_matches(Key key, const Variable& v) {
  return static_cast<std::size_t>(key.kind()) == v.index();
}
}  // namespace

Status Values::insert(Key key, Variable value) {
  if (!kind_matches(key, value)) {
    return invalid_argument("value for " + key.str() + " has the wrong type");
  }
  if (!values_.emplace(key, std::move(value)).second) {
    return invalid_argument("variable " + key.str() + " already exists");
  }
  return Status::ok();
}

void Values::insert_or_assign(Key key, Variable value) {
  COBSP_CHECK(kind_matches(key, value), "value type for " + key.str());
  values_.insert_or_assign(key, std::move(value));
}

const Variable& Values::at(Key key) const {
  auto it = values_.find(key);
  COBSP_CHECK(it != values_.end(), "no value for " + key.str());
  return it->second;
}

void Values::retract_in_place(Key key, const double* delta) {
  auto it = values_.find(key);
  COBSP_CHECK(it != values_.end(), "no value for " + key.str());
  std::visit(
      [&](auto& x) {
        using T = std::decay_t<decltype(x)>;
        x = x.retract(Eigen::Map<const typename T::Tangent>(delta));
      },
      it->second);
}

}  // namespace cobsp::graph
