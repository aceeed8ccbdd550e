// The error indicator of Proposition 3: phi from the true drift's Jacobian
// over the 3-sigma box, against closed forms.
//
// Here the in-process tests; the long tests are in tests/regression/test_error_indicator.cpp.
#include <gtest/gtest.h>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "support/error_indicator_support.hpp"

namespace statlin::testing {
namespace {

TEST(ErrorIndicator, LinearDriftGivesTheNormOfAIntegratedAgainstP) {
  // b = A x + B u: D_x b = A everywhere, so phi = |A|_2 (from the AD Jacobian
  // of the moment system, an independent computation) and the indicator is
  // |A|_2 int |P|_2 dt.
  const auto ocp = load_problem("linear_oscillator", {}).ocp;
  const DirectSolution sol = coarse_solution(ocp);
  const int nz = ocp->nz(), nx = ocp->nx(), N = static_cast<int>(sol.s.size());
  Eigen::VectorXd F(nz);
  Eigen::MatrixXd Fz(nz, nz), Fu(nz, ocp->nu());
  ocp->rhs_derivatives(sol.z.col(0).data(), sol.u.col(0).data(), F.data(), Fz.data(), Fu.data());
  const double normA =
      Eigen::JacobiSVD<Eigen::MatrixXd>(Fz.topLeftCorner(nx, nx)).singularValues()(0);
  double integral = 0.0;
  for (int k = 0; k + 1 < N; ++k) {
    auto normP = [&](int j) {
      return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(ocp->covariance(sol.z.col(j).data()))
          .eigenvalues()
          .cwiseAbs()
          .maxCoeff();
    };
    integral += 0.5 * (normP(k) + normP(k + 1)) * (sol.s[k + 1] - sol.s[k]) * sol.tf;
  }
  for (int k = 0; k < N; k += 5)
    EXPECT_NEAR(drift_jacobian_bound(*ocp, sol.z.col(k).data(), sol.u.col(k).data()), normA,
                1e-7 * normA);
  EXPECT_NEAR(error_indicator(*ocp, sol), normA * integral, 1e-7 * normA * integral);
}

}  // namespace
}  // namespace statlin::testing
