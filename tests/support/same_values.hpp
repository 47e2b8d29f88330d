// Estimates compared bitwise: what "nothing changed" means for values.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "graph/values.hpp"

namespace cobsp::testing {

inline bool same_variable(const graph::Variable& a, const graph::Variable& b) {
  if (a.index() != b.index()) return false;
  if (const auto* x = std::get_if<geometry::NavState>(&a)) {
    const auto& y = std::get<geometry::NavState>(b);
    return x->R_WB == y.R_WB && x->p_WB == y.p_WB && x->v_WB == y.v_WB;
  }
  if (const auto* c = std::get_if<geometry::ImuCalibration>(&a)) {
    return c->vector() == std::get<geometry::ImuCalibration>(b).vector();
  }
  return std::get<graph::Point3>(a).p_W == std::get<graph::Point3>(b).p_W;
}

// Every variable bitwise equal.
inline void expect_same_estimate(const graph::Values& a, const graph::Values& b,
                                 const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  int differing = 0;
  for (const auto& [key, value] : a) {
    ASSERT_TRUE(b.contains(key)) << what << ": " << key.str();
    if (!same_variable(value, b.at(key)) && differing++ < 3) {
      ADD_FAILURE() << what << ": " << key.str() << " differs";
    }
  }
  EXPECT_EQ(differing, 0) << what;
}

}  // namespace cobsp::testing
