// The Hamiltonian of the indirect method (shooting/hamiltonian.hpp), for every
// registered problem: its gradient and Hessian against central differences,
// the state-costate flow's Jacobian (with the implicit du*/dY term) against
// central differences of the flow, the structure of a Hamiltonian flow, and
// the two control maximisations (closed form for the norm-bounded thrust,
// Newton with Legendre-Clebsch for smooth controls).
//
// Here the long tests; the in-process tests are in tests/unit/test_indirect_hamiltonian.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "core/derivative_check.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/registry.hpp"
#include "shooting/hamiltonian.hpp"
#include "shooting/shooting_function.hpp"
#include "support/indirect_hamiltonian_support.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {
namespace {

using testing::sci;

std::vector<FlowPoint> flow_points(const Hamiltonian& h, const Config& config, int wanted) {
  const Ocp& ocp = h.ocp();
  HamiltonianData d(ocp);
  const double umin = config_or(config, "umin", 0.2), umax = config_or(config, "umax", 0.8);
  std::vector<FlowPoint> points;
  for (bool zero_covariance_costate : {false, true}) {
    if (zero_covariance_costate && (!points.empty() || !ocp.has_moments())) break;
    std::mt19937 rng(5);
    for (int trial = 0; trial < 40 && static_cast<int>(points.size()) < wanted; ++trial) {
      testing::SamplePoint p =
          testing::sample_point(ocp, rng, testing::Gains::normalized, 0, umin, umax, 0.02);
      FlowPoint f;
      f.Y.resize(2 * ocp.nz());
      f.Y << p.z, sample_costate(ocp, p.z, rng);
      if (zero_covariance_costate) f.Y.tail(ocp.nz() - ocp.nx()).setZero();
      f.u = ocp.data().u_guess;
      try {
        h.maximise(f.Y.data(), f.Y.data() + ocp.nz(), f.u.data(), d);
      } catch (const ControlMaximisationError&) {
        continue;
      }
      if (testing::is_feedback(ocp) && !(f.u(0) > umin - 0.5 && f.u(0) < umax + 0.5)) continue;
      points.push_back(f);
    }
  }
  return points;
}

// The maximisation a problem declares; with path constraints but no barrier
// weight declared (Problem 8 without saturation: H is unbounded in the thrust
// command otherwise), the interior penalty at the config's `barrier`.
ControlMaximisation declared_or_barrier(const ProblemInstance& p) {
  ControlMaximisation m = p.ocp->data().control_maximisation;
  if (p.ocp->nc() > 0 && m.kind == ControlMaximisation::Kind::smooth && m.barrier == 0.0)
    m.barrier = config_or(p.config, "barrier", 1e-3);
  return m;
}

TEST_P(IndirectHamiltonian, FlowJacobianMatchesFiniteDifferences) {
  const auto problem = load_problem(GetParam(), {});
  const Hamiltonian h(problem.ocp, declared_or_barrier(problem));
  const std::vector<FlowPoint> points = flow_points(h, problem.config, 2);
  ASSERT_FALSE(points.empty()) << GetParam() << ": no sample point with a maximiser";
  for (const FlowPoint& p : points) {
    const DerivativeCheck check = check_flow_jacobian(h, p);
    RecordProperty("flow_jacobian_fd_error", sci(check.max_error));
    EXPECT_LE(check.max_error, 1e-6) << GetParam() << ": " << check.report();
  }
}

INSTANTIATE_TEST_SUITE_P(EveryProblem, IndirectHamiltonian, ::testing::ValuesIn(problem_names()),
                         [](const auto& info) { return info.param; });

// Smooth controls: where H~ has no maximum near the warm start (a positive
// switching function drives the saturated thrust command up its asymptote), or
// where H~_uu is not negative definite, the maximisation refuses and says so.
// Problem 7's mean command has a box bound (command_margin): where thrusting
// up always pays, u* holds the command there, Newton settles the other
// components, and du*/dY vanishes for the held one.
TEST(IndirectControlMaximisation, SmoothMaximisationHoldsAControlAtItsBoxBound) {
  const auto problem = load_problem("powered_descent_saturated", {});
  const auto ocp = problem.ocp;
  const Hamiltonian h(ocp);
  HamiltonianData d(*ocp);
  const double bound = ocp->data().u_upper(0);
  ASSERT_TRUE(std::isfinite(bound));
  FlowPoint p;
  p.Y = Eigen::VectorXd::Zero(2 * ocp->nz());
  p.Y.head(ocp->nz()) = ocp->initial_state();
  p.Y(ocp->nz() + 3) = 1e3;  // lambda_vz: thrusting up pays
  p.Y(ocp->nz() + 4) = 1.0;  // lambda_mu
  p.u = ocp->data().u_guess;
  h.maximise(p.Y.data(), p.Y.data() + ocp->nz(), p.u.data(), d);
  EXPECT_EQ(p.u(0), bound);
  Eigen::MatrixXd U;
  const DerivativeCheck check = check_flow_jacobian(h, p, &U);
  EXPECT_LE(check.max_error, 1e-6) << check.report();
  EXPECT_EQ(U.row(0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(U.bottomRows(ocp->nu() - 1).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace statlin::testing
