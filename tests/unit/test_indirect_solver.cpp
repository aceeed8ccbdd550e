// The indirect solver (shooting/indirect_solver.hpp): KINSOL on the shooting
// equations, checked against the double integrator's closed form (fixed and
// free tf, single and multiple shooting); recovery from residuals that cannot
// be evaluated; the NLopt fallback; and Problem 5 from a coarse direct solution.
//
// Here the in-process tests; the long tests are in tests/regression/test_indirect_solver.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "direct/collocation.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "shooting/indirect_solver.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {
namespace {

using testing::sci;

IndirectOptions with_arcs(int arcs) {
  IndirectOptions o;
  o.shooting.arcs = arcs;
  o.shooting.rtol = 1e-12;
  o.shooting.atol = 1e-12;
  o.output_points_per_arc = 21;
  return o;
}

TEST(IndirectSolver, DoubleIntegratorFixedFinalTimeMatchesTheClosedForm) {
  const auto p = load_problem("double_integrator", {});
  const DoubleIntegrator model(p.config);
  const auto exact = model.analytic_solution(1.0);
  for (int arcs : {1, 3}) {
    IndirectGuess guess;
    guess.costate0 = Eigen::Vector2d::Zero();
    const IndirectSolution sol = solve_indirect(p.ocp, guess, with_arcs(arcs));
    ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
    EXPECT_LE((sol.costate0 - exact.costate(0.0)).cwiseAbs().maxCoeff(), 1e-8)
        << sol.costate0.transpose();
    ::testing::Test::RecordProperty("fixed_tf_" + std::to_string(arcs) + "_arcs_newton_iterations",
                                    sol.summary.iterations);
    ::testing::Test::RecordProperty("fixed_tf_" + std::to_string(arcs) + "_arcs_residual",
                                    sci(sol.summary.residual));
    const Extremal& e = sol.extremal;
    ASSERT_EQ(e.s.size(), 21u * arcs);
    for (std::size_t k = 0; k < e.s.size(); ++k) {
      const double t = e.s[k] * e.tf;
      EXPECT_LE((e.z.col(k) - exact.state(t)).cwiseAbs().maxCoeff(), 1e-8);
      EXPECT_LE((e.costate.col(k) - exact.costate(t)).cwiseAbs().maxCoeff(), 1e-8);
      EXPECT_NEAR(e.u(0, k), exact.control(t), 1e-8);
    }
    EXPECT_NEAR(sol.cost.total, 6.0, 1e-8);  // int u^2/2 = 6 / tf^3, Simpson exact on the quadratic
  }
}

// tf free with running cost c + u^2/2 from (0,0) to (1,0): tf* = (18/c)^(1/4),
// and H(tf) = 0 is the extra equation.
TEST(IndirectSolver, DoubleIntegratorFreeFinalTimeMatchesTheClosedForm) {
  const auto p = load_problem("double_integrator", {"tf_free=true", "time_weight=1.0", "tf=1.5"});
  const DoubleIntegrator model(p.config);
  const double tf_star = std::pow(18.0, 0.25);
  const auto exact = model.analytic_solution(tf_star);
  for (int arcs : {1, 3}) {
    IndirectGuess guess;
    guess.costate0 = Eigen::Vector2d(1.0, 1.0);
    guess.tf = 1.5;
    const IndirectSolution sol = solve_indirect(p.ocp, guess, with_arcs(arcs));
    ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
    EXPECT_NEAR(sol.tf, tf_star, 1e-8);
    EXPECT_LE((sol.costate0 - exact.costate(0.0)).cwiseAbs().maxCoeff(), 1e-8)
        << sol.costate0.transpose() << " vs " << exact.costate(0.0).transpose();
    EXPECT_LE(sol.extremal.hamiltonian.cwiseAbs().maxCoeff(), 1e-8);  // H = 0 all along
    ::testing::Test::RecordProperty("free_tf_" + std::to_string(arcs) + "_arcs_newton_iterations",
                                    sol.summary.iterations);
    ::testing::Test::RecordProperty("free_tf_" + std::to_string(arcs) + "_arcs_tf_error",
                                    sci(std::abs(sol.tf - tf_star)));
  }
}

// A square system whose residual cannot be evaluated for x0 > 1.5 (as a flow
// that cannot be integrated past some costate): the first Newton step from
// x0 = 0.1 on x^2 = 2 jumps to ~10 and must be shortened, not abort the solve.
class ForbiddenRegion final : public NonlinearSystem {
 public:
  int size() const override { return 2; }
  void residual(const Eigen::VectorXd& x, Eigen::VectorXd& F) override {
    if (x(0) > 1.5) throw SolverError("outside the domain");
    F.resize(2);
    F << x(0) * x(0) - 2.0, x(1) - 3.0;
  }
  void residual_and_jacobian(const Eigen::VectorXd& x, Eigen::VectorXd& F,
                             Eigen::MatrixXd& J) override {
    residual(x, F);
    J.resize(2, 2);
    J << 2 * x(0), 0, 0, 1;
  }
};

TEST(IndirectSolver, RecoversFromResidualsThatCannotBeEvaluated) {
  ForbiddenRegion system;
  NewtonOptions o;
  o.nlopt_fallback = false;
  const NewtonResult r = solve_nonlinear_system(system, Eigen::Vector2d(0.1, 0.0), o);
  ASSERT_TRUE(r.summary.converged) << r.summary.report();
  EXPECT_NEAR(r.x(0), std::sqrt(2.0), 1e-10);
  EXPECT_GT(r.summary.recoverable_failures, 0);
  EXPECT_EQ(r.summary.last_failure, "outside the domain");
}

// With jacobian_with_every_residual every evaluation comes with its Jacobian,
// and KINSOL's request for the Jacobian at an accepted point finds it: the
// same iterates, no residual without Jacobian, fewer evaluations in all.
class CountingSystem final : public NonlinearSystem {
 public:
  int residuals = 0, jacobians = 0;
  int size() const override { return 2; }
  void residual(const Eigen::VectorXd& x, Eigen::VectorXd& F) override {
    ++residuals;
    F.resize(2);
    F << x(0) * x(0) - 2.0, std::exp(x(1)) - 3.0;
  }
  void residual_and_jacobian(const Eigen::VectorXd& x, Eigen::VectorXd& F,
                             Eigen::MatrixXd& J) override {
    ++jacobians;
    F.resize(2);
    F << x(0) * x(0) - 2.0, std::exp(x(1)) - 3.0;
    J.resize(2, 2);
    J << 2 * x(0), 0, 0, std::exp(x(1));
  }
};

TEST(IndirectSolver, JacobianWithEveryResidualKeepsTheIterates) {
  NewtonOptions o;
  o.nlopt_fallback = false;
  CountingSystem plain, eager;
  const NewtonResult a = solve_nonlinear_system(plain, Eigen::Vector2d(3.0, 2.0), o);
  o.jacobian_with_every_residual = true;
  const NewtonResult b = solve_nonlinear_system(eager, Eigen::Vector2d(3.0, 2.0), o);
  ASSERT_TRUE(a.summary.converged && b.summary.converged) << b.summary.report();
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.summary.residual_history, b.summary.residual_history);
  EXPECT_GT(plain.residuals, 0);
  EXPECT_EQ(eager.residuals, 0);
  EXPECT_LT(eager.jacobians, plain.residuals + plain.jacobians);
}

