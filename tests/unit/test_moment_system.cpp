// The statistical-linearization OCP (src/moments/moment_system.hpp behind the
// run-time Ocp of src/ocp/ocp_model.hpp), for EVERY registered problem: the
// suite is instantiated over problem_registry(), so a newly registered problem
// gets all of it. Problem-specific closed forms follow at the end.
//
// Tolerances. Derivatives are compared in scaled variables (numerics_support.hpp:
// z_i / scale_i with scale max(1, |m_i|) for the mean and sqrt(P_ii P_jj) for
// P_ij, feedback gains measured by K_i m_i), so that every Jacobian entry is a
// rate in 1/s of O(1) quantities, and the metric of compare_jacobians
// (|a - n| / max(1, |a|, |n|)) is relative for large entries and absolute at the
// scale of the largest ones for small ones. In those variables the functions
// are smooth on the scale 1 (the stiffest piece is the smooth saturation, whose
// third derivative ~ 1/eps^2 = 2500 in the thrust command, which a unit of a
// scaled gain or of rho moves by O(1)), so a central step of 1e-6 has
// truncation error <~ 1e-12 * 2500 / 6 ~ 4e-10 and rounding error ~ 1e-16 *
// |F| / 1e-6 ~ 1e-9 (|F| scaled <~ 10): 1e-6 is an honest tolerance with two to
// three orders of margin (measured in this build: <= 1.1e-8 for Fz/Fu over all
// problems and points, <= 1.7e-9 for the path-constraint Jacobians), and any
// wrong term (a missing factor 2, a transposed A, a wrong triangle index) shows
// up at O(1e-2..1).
#include <gtest/gtest.h>

#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <limits>
#include <random>

#include "core/derivative_check.hpp"
#include "core/errors.hpp"
#include "integrators/control_law.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "moments/packing.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/linear_oscillator.hpp"
#include "problems/registry.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {
namespace {

using testing::Gains;
using testing::SamplePoint;

constexpr double kStep = 1e-6;
constexpr double kTol = 1e-6;

std::vector<std::string> registered_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  return names;
}

double config_number_or(const Config& c, const std::string& key, double fallback) {
  return c.has(key) ? c.number(key) : fallback;
}

class MomentSystemSuite : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    instance_ = std::make_unique<ProblemInstance>(load_problem(GetParam(), {}));
    umin_ = config_number_or(instance_->config, "umin", 0.0);
    umax_ = config_number_or(instance_->config, "umax", 1.0);
    eps_ = config_number_or(instance_->config, "eps", 0.02);
  }
  const Ocp& ocp() const { return *instance_->ocp; }
  std::shared_ptr<const Ocp> ocp_ptr() const { return instance_->ocp; }

  // Six seeded points: three with the raw gains of the brief (|K| in [1e-3, 1e-2]),
  // three with normalised gains and rho in the middle / near umin / near umax,
  // where the smooth saturation actually bends. (Non-feedback problems: six
  // generic perturbations.)
  std::vector<SamplePoint> points(unsigned seed) const {
    std::mt19937 rng(seed);
    std::vector<SamplePoint> pts;
    for (int k = 0; k < 6; ++k)
      pts.push_back(testing::sample_point(ocp(), rng, k < 3 ? Gains::raw : Gains::normalized,
                                          k < 3 ? 0 : k - 4, umin_, umax_, eps_));
    return pts;
  }

  std::unique_ptr<ProblemInstance> instance_;
  double umin_ = 0, umax_ = 1, eps_ = 0.02;
};

// Suites over the problems a property applies to (instead of skipping the others):
// the moment-specific checks over every stochastic problem, the constraint checks
// over every problem with path constraints.
class StochasticProblemSuite : public MomentSystemSuite {};
class ConstrainedProblemSuite : public MomentSystemSuite {};

std::vector<std::string> names_where(bool (*keep)(const Ocp&)) {
  std::vector<std::string> names;
  for (const auto& n : registered_names())
    if (keep(*load_problem(n, {}).ocp)) names.push_back(n);
  return names;
}

// ---- F and its Jacobians ----------------------------------------------------------

TEST_P(MomentSystemSuite, RhsDerivativesMatchCentralDifferences) {
  const Ocp& o = ocp();
  const int nz = o.nz(), nu = o.nu();
  int index = 0;
  for (const SamplePoint& p : points(1001)) {
    SCOPED_TRACE("point " + std::to_string(index++));
    Eigen::VectorXd dz(nz), dz_plain(nz);
    Eigen::MatrixXd Fz(nz, nz), Fu(nz, nu);
    o.rhs_derivatives(p.z.data(), p.u.data(), dz.data(), Fz.data(), Fu.data());
    o.rhs(p.z.data(), p.u.data(), dz_plain.data());
    ASSERT_TRUE(dz_plain.allFinite());
    // The value part of the AD evaluation is the same floating-point computation.
    for (int i = 0; i < nz; ++i) EXPECT_EQ(dz(i), dz_plain(i)) << "component " << i;

    // Jacobian in (z, u) jointly.
    Eigen::VectorXd x(nz + nu);
    x << p.z, p.u;
    Eigen::MatrixXd J(nz, nz + nu);
    J << Fz, Fu;
    const auto f = [&](const Eigen::VectorXd& v) {
      Eigen::VectorXd out(nz);
      o.rhs(v.data(), v.data() + nz, out.data());
      return out;
    };
    const Eigen::VectorXd zs = testing::state_scale(o, p.z);
    Eigen::VectorXd cols(nz + nu);
    cols << zs, testing::control_scale(o, p.z);
    const DerivativeCheck c = testing::scaled_check(f, x, J, cols, zs, kStep);
    EXPECT_LE(c.max_error, kTol) << c.report() << " (columns 0.." << nz - 1 << " are z, then u)";
  }
}

