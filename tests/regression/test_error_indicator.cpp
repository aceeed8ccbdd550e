// The error indicator of Proposition 3: phi from the true drift's Jacobian
// over the 3-sigma box, against closed forms.
//
// Here the long tests; the in-process tests are in tests/unit/test_error_indicator.cpp.
#include <gtest/gtest.h>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "support/error_indicator_support.hpp"

namespace statlin::testing {
namespace {

TEST(ErrorIndicator, IsZeroWithoutUncertaintyAndGrowsWithTheMassSpread) {
  const auto di = load_problem("double_integrator", {}).ocp;
  EXPECT_EQ(error_indicator(*di, coarse_solution(di)), 0.0);
  // Open-loop descent: D_x b holds the kinematic identity block (|.|_2 >= 1);
  // the thrust / mu^2 terms are ~1e-3 of it. The indicator follows |P|, which
  // the mass variance dominates: 25 times P0 gives about 25 times the indicator.
  const auto narrow = load_problem("powered_descent_open_loop", {}).ocp;
  const auto wide = load_problem("powered_descent_open_loop", {"P0_scale=25"}).ocp;
  const DirectSolution a = coarse_solution(narrow), b = coarse_solution(wide);
  EXPECT_GE(drift_jacobian_bound(*narrow, a.z.col(0).data(), a.u.col(0).data()), 1.0);
  const double ia = error_indicator(*narrow, a), ib = error_indicator(*wide, b);
  EXPECT_GT(ia, 0.0);
  EXPECT_GT(ib, 10 * ia);
  EXPECT_LT(ib, 40 * ia);
}

}  // namespace
}  // namespace statlin::testing
