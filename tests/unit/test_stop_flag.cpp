// The stop flag of the long loops (StopFlag, core/errors.hpp): set, it ends
// IPOPT (collocation, multiple shooting), the Newton driver (the indirect
// method), the Monte Carlo and a continuation with Interrupted; unset, it
// changes no bit. The Python module sets it from its Ctrl-C handler
// (tests/python/test_interrupt.py interrupts each loop while it runs).
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>

#include "core/errors.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "problems/registry.hpp"
#include "shooting/indirect_solver.hpp"
#include "studies/continue_path.hpp"
#include "studies/solve.hpp"

namespace statlin::testing {
namespace {

std::atomic<bool> stop_now{true}, go_on{false};

TEST(StopFlag, StopsTheDirectMethodsAndAnUnsetFlagChangesNothing) {
  const auto ocp = load_problem("linear_oscillator", {}).ocp;
  for (const Method method : {Method::direct, Method::multiple_shooting}) {
    SolveOptions o;
    o.method = method;
    o.direct.nodes = 11;
    const Solution reference = solve(ocp, o);
    ASSERT_TRUE(reference.converged());
    o.direct.ipopt.stop = &go_on;
    const Solution unstopped = solve(ocp, o);
    EXPECT_EQ(unstopped.solution.z, reference.solution.z);
    EXPECT_EQ(unstopped.solution.summary.iterations, reference.solution.summary.iterations);
    o.direct.ipopt.stop = &stop_now;
    EXPECT_THROW(solve(ocp, o), Interrupted) << method_name(method);
  }
}

TEST(StopFlag, StopsTheNewtonDriver) {
  const auto ocp = load_problem("double_integrator", {}).ocp;
  IndirectGuess guess;
  guess.costate0 = Eigen::Vector2d::Zero();
  IndirectOptions o;
  const IndirectSolution reference = solve_indirect(ocp, guess, o);
  ASSERT_TRUE(reference.summary.converged);
  o.newton.stop = &go_on;
  EXPECT_EQ(solve_indirect(ocp, guess, o).unknowns, reference.unknowns);
  o.newton.stop = &stop_now;
  EXPECT_THROW(solve_indirect(ocp, guess, o), Interrupted);
}

TEST(StopFlag, StopsTheMonteCarlo) {
  const auto p = load_problem("linear_oscillator", {});
  const ControlLaw law = ControlLaw::constant(Eigen::VectorXd::Constant(1, 0.5));
  MonteCarloOptions o;
  o.samples = 40;
  o.steps = 40;
  o.outputs = 5;
  o.threads = 2;
  const MonteCarloResult reference = run_monte_carlo(*p.ocp, 2.0, law, o);
  o.stop = &go_on;
  EXPECT_EQ(run_monte_carlo(*p.ocp, 2.0, law, o).final_cov, reference.final_cov);
  o.stop = &stop_now;
  EXPECT_THROW(run_monte_carlo(*p.ocp, 2.0, law, o), Interrupted);
}

TEST(StopFlag, StopsAContinuationBeforeItWritesAFile) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "statlin_stop_flag_continuation";
  std::filesystem::remove_all(dir);
  ContinuePathOptions o;
  o.config = "linear_oscillator";
  o.param = "sigma_scale";
  o.from = 1.0;
  o.to = 2.0;
  o.method = "direct";
  o.nodes = 11;
  o.out = dir.string();
  o.stop = &stop_now;
  EXPECT_THROW(continue_path(o), Interrupted);
  EXPECT_TRUE(!std::filesystem::exists(dir) || std::filesystem::is_empty(dir));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace statlin::testing