// The structured Jacobian (only D_(m,u) by AD, the P columns from A) against
// the full-Jet reference: the same derivatives, so equal to rounding, a check
// far tighter than central differences.
TEST_P(MomentSystemSuite, RhsDerivativesEqualTheFullJetReference) {
  const Ocp& o = ocp();
  const int nz = o.nz(), nu = o.nu();
  int index = 0;
  for (const SamplePoint& p : points(1002)) {
    SCOPED_TRACE("point " + std::to_string(index++));
    Eigen::VectorXd dz(nz), dz_ref(nz);
    Eigen::MatrixXd Fz(nz, nz), Fu(nz, nu), Fz_ref(nz, nz), Fu_ref(nz, nu);
    o.rhs_derivatives(p.z.data(), p.u.data(), dz.data(), Fz.data(), Fu.data());
    o.rhs_derivatives_reference(p.z.data(), p.u.data(), dz_ref.data(), Fz_ref.data(),
                                Fu_ref.data());
    EXPECT_LE((dz - dz_ref).cwiseAbs().maxCoeff(), 1e-13 * std::max(1.0, dz_ref.norm()));
    // Entry by entry, relative to the size of its row (rows of P' are much larger than m').
    for (int i = 0; i < nz; ++i) {
      const double scale = std::max({1.0, Fz_ref.row(i).norm(), Fu_ref.row(i).norm()});
      EXPECT_LE((Fz.row(i) - Fz_ref.row(i)).cwiseAbs().maxCoeff(), 1e-12 * scale) << "Fz row " << i;
      EXPECT_LE((Fu.row(i) - Fu_ref.row(i)).cwiseAbs().maxCoeff(), 1e-12 * scale) << "Fu row " << i;
    }
  }
}

// ---- costs --------------------------------------------------------------------

// Gradients of l = L(m, u) + tr(Q P) + R(u) and Phi = psi(m) + tr(Qf P).
// z part: central differences of the whole cost in the scaled variables. The
// built-in costs are at most quadratic, for which the central difference is
// exact up to rounding ~ 1e-16 |l| / h; with h = 1e-3 (scaled) and |l| <~ 1e7
// (tr(Q P) of the descent) that is <~ 1e-6 absolute on entries up to ~1e4, i.e.
// ~1e-10 in the mixed metric (a generic smooth cost would add h^2/6 |l'''|, ~2e-7 |l'''|).
// u part: tr(Q P) ~ 1e6 would bury the gain-penalty gradient (~1e-5) in that
// rounding noise, so lu is checked against central differences of L + R alone
// (from running_terms; tr(Q P) does not depend on u), relative to the largest
// entry of lu, to 1e-8.
TEST_P(MomentSystemSuite, CostGradientsMatchCentralDifferences) {
  const Ocp& o = ocp();
  const int nz = o.nz(), nu = o.nu();
  for (const SamplePoint& p : points(2002)) {
    Eigen::VectorXd lz(nz), lu(nu), phiz(nz);
    o.running_cost_gradient(p.z.data(), p.u.data(), lz.data(), lu.data());
    o.terminal_cost_gradient(p.z.data(), phiz.data());
    const Eigen::VectorXd zs = testing::state_scale(o, p.z);
    const Eigen::VectorXd one = Eigen::VectorXd::Ones(1);

    const auto l_of_z = [&](const Eigen::VectorXd& v) {
      return Eigen::VectorXd::Constant(1, o.running_cost(v.data(), p.u.data()));
    };
    const DerivativeCheck cz = testing::scaled_check(l_of_z, p.z, lz.transpose(), zs, one, 1e-3);
    EXPECT_LE(cz.max_error, kTol) << "running cost, z: " << cz.report();

    const auto l_of_u = [&](const Eigen::VectorXd& v) {
      const Ocp::RunningTerms t = o.running_terms(p.z.data(), v.data());
      return Eigen::VectorXd::Constant(1, t.L + t.R);
    };
    const Eigen::MatrixXd fd_u = central_difference(l_of_u, p.u, 1e-5);
    const double gscale =
        std::max(1e-300, std::max(lu.cwiseAbs().maxCoeff(), fd_u.cwiseAbs().maxCoeff()));
    const DerivativeCheck cu = compare_jacobians(lu.transpose() / gscale, fd_u / gscale);
    EXPECT_LE(cu.max_error, 1e-8) << "running cost, u (relative to |lu|_inf = " << gscale
                                  << "): " << cu.report();
    // The whole cost over u agrees too, at the coarser level its rounding allows.
    const auto l_all_u = [&](const Eigen::VectorXd& v) {
      return Eigen::VectorXd::Constant(1, o.running_cost(p.z.data(), v.data()));
    };
    EXPECT_LE(check_jacobian(l_all_u, p.u, lu.transpose(), 1e-3).max_error, kTol);

    const auto phi = [&](const Eigen::VectorXd& v) {
      return Eigen::VectorXd::Constant(1, o.terminal_cost(v.data()));
    };
    const DerivativeCheck ct = testing::scaled_check(phi, p.z, phiz.transpose(), zs, one, 1e-3);
    EXPECT_LE(ct.max_error, kTol) << "terminal cost: " << ct.report();
    // And unscaled, in the plain step rule of derivative_check.hpp.
    EXPECT_LE(check_jacobian(phi, p.z, phiz.transpose(), 1e-4).max_error, kTol);
  }
}

