#pragma once
// Helpers shared by tests/unit/test_indirect_hamiltonian.cpp and
// tests/regression/test_indirect_hamiltonian.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "core/derivative_check.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/registry.hpp"
#include "shooting/hamiltonian.hpp"
#include "shooting/shooting_function.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {

inline std::vector<std::string> problem_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  return names;
}

inline double config_or(const Config& c, const std::string& key, double fallback) {
  return c.has(key) ? c.number(key) : fallback;
}

// A costate with the magnitudes of a real one: lambda = -dPhi/dz (the
// transversality value) plus random multipliers on the mean, sized so that
// lambda_i z_i is O(1) in the scaled variables.
inline Eigen::VectorXd sample_costate(const Ocp& ocp, const Eigen::VectorXd& z, std::mt19937& rng) {
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  Eigen::VectorXd phi(ocp.nz());
  ocp.terminal_cost_gradient(z.data(), phi.data());
  Eigen::VectorXd lambda = -phi;
  const Eigen::VectorXd s = testing::state_scale(ocp, z);
  for (int i = 0; i < ocp.nz(); ++i) lambda(i) += d(rng) * (i < ocp.nx() ? 10.0 : 1.0 / s(i));
  return lambda;
}

class IndirectHamiltonian : public ::testing::TestWithParam<std::string> {};

// Points (z, lambda) where u* exists and is a strict maximum: the problem's
// initial state perturbed, and sampled costates; the smooth maximisation may
// refuse some of them (no maximiser near the warm start), which is its job.
// For the partial feedback, a thrust command far beyond the saturation is the
// asymptote of a maximisation without maximum (H flat in it), not a sample.
// Where no full costate gives a maximum (Problem 8: the covariance costates
// make H_uu indefinite at the sampled ones), the covariance costates are
// zeroed: H is then concave in nu near the barrier's maximum.
struct FlowPoint {
  Eigen::VectorXd Y, u;
};

// The flow's Jacobian and du*/dY at p against central differences of
// Y -> (Y'(Y), u*(Y)), u* warm-started at u*(Y0); and the structure of a
// Hamiltonian flow: J = Omega Hess(H*) with H*(Y) = H~(Y, u*(Y)), so the
// (z, lambda) and (lambda, z) blocks are symmetric and J_ll = -J_zz^T.
inline DerivativeCheck check_flow_jacobian(const Hamiltonian& h, const FlowPoint& p,
                                           Eigen::MatrixXd* U_out = nullptr) {
  const Ocp& ocp = h.ocp();
  const int nz = ocp.nz(), nu = ocp.nu(), ny = 2 * nz;
  HamiltonianData d(ocp);
  Eigen::VectorXd dY(ny);
  Eigen::MatrixXd J(ny, ny), U(nu, ny);
  h.flow_jacobian(p.Y.data(), p.u.data(), dY.data(), J.data(), U.data(), d);
  if (U_out != nullptr) *U_out = U;
  const double js = 1 + J.cwiseAbs().maxCoeff();
  const Eigen::MatrixXd Jzl = J.topRightCorner(nz, nz), Jlz = J.bottomLeftCorner(nz, nz);
  EXPECT_LE((Jzl - Jzl.transpose()).cwiseAbs().maxCoeff(), 1e-9 * js);
  EXPECT_LE((Jlz - Jlz.transpose()).cwiseAbs().maxCoeff(), 1e-9 * js);
  EXPECT_LE(
      (J.bottomRightCorner(nz, nz) + J.topLeftCorner(nz, nz).transpose()).cwiseAbs().maxCoeff(),
      1e-9 * js);
  auto flow_and_control = [&](const Eigen::VectorXd& Y) {
    Eigen::VectorXd u = p.u;
    h.maximise(Y.data(), Y.data() + nz, u.data(), d);
    Eigen::VectorXd out(ny + nu);
    h.flow(Y.data(), u.data(), out.data(), d);
    out.tail(nu) = u;
    return out;
  };
  Eigen::MatrixXd JU(ny + nu, ny);
  JU << J, U;
  Eigen::VectorXd col_scale(ny), row_scale(ny + nu);
  const Eigen::VectorXd zs = testing::state_scale(ocp, p.Y.head(nz));
  col_scale << zs, p.Y.tail(nz).cwiseAbs().cwiseMax(zs.cwiseInverse());
  const Eigen::VectorXd f0 = flow_and_control(p.Y);
  row_scale = f0.cwiseAbs().cwiseMax(1e-8 * f0.cwiseAbs().maxCoeff());
  row_scale.tail(nu) = p.u.cwiseAbs().cwiseMax(testing::control_scale(ocp, p.Y.head(ocp.nx())));
  // Rows mix terms of very different size, so each column keeps the closer of
  // two steps (as check_jacobian_best_step does); a wrong column fails at both.
  const Eigen::MatrixXd Js = row_scale.cwiseInverse().asDiagonal() * JU * col_scale.asDiagonal();
  const Eigen::VectorXd xi = p.Y.cwiseQuotient(col_scale);
  auto g = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd {
    return flow_and_control(v.cwiseProduct(col_scale)).cwiseQuotient(row_scale);
  };
  auto richardson = [&](double h) {  // (4 D(h/2) - D(h)) / 3: O(h^4)
    return Eigen::MatrixXd(
        (4.0 * central_difference(g, xi, 0.5 * h) - central_difference(g, xi, h)) / 3.0);
  };
  const Eigen::MatrixXd a = richardson(1e-3), b = richardson(1e-4);
  Eigen::MatrixXd best(a.rows(), a.cols());
  for (int j = 0; j < a.cols(); ++j)
    best.col(j) = compare_jacobians(Js.col(j), a.col(j)).max_error <=
                          compare_jacobians(Js.col(j), b.col(j)).max_error
                      ? a.col(j)
                      : b.col(j);
  return compare_jacobians(Js, best);
}

}  // namespace statlin::testing
