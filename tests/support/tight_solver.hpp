// Solver options for comparisons against reference solutions: LM run until
// the cost stops changing at machine precision.
#pragma once

#include "graph/batch_solver.hpp"

namespace cobsp::testing {

inline graph::SolverOptions tight_solver() {
  graph::SolverOptions o;
  o.relative_tolerance = 1e-16;
  o.absolute_tolerance = 1e-16;
  o.max_iterations = 200;
  return o;
}

}  // namespace cobsp::testing