// tr(W P) of the packed P against the full matrix product, for a random dense P
// (this is where the factor 2 of the off-diagonal packed entries lives), and the
// cost split of running_terms / terminal_terms.
TEST_P(MomentSystemSuite, TraceTermsMatchTheFullCovariance) {
  const Ocp& o = ocp();
  for (const SamplePoint& p : points(3003)) {
    const Eigen::MatrixXd P = o.covariance(p.z.data());
    Eigen::VectorXd z0 = p.z;
    z0.tail(o.nz() - o.nx()).setZero();
    const double trQfP = o.has_moments() ? (o.data().Qf * P).trace() : 0.0;
    const double trQP = o.has_moments() ? (o.data().Q * P).trace() : 0.0;
    const double scale_f = std::max(1.0, (o.data().Qf.cwiseAbs() * P.cwiseAbs()).trace());
    const double scale_r = std::max(1.0, (o.data().Q.cwiseAbs() * P.cwiseAbs()).trace());

    EXPECT_NEAR(o.terminal_cost(p.z.data()) - o.terminal_cost(z0.data()), trQfP, 1e-13 * scale_f);
    EXPECT_NEAR(o.running_cost(p.z.data(), p.u.data()) - o.running_cost(z0.data(), p.u.data()),
                trQP, 1e-13 * scale_r);
    const Ocp::TerminalTerms tt = o.terminal_terms(p.z.data());
    EXPECT_NEAR(tt.trQfP, trQfP, 1e-13 * scale_f);
    EXPECT_NEAR(tt.psi + tt.trQfP, o.terminal_cost(p.z.data()), 1e-13 * scale_f);
    const Ocp::RunningTerms rt = o.running_terms(p.z.data(), p.u.data());
    EXPECT_NEAR(rt.trQP, trQP, 1e-13 * scale_r);
    EXPECT_NEAR(rt.L + rt.trQP + rt.R, o.running_cost(p.z.data(), p.u.data()), 1e-13 * scale_r);
  }
}

// ---- path constraints ----------------------------------------------------------

TEST_P(ConstrainedProblemSuite, PathConstraintsAreFiniteAndTheirJacobiansMatch) {
  const Ocp& o = ocp();
  const int nc = o.nc(), nz = o.nz(), nu = o.nu();
  EXPECT_EQ(static_cast<int>(o.data().path_constraint_names.size()), nc);
  for (const SamplePoint& p : points(4004)) {
    // Two sentinels after the nc entries: nothing may be written past them.
    std::vector<double> c(nc + 2, 12345.0);
    o.path_constraints(p.z.data(), p.u.data(), c.data());
    for (int i = 0; i < nc; ++i) EXPECT_TRUE(std::isfinite(c[i])) << i;
    EXPECT_EQ(c[nc], 12345.0);
    EXPECT_EQ(c[nc + 1], 12345.0);

    Eigen::VectorXd cd(nc);
    Eigen::MatrixXd cz(nc, nz), cu(nc, nu);
    o.path_constraint_derivatives(p.z.data(), p.u.data(), cd.data(), cz.data(), cu.data());
    for (int i = 0; i < nc; ++i) EXPECT_EQ(cd(i), c[i]);
    Eigen::VectorXd x(nz + nu);
    x << p.z, p.u;
    Eigen::MatrixXd J(nc, nz + nu);
    J << cz, cu;
    const auto f = [&](const Eigen::VectorXd& v) {
      Eigen::VectorXd out(nc);
      o.path_constraints(v.data(), v.data() + nz, out.data());
      return out;
    };
    Eigen::VectorXd cols(nz + nu);
    cols << testing::state_scale(o, p.z), testing::control_scale(o, p.z);
    const DerivativeCheck chk =
        testing::scaled_check(f, x, J, cols, Eigen::VectorXd::Ones(nc), kStep);
    EXPECT_LE(chk.max_error, kTol) << chk.report();
  }
}

// ---- the covariance equation ----------------------------------------------------

