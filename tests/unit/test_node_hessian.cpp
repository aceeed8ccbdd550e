// The node-Lagrangian Hessian used by the direct transcriptions, for every
// registered problem and its relaxation (ocp/relaxed_ocp.hpp): the structured
// evaluation (second derivatives only in the rows of (m, u)) against the
// reference that differentiates everything twice, and both against central
// differences of the AD gradient; for the relaxations also the gradient
// pieces against differences of F, l and c.
#include <gtest/gtest.h>

#include <random>

#include "core/derivative_check.hpp"
#include "ocp/relaxed_ocp.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// "name" or "name/relaxed".
class NodeHessian : public ::testing::TestWithParam<std::string> {};

bool is_relaxed(const std::string& param) {
  return param.find("/relaxed") != std::string::npos;
}

std::shared_ptr<const Ocp> ocp_of(const std::string& param) {
  const auto problem = load_problem(param.substr(0, param.find('/')), {});
  if (!is_relaxed(param)) return problem.ocp;
  return std::make_shared<const RelaxedOcp>(problem.ocp);
}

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
  const auto* relaxed = dynamic_cast<const RelaxedOcp*>(&ocp);
  const int n = relaxed ? relaxed->original().nu() : ocp.nu();
  u = ocp.data().u_guess;
  for (int i = 0; i < ocp.nu(); ++i) {
    const int j = i % std::max(n, 1);  // the same scale for u_a and u_b
    u(i) += (j < 2 ? 0.05 : 2e-3) * d(rng);
  }
  if (relaxed) u(relaxed->alpha_index()) = 0.5 + 0.3 * d(rng);
}

TEST_P(NodeHessian, StructuredMatchesReferenceAndFiniteDifferences) {
  const auto owner = ocp_of(GetParam());
  const Ocp& ocp = *owner;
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
    Eigen::MatrixXd Huu(nu, nu);
    ocp.control_hessian(z.data(), u.data(), a, mu.data(), rho.data(), Huu.data());
    EXPECT_LE((Huu - Href.bottomRightCorner(nu, nu)).cwiseAbs().maxCoeff(), 1e-12 * scale)
        << GetParam() << ": control_hessian against the reference's u-u block";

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

// The relaxed F, l and c are assembled by hand from the original's pieces:
// their Jacobians against central differences.
class RelaxedDerivatives : public ::testing::TestWithParam<std::string> {};

TEST_P(RelaxedDerivatives, MatchFiniteDifferences) {
  const auto owner = ocp_of(GetParam());
  const Ocp& ocp = *owner;
  const int nz = ocp.nz(), nu = ocp.nu(), nc = ocp.nc(), N = nz + nu;
  std::mt19937 rng(11);
  Eigen::VectorXd z, u;
  sample_point(ocp, rng, z, u);
  Eigen::VectorXd w(N);
  w << z, u;
  Eigen::VectorXd F(nz), lz(nz), lu(nu), c(std::max(nc, 1));
  Eigen::MatrixXd Fz(nz, nz), Fu(nz, nu), cz(std::max(nc, 1), nz), cu(std::max(nc, 1), nu);
  ocp.rhs_derivatives(z.data(), u.data(), F.data(), Fz.data(), Fu.data());
  Eigen::VectorXd F_plain(nz);
  ocp.rhs(z.data(), u.data(), F_plain.data());
  EXPECT_LE((F - F_plain).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, F.cwiseAbs().maxCoeff()));
  Eigen::MatrixXd J(nz, N);
  J << Fz, Fu;
  auto rhs = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd out(nz);
    ocp.rhs(x.data(), x.data() + nz, out.data());
    return out;
  };
  DerivativeCheck check = check_jacobian_best_step(rhs, w, J);
  EXPECT_LE(check.max_error, 1e-6) << "F: " << check.report();

  // The cost split adds up to the running cost.
  const Ocp::RunningTerms terms = ocp.running_terms(z.data(), u.data());
  const double l = ocp.running_cost(z.data(), u.data());
  EXPECT_NEAR(terms.L + terms.trQP + terms.R, l, 1e-12 * std::max(1.0, std::abs(l)));

  ocp.running_cost_gradient(z.data(), u.data(), lz.data(), lu.data());
  Eigen::MatrixXd g(1, N);
  g << lz.transpose(), lu.transpose();
  auto cost = [&](const Eigen::VectorXd& x) {
    return Eigen::VectorXd::Constant(1, ocp.running_cost(x.data(), x.data() + nz));
  };
  check = check_jacobian_best_step(cost, w, g);
  EXPECT_LE(check.max_error, 1e-6) << "l: " << check.report();

  if (nc > 0) {
    ocp.path_constraint_derivatives(z.data(), u.data(), c.data(), cz.data(), cu.data());
    Eigen::MatrixXd Jc(nc, N);
    Jc << cz, cu;
    auto constraints = [&](const Eigen::VectorXd& x) {
      Eigen::VectorXd out(nc);
      ocp.path_constraints(x.data(), x.data() + nz, out.data());
      return out;
    };
    check = check_jacobian_best_step(constraints, w, Jc);
    EXPECT_LE(check.max_error, 1e-6) << "c: " << check.report();
  }
}

std::vector<std::string> problem_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) {
    names.push_back(e.name);
    names.push_back(e.name + "/relaxed");
  }
  return names;
}

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = info.param;
  std::replace(name.begin(), name.end(), '/', '_');
  return name;
}

std::vector<std::string> relaxed_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name + "/relaxed");
  return names;
}

INSTANTIATE_TEST_SUITE_P(EveryProblem, NodeHessian, ::testing::ValuesIn(problem_names()),
                         test_name);
INSTANTIATE_TEST_SUITE_P(EveryProblem, RelaxedDerivatives, ::testing::ValuesIn(relaxed_names()),
                         test_name);

}  // namespace
}  // namespace statlin::testing
