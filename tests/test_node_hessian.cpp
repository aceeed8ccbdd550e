// The node-Lagrangian Hessian used by the direct transcriptions, for every
// registered problem: the structured evaluation (second derivatives only in
// the rows of (m, u)) against the reference that differentiates everything
// twice, and both against central differences of the AD gradient.
#include <gtest/gtest.h>

#include <random>

#include "core/derivative_check.hpp"
#include "registry.hpp"

namespace statlin {
namespace {

class NodeHessian : public ::testing::TestWithParam<std::string> {};

// A point near the problem's initial state and control guess, with small
// nonzero feedback gains so that every term of F is exercised.
void sample_point(const Ocp& ocp, std::mt19937& rng, Eigen::VectorXd& z, Eigen::VectorXd& u) {
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  z = ocp.initial_state();
  for (int i = 0; i < ocp.nx(); ++i) z(i) += 0.05 * d(rng) * std::max(1.0, std::abs(z(i)));
  Eigen::MatrixXd P = ocp.covariance(z.data());
  if (ocp.has_moments()) {
    Eigen::MatrixXd B = Eigen::MatrixXd::Random(ocp.nx(), ocp.nx()) * 0.3;
    P += B * B.transpose();
    int k = ocp.nx();
    for (int i = 0; i < ocp.nx(); ++i)
      for (int j = i; j < ocp.nx(); ++j) z(k++) = P(i, j);
  }
  u = ocp.data().u_guess;
  for (int i = 0; i < ocp.nu(); ++i) u(i) += (i < 2 ? 0.05 : 2e-3) * d(rng);
}

TEST_P(NodeHessian, StructuredMatchesReferenceAndFiniteDifferences) {
  const auto problem = load_problem(GetParam(), {});
  const Ocp& ocp = *problem.ocp;
  const int nz = ocp.nz(), nu = ocp.nu(), nc = ocp.nc(), N = nz + nu;
  std::mt19937 rng(7);
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd z, u;
    sample_point(ocp, rng, z, u);
    const Eigen::VectorXd mu = Eigen::VectorXd::Random(nz);
    const Eigen::VectorXd rho = Eigen::VectorXd::Random(std::max(nc, 1));
    const double a = 0.7;
    Eigen::MatrixXd H(N, N), Href(N, N);
    ocp.node_hessian(z.data(), u.data(), a, mu.data(), rho.data(), H.data());
    ocp.node_hessian_reference(z.data(), u.data(), a, mu.data(), rho.data(), Href.data());
    const double scale = std::max(1.0, Href.cwiseAbs().maxCoeff());
    EXPECT_LE((H - Href).cwiseAbs().maxCoeff(), 1e-12 * scale) << GetParam();
    EXPECT_LE((H - H.transpose()).cwiseAbs().maxCoeff(), 1e-12 * scale);

    // Gradient of the node Lagrangian from the first-order AD pieces.
    auto gradient = [&](const Eigen::VectorXd& w) {
      Eigen::VectorXd dz(nz), lz(nz), lu(nu), c(std::max(nc, 1));
      Eigen::MatrixXd Fz(nz, nz), Fu(nz, nu), cz(std::max(nc, 1), nz), cu(std::max(nc, 1), nu);
      ocp.rhs_derivatives(w.data(), w.data() + nz, dz.data(), Fz.data(), Fu.data());
      ocp.running_cost_gradient(w.data(), w.data() + nz, lz.data(), lu.data());
      Eigen::VectorXd g(N);
      g.head(nz) = a * lz + Fz.transpose() * mu;
      g.tail(nu) = a * lu + Fu.transpose() * mu;
      if (nc > 0) {
        ocp.path_constraint_derivatives(w.data(), w.data() + nz, c.data(), cz.data(), cu.data());
        g.head(nz) += cz.topRows(nc).transpose() * rho.head(nc);
        g.tail(nu) += cu.topRows(nc).transpose() * rho.head(nc);
      }
      return g;
    };
    Eigen::VectorXd w(N);
    w << z, u;
    // The gains multiply positions of ~4e3 m: each column gets its best step.
    const DerivativeCheck check = check_jacobian_best_step(gradient, w, H);
    // Best central differences of a gradient whose entries reach 1e4 in magnitude
    // agree to ~1e-5 relative; a wrong second derivative is off by O(1).
    EXPECT_LE(check.max_error, 3e-5) << GetParam() << ": " << check.report();
  }
}

std::vector<std::string> problem_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(EveryProblem, NodeHessian, ::testing::ValuesIn(problem_names()),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace statlin