// P' = A P + P A^T + G G^T computed here with full matrices: A by central
// differences of the model's f (the first nx entries of rhs; they do not depend
// on P), G from ocp.dispersion(). Compared in the correlation scaling
// S^-1 P' S^-1, S = diag(sqrt(P_ii)), entry by entry against the size of the
// terms, which also checks the packing and the order of the triangle.
// Tolerance 1e-7 of that size: the only error is the central difference for A
// (step 1e-6 in m_i / max(1, |m_i|)), measured <= 7e-10.
TEST_P(StochasticProblemSuite, CovarianceRhsIsTheLyapunovOperator) {
  const Ocp& o = ocp();
  const int nx = o.nx(), nz = o.nz(), nw = o.nw_max();
  // A = D_x f at a fixed law: the FD Jacobian of the mean's rhs in the exported
  // (absolute) form, where the law does not move with m. (In the deviation form
  // of the feedback problems the law is taken about m itself.)
  const ProblemInstance exported = in_exported_form(load_problem(GetParam(), {}));
  for (const SamplePoint& p : points(5005)) {
    Eigen::VectorXd u_exported(o.nu());
    o.export_control(p.z.data(), p.u.data(), u_exported.data());
    const auto f = [&](const Eigen::VectorXd& m) {
      Eigen::VectorXd z = p.z, out(nz);
      z.head(nx) = m;
      exported.ocp->rhs(z.data(), u_exported.data(), out.data());
      return Eigen::VectorXd(out.head(nx));
    };
    const Eigen::VectorXd m = p.z.head(nx);
    const Eigen::VectorXd ms = m.cwiseAbs().cwiseMax(1.0);
    // A in scaled variables, then back.
    const auto fs = [&](const Eigen::VectorXd& xi) { return f(xi.cwiseProduct(ms)); };
    const Eigen::MatrixXd A =
        central_difference(fs, m.cwiseQuotient(ms), kStep) * ms.cwiseInverse().asDiagonal();
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> G(nx, nw);
    o.dispersion(m.data(), p.u.data(), G.data());
    const Eigen::MatrixXd P = o.covariance(p.z.data());
    const Eigen::MatrixXd GGt = G * G.transpose();
    const Eigen::MatrixXd expected = A * P + P * A.transpose() + GGt;

    Eigen::VectorXd dz(nz);
    o.rhs(p.z.data(), p.u.data(), dz.data());
    Eigen::MatrixXd got(nx, nx);
    unpack_symmetric(dz.data() + nx, nx, got.data());

    const Eigen::VectorXd si = P.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::MatrixXd E = si.asDiagonal() * (got - expected) * si.asDiagonal();
    const Eigen::MatrixXd As = si.asDiagonal() * A * si.cwiseInverse().asDiagonal();
    const Eigen::MatrixXd Ps = si.asDiagonal() * P * si.asDiagonal();
    const Eigen::MatrixXd Gs = si.asDiagonal() * GGt * si.asDiagonal();
    const double size = 2 * (As.cwiseAbs() * Ps.cwiseAbs()).maxCoeff() + Gs.cwiseAbs().maxCoeff();
    EXPECT_LE(E.cwiseAbs().maxCoeff(), 1e-7 * size) << "scaled error\n"
                                                    << E << "\nscaled P'\n"
                                                    << si.asDiagonal() * expected * si.asDiagonal();
  }
}

// At P = 0 the covariance equation is the dispersion alone: P' = G G^T exactly
// (for the column dispersion G G^T is a dense rank-one matrix, so the whole
// packed triangle is checked, and the diffusion term is not swamped by A P).
TEST_P(StochasticProblemSuite, CovarianceRhsAtZeroCovarianceIsTheDiffusion) {
  const Ocp& o = ocp();
  const int nx = o.nx(), nz = o.nz(), nw = o.nw_max();
  for (const SamplePoint& p : points(6006)) {
    Eigen::VectorXd z = p.z;
    z.tail(nz - nx).setZero();
    Eigen::VectorXd dz(nz);
    o.rhs(z.data(), p.u.data(), dz.data());
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> G(nx, nw);
    o.dispersion(z.data(), p.u.data(), G.data());
    const Eigen::MatrixXd GGt = G * G.transpose();
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j)
        EXPECT_NEAR(dz(nx + packed_index(i, j, nx)), GGt(i, j),
                    1e-14 * std::max(1e-300, GGt.cwiseAbs().maxCoeff()))
            << "P_" << i << "_" << j;
    // The number of active Brownian columns is what data().nw says.
    for (int w = o.nw(); w < nw; ++w) EXPECT_EQ(G.col(w).cwiseAbs().maxCoeff(), 0.0) << w;
  }
}

// P stays symmetric positive semi-definite along CVODES trajectories under
// several seeded piecewise-constant admissible controls over the problem's tf.
TEST_P(StochasticProblemSuite, CovarianceStaysPositiveSemidefiniteAlongTrajectories) {
  const Ocp& o = ocp();
  const int nx = o.nx();
  const double tf = o.data().tf.value;
  std::mt19937 rng(7007);
  for (int run = 0; run < 3; ++run) {
    ControlLaw law;
    law.interpolation = Interpolation::piecewise_constant;
    law.knots = {0.0, 0.15, 0.4, 0.55, 0.8, 1.0};
    law.values.resize(o.nu(), 5);
    for (int k = 0; k < 5; ++k)
      // Normalised gains: along the trajectory K.m stays a few 1e-2, so the
      // command rho + K.m remains admissible (raw gains would drive the
      // unsaturated chance model to thrusts of tens of T).
      law.values.col(k) =
          testing::sample_point(o, rng, Gains::normalized, (k % 3) - 1, umin_, umax_, eps_).u;
    const Eigen::VectorXd z0 = o.initial_state();
    IntegratorOptions opt;
    opt.rtol = 1e-10;
    opt.atol_vector = 1e-10 * testing::state_scale(o, z0);
    CvodesIntegrator integ(ocp_ptr(), opt);
    const Trajectory tr = integ.integrate(z0, tf, law, uniform_grid(41));
    for (int i = 0; i < tr.z.cols(); ++i) {
      const Eigen::MatrixXd P = o.covariance(tr.z.col(i).data());
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(P);
      const double norm = P.norm();
      EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-10 * norm)
          << "run " << run << ", t = " << tr.s[i] * tf << "\nP =\n"
          << P;
      EXPECT_TRUE(tr.z.col(i).allFinite());
      for (int k = 0; k < nx; ++k) EXPECT_GT(P(k, k), 0.0);  // P0 > 0 stays > 0
    }
  }
}

