#pragma once
// Helpers shared by tests/unit/test_indirect_shooting.cpp and
// tests/regression/test_indirect_shooting.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <sstream>

#include "core/derivative_check.hpp"
#include "io/solution_file.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "shooting/shooting_function.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {

struct JacobianReport {
  DerivativeCheck check;
  double evaluate_s = 0.0, jacobian_s = 0.0;
};

inline ShootingOptions tight(int arcs) {
  ShootingOptions o;
  o.arcs = arcs;
  o.rtol = 1e-12;  // the differences divide the integration error by the step; the
                   // sensitivities keep their default tolerance
  o.atol = 1e-12;
  return o;
}

}  // namespace statlin::testing
