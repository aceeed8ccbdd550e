#pragma once
// Helpers shared by tests/unit/test_direct_collocation.cpp and
// tests/regression/test_direct_collocation.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {

inline DirectSolution solve(const ProblemInstance& p, int nodes, Scheme scheme) {
  DirectOptions o;
  o.nodes = nodes;
  o.scheme = scheme;
  return solve_collocation(p.ocp, o);
}

}  // namespace statlin::testing