// ---- layout ---------------------------------------------------------------------

TEST_P(MomentSystemSuite, StateLayoutAndInitialState) {
  const Ocp& o = ocp();
  const int nx = o.nx();
  EXPECT_EQ(o.nz(), o.has_moments() ? nx + nx * (nx + 1) / 2 : nx);
  EXPECT_EQ(static_cast<int>(o.data().state_names.size()), nx);
  EXPECT_EQ(static_cast<int>(o.data().control_names.size()), o.nu());
  EXPECT_EQ(o.data().m0.size(), nx);
  EXPECT_LE(o.nw(), o.nw_max());
  const Eigen::VectorXd z0 = o.initial_state();
  ASSERT_EQ(z0.size(), o.nz());
  EXPECT_EQ(o.mean(z0.data()), o.data().m0);
  if (o.has_moments()) {
    EXPECT_EQ(o.covariance(z0.data()), o.data().P0);
  }
  const auto cols = o.state_column_names();
  ASSERT_EQ(static_cast<int>(cols.size()), o.nz());
  const auto& names = o.data().state_names;
  for (int i = 0; i < nx; ++i) EXPECT_EQ(cols[i], "m_" + names[i]);
  if (o.has_moments()) {
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j)
        EXPECT_EQ(cols[nx + packed_index(i, j, nx)], "P_" + names[i] + "_" + names[j]);
  }
}

INSTANTIATE_TEST_SUITE_P(AllProblems, MomentSystemSuite, ::testing::ValuesIn(registered_names()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });
INSTANTIATE_TEST_SUITE_P(
    StochasticProblems, StochasticProblemSuite,
    ::testing::ValuesIn(names_where([](const Ocp& o) { return o.has_moments(); })),
    [](const ::testing::TestParamInfo<std::string>& info) { return info.param; });
INSTANTIATE_TEST_SUITE_P(ConstrainedProblems, ConstrainedProblemSuite,
                         ::testing::ValuesIn(names_where([](const Ocp& o) { return o.nc() > 0; })),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

// ---- problem-specific checks -----------------------------------------------------

TEST(Packing, RoundTripAndRowByRowOrder) {
  const int n = 5;
  // packed_index enumerates the upper triangle row by row: 0, 1, ..., n(n+1)/2 - 1.
  int k = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) EXPECT_EQ(packed_index(i, j, n), k++);
  EXPECT_EQ(k, packed_size(n));
  double full[n * n], packed[packed_size(n)], back[n * n];
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) full[i * n + j] = full[j * n + i] = 10 * i + j + 0.5;
  pack_upper(full, n, packed);
  unpack_symmetric(packed, n, back);
  for (int i = 0; i < n * n; ++i) EXPECT_EQ(back[i], full[i]);
  EXPECT_EQ(packed[1], 1.5);   // P_01
  EXPECT_EQ(packed[5], 11.5);  // P_11
  EXPECT_EQ(packed[14], 44.5);
}

// Paper Problem 8: umax - s >= k sqrt(Kn Pbar Kn^T), s - umin >= k sqrt(Kn Pbar Kn^T),
// s = rho + Kn.mbar, k = Psi^-1(p), stored as (umax - s, s - umin, (umax - s)^2 - k^2 v,
// (s - umin)^2 - k^2 v); evaluated here with Eigen from the formula in the
// absolute form; k from tables, not from normal_quantile.
TEST(PathConstraints, ChanceConstraintIsThePaperFormula) {
  const std::vector<std::pair<std::string, double>> levels = {
      {"p=0.99", 2.3263478740408408}, {"p=0.975", 1.959963984540054}, {"p=0.5", 0.0}};
  for (const auto& [override_, k] : levels) {
    const ProblemInstance inst =
        load_problem("powered_descent_chance", {override_, "feedback_form=absolute"});
    const Ocp& o = *inst.ocp;
    ASSERT_EQ(o.nc(), 4);
    const double umin = inst.config.number("umin"), umax = inst.config.number("umax");
    std::mt19937 rng(8008);
    for (int trial = 0; trial < 6; ++trial) {
      const SamplePoint p = testing::sample_point(
          o, rng, trial % 2 ? Gains::raw : Gains::normalized, 0, umin, umax, 0.02);
      const Eigen::Vector4d Kn = p.u.segment<4>(2);
      const Eigen::Vector4d mbar = p.z.head<4>();
      const Eigen::Matrix4d Pbar = o.covariance(p.z.data()).topLeftCorner<4, 4>();
      const double s = p.u(0) + Kn.dot(mbar);
      const double v = Kn.dot(Pbar * Kn);
      double c[4];
      o.path_constraints(p.z.data(), p.u.data(), c);
      const double scale = std::max(1.0, std::abs(s));
      EXPECT_NEAR(c[0], umax - s, 1e-13 * scale) << override_;
      EXPECT_NEAR(c[1], s - umin, 1e-13 * scale) << override_;
      EXPECT_NEAR(c[2], (umax - s) * (umax - s) - k * k * v, 1e-12 * scale * scale) << override_;
      EXPECT_NEAR(c[3], (s - umin) * (s - umin) - k * k * v, 1e-12 * scale * scale) << override_;
      // Where the mean command is inside the bounds, c >= 0 is the paper's pair of constraints.
      if (c[0] >= 0 && c[1] >= 0) {
        EXPECT_EQ(c[2] >= 0, umax - s >= k * std::sqrt(v)) << override_;
        EXPECT_EQ(c[3] >= 0, s - umin >= k * std::sqrt(v)) << override_;
      }
    }
  }
  EXPECT_THROW(load_problem("powered_descent_chance", {"p=0.3"}), InputError);
}