// The same on a real flow: the double integrator with free tf from a guess
// whose first Newton step makes tf negative, where the flow is undefined.
TEST(IndirectSolver, RecoversFromANegativeFinalTimeStep) {
  const auto p = load_problem("double_integrator", {"tf_free=true", "time_weight=1.0"});
  IndirectGuess guess;
  guess.costate0 = Eigen::Vector2d(5.0, 0.5);
  guess.tf = 1.0;
  IndirectOptions o = with_arcs(1);
  o.newton.nlopt_fallback = false;
  const IndirectSolution sol = solve_indirect(p.ocp, guess, o);
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  EXPECT_NEAR(sol.tf, std::pow(18.0, 0.25), 1e-8);
  EXPECT_GT(sol.summary.recoverable_failures, 0) << sol.summary.report();
  ::testing::Test::RecordProperty("negative_tf_recoverable_failures",
                                  sol.summary.recoverable_failures);
}

// KINSOL stopped after one iteration per run: NLopt takes over from its best
// point, then KINSOL polishes.
TEST(IndirectSolver, NloptFallbackTakesOverWhenKinsolStalls) {
  const auto p = load_problem("double_integrator", {"tf_free=true", "time_weight=1.0"});
  IndirectGuess guess;
  guess.costate0 = Eigen::Vector2d(1.0, 1.0);
  guess.tf = 1.0;
  IndirectOptions o = with_arcs(1);
  o.newton.max_iterations = 1;
  o.newton.restarts = 0;
  o.newton.nlopt_algorithm = "LD_LBFGS";
  const IndirectSolution sol = solve_indirect(p.ocp, guess, o);
  EXPECT_NE(sol.summary.solver.find("NLopt LD_LBFGS"), std::string::npos);
  EXPECT_GT(sol.summary.nlopt_evaluations, 0);
  EXPECT_TRUE(sol.summary.converged) << sol.summary.report();
  EXPECT_NEAR(sol.tf, std::pow(18.0, 0.25), 1e-8);
}

}  // namespace
}  // namespace statlin::testing
