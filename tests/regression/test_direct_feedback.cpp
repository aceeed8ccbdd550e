// Direct collocation on the partial-feedback problems (paper Problems 7 and 8)
// at a coarse grid: the staged start (gains held at 0, then freed) converges,
// the target and the chance constraints hold at every node, the variances stay
// non-negative, and the exported (absolute) law reproduces the solver's.
//
// Here the long tests; the in-process tests are in tests/unit/test_direct_feedback.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "moments/packing.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// The km / t reading of the weights with the printed mass variance (Q_scale =
// 1e-3, gain_penalty = 1e9): it converges at N = 30 in ~130 iterations, which
// keeps the test short; with the printed weights the gains grow without bound.
const std::vector<std::string> kReading = {"Q_scale=1e-3", "gain_penalty=1e9",
                                           "P0=[100,100,1,1,1600]"};

TEST(DirectFeedback, ChanceConstrainedProblemConvergesWithEveryConstraintMet) {
  const ProblemInstance p = load_problem("powered_descent_chance", kReading);
  const Ocp& ocp = *p.ocp;
  DirectOptions o;
  o.nodes = 30;
  const DirectSolution sol = solve_collocation(p.ocp, o);
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  EXPECT_NE(sol.summary.termination.find("first stage"), std::string::npos);
  const int N = static_cast<int>(sol.s.size()), nx = ocp.nx();
  for (const auto& t : ocp.data().target)
    EXPECT_LE(std::abs(sol.z(t.index, N - 1) - t.value), 1e-6) << ocp.data().state_names[t.index];
  EXPECT_GE(sol.path_constraints.minCoeff(), -1e-8);
  // The covariance minors: P_ii >= 0, P_ii P_jj - P_ij^2 >= 0 at every node.
  for (int k = 0; k < N; ++k) {
    const Eigen::MatrixXd P = ocp.covariance(sol.z.col(k).data());
    for (int i = 0; i < nx; ++i) {
      EXPECT_GE(P(i, i), -1e-10);
      for (int j = i + 1; j < nx; ++j)
        EXPECT_GE(P(i, i) * P(j, j) - P(i, j) * P(i, j), -1e-8 * (1 + P(i, i) * P(j, j)));
    }
  }
  // The paper's chance constraints, recomputed in the absolute form from the
  // exported law: umax - (rho + Kn.mbar) >= k sqrt(Kn Pbar Kn^T), and the same at umin.
  const double umin = p.config.number("umin"), umax = p.config.number("umax");
  const double k = 2.3263478740408408;  // Psi^-1(0.99), from tables
  const Eigen::MatrixXd u_abs = ocp.export_controls(sol.z, sol.u);
  for (int n = 0; n < N; ++n) {
    const Eigen::VectorXd m = ocp.mean(sol.z.col(n).data());
    const Eigen::Matrix4d Pbar = ocp.covariance(sol.z.col(n).data()).topLeftCorner<4, 4>();
    const Eigen::Vector4d Kn = u_abs.col(n).segment<4>(2);
    const double s = u_abs(0, n) + Kn.dot(m.head<4>());
    const double v = Kn.dot(Pbar * Kn);
    EXPECT_GE(umax - s, -1e-8) << "node " << n;
    EXPECT_GE(s - umin, -1e-8) << "node " << n;
    // IPOPT's feasibility tolerance (1e-8) applies to the squared form; where the
    // margin is near 0 that is ~1e-4 in thrust-norm units.
    EXPECT_GE((umax - s) * (umax - s) - k * k * v, -1e-8) << "node " << n;
    EXPECT_GE((s - umin) * (s - umin) - k * k * v, -1e-8) << "node " << n;
    EXPECT_GE(umax - s - k * std::sqrt(std::max(0.0, v)), -2e-4) << "node " << n;
    EXPECT_GE(s - umin - k * std::sqrt(std::max(0.0, v)), -2e-4) << "node " << n;
  }
  // The feedback is used: some gain is not zero.
  EXPECT_GT(sol.u.bottomRows(8).cwiseAbs().maxCoeff(), 1e-6);
  // The exported law, integrated by the absolute-form model, gives the same
  // moments as the solver's law in the deviation form (to the interpolation of
  // rho and theta between nodes, which differs between the two forms).
  const ProblemInstance absolute = in_exported_form(p);
  DirectSolution exported = sol;
  exported.u = u_abs;
  const SolutionChecks own = check_solution(p.ocp, sol);
  const SolutionChecks abs = check_solution(absolute.ocp, exported);
  ASSERT_TRUE(own.reintegration_error.empty()) << own.reintegration_error;
  ASSERT_TRUE(abs.reintegration_error.empty()) << abs.reintegration_error;
  const double scale = std::max(1.0, own.reintegrated.z.cwiseAbs().maxCoeff());
  EXPECT_LE((own.reintegrated.z.col(N - 1).head(nx) - abs.reintegrated.z.col(N - 1).head(nx))
                .cwiseAbs()
                .maxCoeff(),
            0.05 * scale);
}

}  // namespace
}  // namespace statlin::testing