// The deviation form (the solver's) and the absolute form (the files') are the
// same law: with nu_dev = import(nu_abs) at the mean, F, the chance constraints
// and the cost agree, and export undoes import.
TEST(FeedbackForm, DeviationAndAbsoluteFormsAreTheSameLaw) {
  for (const std::string name : {"powered_descent_saturated", "powered_descent_chance"}) {
    const ProblemInstance dev = load_problem(name, {"feedback_form=deviation"});
    const ProblemInstance abs = load_problem(name, {"feedback_form=absolute"});
    const Ocp &od = *dev.ocp, &oa = *abs.ocp;
    std::mt19937 rng(9119);
    for (int trial = 0; trial < 8; ++trial) {
      const SamplePoint p =
          testing::sample_point(oa, rng, Gains::normalized, trial % 3 - 1, 0.2, 0.8, 0.02);
      Eigen::VectorXd u_dev(od.nu()), back(od.nu());
      od.import_control(p.z.data(), p.u.data(), u_dev.data());
      od.export_control(p.z.data(), u_dev.data(), back.data());
      EXPECT_LE((back - p.u).cwiseAbs().maxCoeff(), 1e-12 * (1 + p.u.cwiseAbs().maxCoeff()));
      // The commands at the mean: s = rho + Kn.m, a = theta + Kd.m.
      EXPECT_NEAR(u_dev(0), p.u(0) + p.u.segment<4>(2).dot(p.z.head<4>()), 1e-12);
      EXPECT_NEAR(u_dev(1), p.u(1) + p.u.segment<4>(6).dot(p.z.head<4>()), 1e-12);
      Eigen::VectorXd Fd(od.nz()), Fa(oa.nz());
      od.rhs(p.z.data(), u_dev.data(), Fd.data());
      oa.rhs(p.z.data(), p.u.data(), Fa.data());
      EXPECT_LE((Fd - Fa).cwiseAbs().maxCoeff(), 1e-10 * (1 + Fa.cwiseAbs().maxCoeff())) << name;
      EXPECT_NEAR(od.running_cost(p.z.data(), u_dev.data()),
                  oa.running_cost(p.z.data(), p.u.data()),
                  1e-10 * std::abs(oa.running_cost(p.z.data(), p.u.data())));
      if (od.nc() > 0) {
        Eigen::VectorXd cd(od.nc()), ca(oa.nc());
        od.path_constraints(p.z.data(), u_dev.data(), cd.data());
        oa.path_constraints(p.z.data(), p.u.data(), ca.data());
        EXPECT_LE((cd - ca).cwiseAbs().maxCoeff(), 1e-10) << name;
      }
    }
  }
  EXPECT_THROW(load_problem("powered_descent_saturated", {"feedback_form=relative"}), InputError);
}

TEST(PathConstraints, OpenLoopThrustBoundsAreSquaredNorms) {
  const ProblemInstance inst = load_problem("powered_descent_open_loop", {});
  const Ocp& o = *inst.ocp;
  const double umin = inst.config.number("umin"), umax = inst.config.number("umax");
  const Eigen::VectorXd z = o.initial_state();
  for (const Eigen::Vector2d& u :
       {Eigen::Vector2d(0.0, 0.5), Eigen::Vector2d(0.3, -0.1), Eigen::Vector2d(0.0, 0.0)}) {
    double c[2];
    o.path_constraints(z.data(), u.data(), c);
    EXPECT_DOUBLE_EQ(c[0], u.squaredNorm() - umin * umin);
    EXPECT_DOUBLE_EQ(c[1], umax * umax - u.squaredNorm());
  }
}

