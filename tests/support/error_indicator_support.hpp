#pragma once
// Helpers shared by tests/unit/test_error_indicator.cpp and
// tests/regression/test_error_indicator.cpp.
#include <gtest/gtest.h>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {

inline DirectSolution coarse_solution(const std::shared_ptr<const Ocp>& ocp) {
  DirectOptions d;
  d.nodes = 21;
  const DirectSolution sol = solve_collocation(ocp, d);
  EXPECT_TRUE(sol.summary.converged);
  return sol;
}

}  // namespace statlin::testing
