#pragma once
// Helpers shared by tests/unit/test_direct_hold.cpp and tests/regression/test_direct_hold.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "io/solution_file.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {

inline DirectSolution solve_hold(const ProblemInstance& p, int nodes,
                                 const DirectSolution* start = nullptr) {
  DirectOptions o;
  o.nodes = nodes;
  o.scheme = Scheme::trapezoidal_hold;
  if (start == nullptr) return solve_collocation(p.ocp, o);
  const InitialGuess g = initial_guess_from(*start);
  return solve_collocation(p.ocp, o, &g);
}

}  // namespace statlin::testing