// A small model with a dense (non-diagonal) Qf and Q, which no built-in problem
// has: the packed gradient of tr(Qf P) must carry Qf_ij + Qf_ji on P_ij, i < j.
struct DenseWeightModel {
  static constexpr int nx = 3, nu = 1, nw_max = 1, nc = 0;
  static constexpr bool stochastic = true;
  ProblemData d;
  DenseWeightModel() {
    d.name = "dense_weights";
    d.state_names = {"a", "b", "c"};
    d.control_names = {"u"};
    d.m0 = Eigen::Vector3d(0.3, -0.2, 1.1);
    d.P0 = Eigen::Matrix3d::Identity();
    d.Q.resize(3, 3);
    d.Q << 2.0, 0.5, -0.3, 0.5, 1.0, 0.7, -0.3, 0.7, 3.0;
    d.Qf.resize(3, 3);
    d.Qf << 4.0, -1.5, 0.25, -1.5, 2.0, 0.8, 0.25, 0.8, 1.0;
    d.u_guess = Eigen::VectorXd::Zero(1);
    d.u_lower = Eigen::VectorXd::Constant(1, -10.0);
    d.u_upper = Eigen::VectorXd::Constant(1, 10.0);
    d.nw = 1;
  }
  const ProblemData& data() const { return d; }
  template <class T>
  void f(const T* x, const T* u, T* dx) const {
    using std::sin;
    dx[0] = x[1] * x[2] + u[0];
    dx[1] = sin(x[0]) - 0.5 * x[1];
    dx[2] = x[0] * x[1] - x[2] * x[2];
  }
  template <class T>
  void G(const T* x, const T*, T* g) const {
    g[0] = 0.1 * x[0];
    g[1] = T(0.2);
    g[2] = 0.3 * x[1];
  }
  template <class T>
  T running_cost(const T* x, const T* u) const {
    return x[0] * x[0] + 0.1 * u[0] * u[0];
  }
  template <class T>
  T regularization(const T*) const {
    return T(0.0);
  }
  template <class T>
  T terminal_cost(const T* x) const {
    return x[2] * x[2];
  }
  template <class T>
  void path_constraints(const T*, const T*, const T*, T*) const {}
  void sde_drift(const double* x, const double* u, double* dx) const { f(x, u, dx); }
  double control_norm(const double*, const double* u) const { return std::abs(u[0]); }
};

TEST(MomentSystemDenseWeights, OffDiagonalPackedEntriesCarryTheFactorTwo) {
  const auto o = make_ocp(DenseWeightModel());
  const int nx = 3, nz = o->nz();
  std::mt19937 rng(9009);
  const Eigen::MatrixXd P = testing::random_covariance(*o, rng);
  Eigen::VectorXd z = o->initial_state();
  testing::set_covariance(*o, P, z);
  const Eigen::Matrix3d Qf = o->data().Qf, Q = o->data().Q;

  Eigen::VectorXd phiz(nz), lz(nz), lu(1);
  o->terminal_cost_gradient(z.data(), phiz.data());
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(1, 0.4);
  o->running_cost_gradient(z.data(), u.data(), lz.data(), lu.data());
  for (int i = 0; i < nx; ++i)
    for (int j = i; j < nx; ++j) {
      const double wf = i == j ? Qf(i, i) : 2 * Qf(i, j);
      const double wr = i == j ? Q(i, i) : 2 * Q(i, j);
      EXPECT_DOUBLE_EQ(phiz(nx + packed_index(i, j, nx)), wf) << i << j;
      EXPECT_DOUBLE_EQ(lz(nx + packed_index(i, j, nx)), wr) << i << j;
    }
  // The values: tr(Qf P) + psi and tr(Q P) + L.
  EXPECT_NEAR(o->terminal_cost(z.data()), (Qf * P).trace() + z(2) * z(2), 1e-13);
  EXPECT_NEAR(o->running_cost(z.data(), u.data()),
              (Q * P).trace() + z(0) * z(0) + 0.1 * u(0) * u(0), 1e-13);
  // And the whole F of this nonlinear model against central differences.
  Eigen::VectorXd dz(nz);
  Eigen::MatrixXd Fz(nz, nz), Fu(nz, 1);
  o->rhs_derivatives(z.data(), u.data(), dz.data(), Fz.data(), Fu.data());
  Eigen::VectorXd x(nz + 1);
  x << z, u;
  Eigen::MatrixXd J(nz, nz + 1);
  J << Fz, Fu;
  const auto f = [&](const Eigen::VectorXd& v) {
    Eigen::VectorXd out(nz);
    o->rhs(v.data(), v.data() + nz, out.data());
    return out;
  };
  const DerivativeCheck c = check_jacobian(f, x, J, kStep);
  EXPECT_LE(c.max_error, kTol) << c.report();
}

// ---- linear oscillator: SL is exact, closed forms by the block exponential -----------

struct OscillatorFixture {
  ProblemInstance inst = load_problem("linear_oscillator", {});
  LinearOscillator model{inst.config};
};

// P(t) = e^{At} P0 e^{A^T t} + int_0^t e^{As} GG^T e^{A^T s} ds, the integral by
// Van Loan's method: exp([[-A, GG^T], [0, A^T]] t) = [[., F12], [0, F22]] and
// int = F22^T F12.
Eigen::Matrix2d lyapunov_closed_form(const Eigen::Matrix2d& A, const Eigen::Matrix2d& Q,
                                     const Eigen::Matrix2d& P0, double t) {
  Eigen::Matrix4d C = Eigen::Matrix4d::Zero();
  C.topLeftCorner<2, 2>() = -A;
  C.topRightCorner<2, 2>() = Q;
  C.bottomRightCorner<2, 2>() = A.transpose();
  const Eigen::Matrix4d E = (C * t).exp();
  const Eigen::Matrix2d F22 = E.bottomRightCorner<2, 2>();
  const Eigen::Matrix2d W = F22.transpose() * E.topRightCorner<2, 2>();
  const Eigen::Matrix2d eAt = (A * t).exp();
  return eAt * P0 * eAt.transpose() + W;
}

