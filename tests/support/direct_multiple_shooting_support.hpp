#pragma once
// Helpers shared by tests/unit/test_direct_multiple_shooting.cpp and
// tests/regression/test_direct_multiple_shooting.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/derivative_check.hpp"
#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {

inline DirectSolution shoot(const ProblemInstance& p, int K) {
  MultipleShootingOptions o;
  o.intervals = K;
  return solve_multiple_shooting(p.ocp, o);
}

inline void print(const char* what, const DirectSolution& s) {
  std::cout << what << ": tf " << s.tf << " s, cost " << s.cost.total << ", "
            << s.summary.iterations << " iterations, " << s.summary.wall_s << " s ("
            << s.summary.termination << ")\n";
}

}  // namespace statlin::testing