// m(t) = e^{At} m0 + int_0^t e^{A(t-s)} B u ds: exp([[A, B u], [0, 0]] t) [m0; 1].
Eigen::Vector2d mean_closed_form(const Eigen::Matrix2d& A, const Eigen::Vector2d& Bu,
                                 const Eigen::Vector2d& m0, double t) {
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  C.topLeftCorner<2, 2>() = A;
  C.topRightCorner<2, 1>() = Bu;
  const Eigen::Matrix3d E = (C * t).exp();
  return E.topLeftCorner<2, 2>() * m0 + E.topRightCorner<2, 1>();
}

TEST(LinearOscillator, MatricesAgreeWithTheOcp) {
  OscillatorFixture fx;
  const Ocp& o = *fx.inst.ocp;
  // rhs on the mean is A m + B u; the dispersion is G with G G^T = GGt().
  const Eigen::Vector2d m(0.7, -0.4);
  const double u = 0.3;
  Eigen::VectorXd z = o.initial_state();
  z.head(2) = m;
  Eigen::VectorXd dz(o.nz());
  o.rhs(z.data(), &u, dz.data());
  EXPECT_LE((dz.head(2) - (fx.model.A() * m + fx.model.B() * u)).norm(), 1e-15);
  Eigen::Matrix<double, 2, 2, Eigen::RowMajor> G;
  o.dispersion(m.data(), &u, G.data());
  EXPECT_LE((G * G.transpose() - fx.model.GGt()).norm(), 1e-16);
  EXPECT_GT(fx.model.GGt().norm(), 0.0);
}

TEST(LinearOscillator, CvodesCovarianceAndMeanMatchTheClosedForms) {
  OscillatorFixture fx;
  const auto ocp = fx.inst.ocp;
  const Eigen::Matrix2d A = fx.model.A(), Q = fx.model.GGt();
  const Eigen::Matrix2d P0 = ocp->data().P0;
  const Eigen::Vector2d m0 = ocp->data().m0;
  const double tf = ocp->data().tf.value;
  IntegratorOptions opt;
  opt.rtol = 1e-12;
  opt.atol = 1e-14;
  CvodesIntegrator integ(ocp, opt);
  const std::vector<double> s = {0.0, 0.1, 0.25, 0.5, 0.8, 1.0};
  for (double u : {0.0, 0.7, -1.3}) {
    const Trajectory tr = integ.integrate(ocp->initial_state(), tf,
                                          ControlLaw::constant(Eigen::VectorXd::Constant(1, u)), s);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double t = s[i] * tf;
      const Eigen::Matrix2d P = ocp->covariance(tr.z.col(i).data());
      const Eigen::Matrix2d Pex = lyapunov_closed_form(A, Q, P0, t);
      EXPECT_LE((P - Pex).norm(), 1e-10 * Pex.norm()) << "u = " << u << ", t = " << t;
      const Eigen::Vector2d mex = mean_closed_form(A, fx.model.B() * u, m0, t);
      EXPECT_LE((tr.z.col(i).head(2) - mex).norm(), 1e-10 * std::max(1e-300, mex.norm()))
          << "u = " << u << ", t = " << t;
    }
  }
  // The covariance of a linear system does not depend on the control: a
  // piecewise-linear law gives the same P.
  ControlLaw law;
  law.knots = {0.0, 0.3, 0.7, 1.0};
  law.values.resize(1, 4);
  law.values << 1.0, -2.0, 0.5, 3.0;
  const Trajectory tr = integ.integrate(ocp->initial_state(), tf, law, s);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Eigen::Matrix2d Pex = lyapunov_closed_form(A, Q, P0, s[i] * tf);
    EXPECT_LE((ocp->covariance(tr.z.col(i).data()) - Pex).norm(), 1e-10 * Pex.norm());
  }
}

// ---- double integrator: a plain deterministic OCP -------------------------------------

TEST(DoubleIntegrator, IsAPlainOcpWithoutMoments) {
  const ProblemInstance inst = load_problem("double_integrator", {});
  const Ocp& o = *inst.ocp;
  EXPECT_FALSE(o.has_moments());
  EXPECT_EQ(o.nz(), o.nx());
  EXPECT_EQ(o.nz(), 2);
  const Eigen::Vector2d z(0.3, -1.2);
  const double u = 0.8;
  EXPECT_EQ(o.covariance(z.data()), Eigen::Matrix2d::Zero());
  Eigen::Vector2d dz;
  o.rhs(z.data(), &u, dz.data());
  EXPECT_EQ(dz, Eigen::Vector2d(-1.2, 0.8));
  EXPECT_EQ(o.initial_state(), o.data().m0);
  const auto cols = o.state_column_names();
  ASSERT_EQ(cols.size(), 2u);
  EXPECT_EQ(cols[0], "m_x");
  EXPECT_EQ(cols[1], "m_v");
  std::vector<double> G(o.nx() * o.nw_max(), 1.0);
  o.dispersion(z.data(), &u, G.data());
  for (double g : G) EXPECT_EQ(g, 0.0);
}

}  // namespace
}  // namespace statlin::testing
