// The CVODES integrator (src/integrators/cvodes_integrator.hpp): forward
// sensitivities against central differences of the integrated state, against
// the independent Odeint integrator, dense output on awkward grids, failures,
// and the validation of control laws.
//
// Metric. States and sensitivities are compared in the scaled variables of
// numerics_support.hpp: a component z_i is measured in units of its natural
// magnitude over the trajectory, zs_i = max_t max(1, |m_i(t)|) for the mean and
// max_t sqrt(P_ii(t) P_jj(t)) for P_ij (so an off-diagonal entry that passes
// through 0 is measured against the variances it couples), and a parameter p_j
// in units of its own magnitude ps_j (z0 entries as above, rho and theta 1, a
// feedback gain K_i by 1/|m_i|, thrust components 1, tf by tf). A sensitivity
// entry dz_i/dp_j is then compared as (dz_i/dp_j) ps_j / zs_i in the mixed
// relative metric of compare_jacobians.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <regex>
#include <sstream>
#include <string>

#include "core/derivative_check.hpp"
#include "core/errors.hpp"
#include "integrators/control_law.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "integrators/odeint_integrator.hpp"
#include "moments/packing.hpp"
#include "problems/registry.hpp"
#include "support/numerics_support.hpp"

namespace statlin::testing {
namespace {

using testing::Gains;

// A seeded admissible control law with 5 intervals (piecewise constant: 5
// columns; piecewise linear: 6 knot values) for any registered problem.
ControlLaw make_law(const ProblemInstance& inst, Interpolation interp, unsigned seed) {
  const Ocp& o = *inst.ocp;
  ControlLaw law;
  law.interpolation = interp;
  law.knots = {0.0, 0.2, 0.45, 0.6, 0.85, 1.0};
  const int cols = interp == Interpolation::piecewise_constant ? 5 : 6;
  law.values.resize(o.nu(), cols);
  std::mt19937 rng(seed);
  const double umin = inst.config.has("umin") ? inst.config.number("umin") : 0.0;
  const double umax = inst.config.has("umax") ? inst.config.number("umax") : 1.0;
  const double eps = inst.config.has("eps") ? inst.config.number("eps") : 0.02;
  for (int k = 0; k < cols; ++k)
    law.values.col(k) =
        testing::sample_point(o, rng, Gains::normalized, (k % 3) - 1, umin, umax, eps).u;
  law.validate();
  return law;
}

// Per-component scale of z over a trajectory (the max of state_scale over its outputs).
Eigen::VectorXd trajectory_scale(const Ocp& o, const Trajectory& tr) {
  Eigen::VectorXd s = testing::state_scale(o, tr.z.col(0));
  for (int i = 1; i < tr.z.cols(); ++i) s = s.cwiseMax(testing::state_scale(o, tr.z.col(i)));
  return s;
}

IntegratorOptions tight_options(const Eigen::VectorXd& zs, SensitivityRhs rhs,
                                double rtol = 1e-12) {
  IntegratorOptions opt;
  opt.rtol = rtol;
  opt.atol_vector = rtol * zs;
  opt.sensitivity_rhs = rhs;
  opt.max_steps = 500000;
  return opt;
}

// ---- forward sensitivities ----------------------------------------------------------

struct SensitivityCase {
  std::string problem;
  Interpolation interpolation;
  SensitivityRhs rhs;
};

std::string case_name(const ::testing::TestParamInfo<SensitivityCase>& info) {
  const auto& c = info.param;
  return c.problem +
         (c.interpolation == Interpolation::piecewise_constant ? "_constant" : "_linear") +
         (c.rhs == SensitivityRhs::automatic_differentiation ? "_ad" : "_dq");
}

void PrintTo(const SensitivityCase& c, std::ostream* os) {
  *os << c.problem
      << (c.interpolation == Interpolation::piecewise_constant ? ", piecewise constant"
                                                               : ", piecewise linear")
      << (c.rhs == SensitivityRhs::automatic_differentiation ? ", AD" : ", difference quotients");
}

class Sensitivities : public ::testing::TestWithParam<SensitivityCase> {};

// The sensitivities of z at s = 0, 0.5, 1 with respect to a few initial values
// (a position, the mass, a variance and a zero covariance for the descent),
// control-law values (all of them for the thrust and the oscillator; rho, theta,
// Kn_z, Kn_vz, Kd_y of three columns for the feedback, with commands near umin,
// umax and in between so that the smooth saturation bends), and tf, against
// central differences of the integrated state; tolerance 1e-6 in the scaled
// mixed metric described at the top of the file.
//
// Why 1e-6 is achievable, and what limits it (measured, this build):
//  - The difference runs use rtol = 1e-13 (atol 1e-13 zs). Their global error,
//    ~1e-12 zs, is not a smooth function of the parameters (step-size and
//    order selection are discrete), so a central difference with scaled step h
//    carries noise ~1e-12 / h. Near the saturation bends the truncation error
//    h^2/6 |z'''| is large (the command moves by h in units where the bend has
//    width eps = 0.02: at h = 1e-3 plain central differences are off by 3e-4).
//    So the differences at h = 5e-4 and h/2 are combined by one Richardson
//    step (truncation O(h^4)): measured error <= 2e-8 for the AD runs.
//  - The AD sensitivity run uses rtol = 1e-12 under sensitivity error control.
//  - CVODES' difference-quotient sensitivity right-hand side perturbs y by
//    ~ the error weights, i.e. by ~rtol |y|, so its rounding error grows like
//    1e-16 / rtol: at rtol 1e-11 it is ~4e-6 and at 1e-12 CVODES stops with
//    CV_TOO_MUCH_WORK. Its sensitivity run therefore uses rtol = 3e-10, where
//    the measured error is <= 1.5e-7 (1e-9: 2.7e-7, 1e-10: 4e-7).
// A wrong sensitivity term (a missing F for tf, a wrong interpolation weight,
// a wrong column) shows up at O(1e-2..1).
TEST_P(Sensitivities, MatchCentralDifferencesOfTheFlow) {
  const SensitivityCase& c = GetParam();
  const ProblemInstance inst = load_problem(c.problem, {});
  const Ocp& o = *inst.ocp;
  const int nx = o.nx(), nz = o.nz(), nu = o.nu();
  const ControlLaw law = make_law(inst, c.interpolation, 77);
  const double tf = o.data().tf.value;
  const Eigen::VectorXd z0 = o.initial_state();
  const std::vector<double> out_s = {0.0, 0.5, 1.0};

  // Initial values: a mean component (the second one when there are more
  // than two), the last, and for moment systems a variance near the middle
  // (when nx > 2) and the covariance of the first and last states.
  SensitivityRequest req;
  const int first = nx > 2 ? 1 : 0;
  req.initial = {first};
  if (nx - 1 != first) req.initial.push_back(nx - 1);
  if (o.has_moments()) {
    if (nx > 2) req.initial.push_back(nx + packed_index(nx / 2, nx / 2, nx));
    req.initial.push_back(nx + packed_index(0, nx - 1, nx));
  }
  if (testing::is_feedback(o)) {
    const int cols = static_cast<int>(law.values.cols());
    for (int col : {0, 2, cols - 1})
      for (int comp : {0, 1, 3, 5, 6}) req.control_values.push_back(col * nu + comp);
  } else {
    for (int j = 0; j < law.num_parameters(); ++j) req.control_values.push_back(j);
  }
  req.tf = true;

  // Scales from a nominal run.
  CvodesIntegrator nominal(inst.ocp, {});
  const Eigen::VectorXd zs = trajectory_scale(o, nominal.integrate(z0, tf, law, uniform_grid(21)));
  // The difference runs at rtol 1e-13; the sensitivity run at 1e-12 (AD) or
  // 3e-10 (difference quotients: see the comment above).
  const IntegratorOptions opt = tight_options(zs, c.rhs, 1e-13);
  const double sens_rtol = c.rhs == SensitivityRhs::difference_quotient ? 3e-10 : 1e-12;
  CvodesIntegrator integ(inst.ocp, tight_options(zs, c.rhs, sens_rtol));
  const Trajectory tr = integ.integrate(z0, tf, law, out_s, req);
  const int ns = req.count();
  ASSERT_EQ(static_cast<int>(tr.sensitivity.size()), 3);

  // At s = 0 the sensitivities are the identity on the chosen initial values and zero otherwise.
  for (int j = 0; j < ns; ++j)
    for (int i = 0; i < nz; ++i) {
      const bool one = j < static_cast<int>(req.initial.size()) && req.initial[j] == i;
      EXPECT_EQ(tr.sensitivity[0](i, j), one ? 1.0 : 0.0) << i << ", " << j;
    }

  // Parameters, their scales, and the stacked analytic Jacobian.
  Eigen::VectorXd p(ns), ps(ns);
  const Eigen::VectorXd us = testing::control_scale(o, z0);
  int k = 0;
  for (int j : req.initial) {
    p(k) = z0(j);
    ps(k++) = zs(j);
  }
  for (int j : req.control_values) {
    p(k) = law.values.data()[j];
    ps(k++) = us(j % nu);
  }
  p(k) = tf;
  ps(k++) = tf;
  Eigen::MatrixXd J(3 * nz, ns);
  for (int i = 0; i < 3; ++i) J.middleRows(i * nz, nz) = tr.sensitivity[i];
  const Eigen::VectorXd rows = zs.replicate(3, 1);

  const auto flow = [&](const Eigen::VectorXd& q) -> Eigen::VectorXd {
    Eigen::VectorXd z = z0;
    ControlLaw l = law;
    int m = 0;
    for (int j : req.initial) z(j) = q(m++);
    for (int j : req.control_values) l.values.data()[j] = q(m++);
    const double t = q(m);
    CvodesIntegrator fd(inst.ocp, opt);
    const Trajectory r = fd.integrate(z, t, l, out_s);
    Eigen::VectorXd y(3 * nz);
    for (int i = 0; i < 3; ++i) y.segment(i * nz, nz) = r.z.col(i);
    return y;
  };
  const DerivativeCheck chk = testing::richardson_check(flow, p, J, ps, rows, 5e-4);
  EXPECT_LE(chk.max_error, 1e-6) << chk.report() << "\n(row = output*nz + component; columns: "
                                 << req.initial.size() << " initial, " << req.control_values.size()
                                 << " control values, tf)";
}

// Every registered problem.
std::vector<std::string> problem_names() {
  std::vector<std::string> names;
  for (const auto& e : problem_registry()) names.push_back(e.name);
  return names;
}

std::vector<SensitivityCase> sensitivity_cases() {
  std::vector<SensitivityCase> cases;
  for (const std::string& problem : problem_names())
    for (Interpolation in : {Interpolation::piecewise_constant, Interpolation::piecewise_linear})
      for (SensitivityRhs r :
           {SensitivityRhs::automatic_differentiation, SensitivityRhs::difference_quotient})
        cases.push_back({problem, in, r});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Flows, Sensitivities, ::testing::ValuesIn(sensitivity_cases()), case_name);

// ---- CVODES against Odeint ------------------------------------------------------------

class AgainstOdeint : public ::testing::TestWithParam<std::string> {};

// Both at tight tolerances (CVODES BDF rtol 1e-12, atol 1e-12 zs; Dormand-Prince
// rtol = atol = 1e-12): global errors ~1e-11 zs each, so 1e-8 zs per component
// leaves a wide margin and any difference in the system they integrate (the
// control interpolation, the tf scaling, restarts at knots) is caught.
TEST_P(AgainstOdeint, AgreeAtTightTolerances) {
  const ProblemInstance inst = load_problem(GetParam(), {});
  const Ocp& o = *inst.ocp;
  const ControlLaw law = make_law(inst, Interpolation::piecewise_linear, 91);
  const double tf = o.data().tf.value;
  const Eigen::VectorXd z0 = o.initial_state();
  std::vector<double> out_s = uniform_grid(11);
  for (double s : law.knots) out_s.push_back(s);
  std::sort(out_s.begin(), out_s.end());

  CvodesIntegrator nominal(inst.ocp, {});
  const Eigen::VectorXd zs = trajectory_scale(o, nominal.integrate(z0, tf, law, out_s));
  CvodesIntegrator cv(inst.ocp, tight_options(zs, SensitivityRhs::automatic_differentiation));
  const Trajectory a = cv.integrate(z0, tf, law, out_s);
  OdeintOptions oo;
  oo.rtol = oo.atol = 1e-12;
  const Trajectory b = integrate_odeint(o, z0, tf, law, out_s, oo);
  ASSERT_EQ(a.z.cols(), b.z.cols());
  double worst = 0.0;
  for (int i = 0; i < a.z.cols(); ++i)
    for (int r = 0; r < o.nz(); ++r) {
      const double e = std::abs(a.z(r, i) - b.z(r, i)) / zs(r);
      worst = std::max(worst, e);
      EXPECT_LE(e, 1e-8) << o.state_column_names()[r] << " at s = " << out_s[i] << ": cvodes "
                         << a.z(r, i) << ", odeint " << b.z(r, i);
    }
  // The recorded controls are the law's, identically in both.
  EXPECT_EQ(a.u, b.u);
  {
    std::ostringstream os;
    os << std::scientific << worst;
    RecordProperty("worst_scaled_difference", os.str());
  }
}

INSTANTIATE_TEST_SUITE_P(Problems, AgainstOdeint, ::testing::ValuesIn(problem_names()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

// ---- dense output -----------------------------------------------------------------------

// A grid with s = 0, duplicates, outputs exactly at the knots of a piecewise-
// constant law (where the right-hand side jumps) and s = 1.
TEST(DenseOutput, GridWithZeroKnotsAndDuplicates) {
  const ProblemInstance inst = load_problem("powered_descent_open_loop", {});
  const Ocp& o = *inst.ocp;
  const ControlLaw law = make_law(inst, Interpolation::piecewise_constant, 5);
  const double tf = o.data().tf.value;
  const Eigen::VectorXd z0 = o.initial_state();
  const std::vector<double> grid = {0.0,  0.0, 0.1, 0.2, 0.2,  0.3, 0.45, 0.45,
                                    0.45, 0.5, 0.6, 0.7, 0.85, 0.9, 1.0,  1.0};
  CvodesIntegrator nominal(inst.ocp, {});
  const Eigen::VectorXd zs = trajectory_scale(o, nominal.integrate(z0, tf, law, uniform_grid(11)));
  const IntegratorOptions opt = tight_options(zs, SensitivityRhs::automatic_differentiation);
  CvodesIntegrator integ(inst.ocp, opt);
  const Trajectory tr = integ.integrate(z0, tf, law, grid);
  ASSERT_EQ(tr.z.cols(), static_cast<int>(grid.size()));
  EXPECT_EQ(tr.s, grid);
  EXPECT_EQ(tr.tf, tf);
  const std::vector<double> t = tr.t();
  for (std::size_t i = 0; i < grid.size(); ++i) EXPECT_DOUBLE_EQ(t[i], grid[i] * tf);

  // s = 0 is z0 exactly; duplicates are identical.
  EXPECT_EQ(Eigen::VectorXd(tr.z.col(0)), z0);
  EXPECT_EQ(Eigen::VectorXd(tr.z.col(1)), z0);
  for (std::size_t i = 1; i < grid.size(); ++i)
    if (grid[i] == grid[i - 1]) {
      EXPECT_EQ(tr.z.col(i), tr.z.col(i - 1)) << "duplicate s = " << grid[i];
      EXPECT_EQ(tr.u.col(i), tr.u.col(i - 1)) << "duplicate s = " << grid[i];
    }

  // The recorded control is the law at s (at a knot: the value of the interval it opens).
  for (std::size_t i = 0; i < grid.size(); ++i) {
    Eigen::VectorXd u(o.nu());
    law.evaluate(grid[i], law.interval_of(grid[i]), law.values.data(), u.data());
    EXPECT_EQ(Eigen::VectorXd(tr.u.col(i)), u) << "s = " << grid[i];
  }
  EXPECT_EQ(Eigen::VectorXd(tr.u.col(4)), Eigen::VectorXd(law.values.col(1)));   // s = 0.2
  EXPECT_EQ(Eigen::VectorXd(tr.u.col(15)), Eigen::VectorXd(law.values.col(4)));  // s = 1

  // The state is continuous at the knots of the piecewise-constant law, where
  // z' jumps: the value recorded at a knot lies on both one-sided tangents,
  // z(knot -+ d) = z(knot) -+ d tf F(z(knot), u_left/right) + O(d^2), checked
  // with outputs at knot -+ d from separate integrations (d = 1e-7; the
  // O(d^2 tf^2 |z''|) and integration-error terms are < 1e-10 zs).
  for (double knot : {0.2, 0.45, 0.85}) {
    const double d = 1e-7;
    CvodesIntegrator other(inst.ocp, opt);
    const Trajectory side = other.integrate(z0, tf, law, {knot - d, knot + d});
    const int at = static_cast<int>(std::find(grid.begin(), grid.end(), knot) - grid.begin());
    const int k = law.interval_of(knot);  // the interval the knot opens
    ASSERT_GT(k, 0);
    Eigen::VectorXd Fl(o.nz()), Fr(o.nz());
    const Eigen::VectorXd ul = law.values.col(k - 1), ur = law.values.col(k);
    o.rhs(tr.z.col(at).data(), ul.data(), Fl.data());
    o.rhs(tr.z.col(at).data(), ur.data(), Fr.data());
    bool jumps = false;
    for (int r = 0; r < o.nz(); ++r) {
      EXPECT_NEAR(side.z(r, 0), tr.z(r, at) - d * tf * Fl(r), 1e-10 * zs(r))
          << "left of knot " << knot << ", " << o.state_column_names()[r];
      EXPECT_NEAR(side.z(r, 1), tr.z(r, at) + d * tf * Fr(r), 1e-10 * zs(r))
          << "right of knot " << knot << ", " << o.state_column_names()[r];
      jumps = jumps || std::abs(Fl(r) - Fr(r)) * d * tf > 1e-9 * zs(r);
    }
    EXPECT_TRUE(jumps) << "the law does not jump at " << knot << ": the check is vacuous";
  }

  // Extra output points do not change the solution: the knots are stop times
  // and CV_NORMAL interpolates, so z(1) on a coarse grid is the same.
  CvodesIntegrator coarse(inst.ocp, opt);
  const Trajectory one = coarse.integrate(z0, tf, law, {1.0});
  for (int r = 0; r < o.nz(); ++r)
    EXPECT_NEAR(one.z(r, 0), tr.z(r, grid.size() - 1), 1e-11 * zs(r)) << r;
}

// Regression: integrate_odeint crashed (SIGSEGV inside Boost's integrate_times)
// for any grid containing s = 0, e.g. uniform_grid(n), because Odeint's dense
// output cannot interpolate before its first step.
TEST(DenseOutput, OdeintHandlesOutputsAtTheStart) {
  const ProblemInstance inst = load_problem("linear_oscillator", {});
  const Ocp& o = *inst.ocp;
  const Eigen::VectorXd z0 = o.initial_state();
  const ControlLaw law = ControlLaw::constant(Eigen::VectorXd::Constant(1, 0.3));
  const Trajectory only = integrate_odeint(o, z0, 2.0, law, {0.0});
  EXPECT_EQ(Eigen::VectorXd(only.z.col(0)), z0);
  const Trajectory tr = integrate_odeint(o, z0, 2.0, law, {0.0, 0.0, 0.5, 1.0});
  EXPECT_EQ(Eigen::VectorXd(tr.z.col(0)), z0);
  EXPECT_EQ(Eigen::VectorXd(tr.z.col(1)), z0);
  EXPECT_DOUBLE_EQ(tr.u(0, 0), 0.3);
  const Trajectory late = integrate_odeint(o, z0, 2.0, law, {0.5, 1.0});
  EXPECT_LE((tr.z.col(3) - late.z.col(1)).norm(), 1e-9);
}

TEST(DenseOutput, RejectsBadGridsAndInputs) {
  const ProblemInstance inst = load_problem("linear_oscillator", {});
  const Ocp& o = *inst.ocp;
  CvodesIntegrator integ(inst.ocp, {});
  const ControlLaw law = ControlLaw::constant(Eigen::VectorXd::Zero(1));
  const Eigen::VectorXd z0 = o.initial_state();
  EXPECT_THROW(integ.integrate(z0, 1.0, law, {0.5, 0.4}), InputError);
  EXPECT_THROW(integ.integrate(z0, 1.0, law, {-0.1, 0.4}), InputError);
  EXPECT_THROW(integ.integrate(z0, 1.0, law, {0.5, 1.1}), InputError);
  EXPECT_THROW(integ.integrate(z0, 1.0, law, {}), InputError);
  EXPECT_THROW(integ.integrate(z0, 0.0, law, {1.0}), InputError);
  EXPECT_THROW(integ.integrate(z0, std::nan(""), law, {1.0}), InputError);
  EXPECT_THROW(integ.integrate(z0.head(2), 1.0, law, {1.0}), InputError);
  EXPECT_THROW(integ.integrate(z0, 1.0, ControlLaw::constant(Eigen::VectorXd::Zero(2)), {1.0}),
               InputError);
  SensitivityRequest bad;
  bad.initial = {o.nz()};
  EXPECT_THROW(integ.integrate(z0, 1.0, law, {1.0}, bad), InputError);
  SensitivityRequest bad2;
  bad2.control_values = {1};
  EXPECT_THROW(integ.integrate(z0, 1.0, law, {1.0}, bad2), InputError);
  // Output only at s = 0 is fine and returns z0.
  const Trajectory tr = integ.integrate(z0, 1.0, law, {0.0});
  EXPECT_EQ(Eigen::VectorXd(tr.z.col(0)), z0);
}

// ---- failure -----------------------------------------------------------------------------

// mu0 = 100 kg under a constant thrust of norm 0.5 burns q * 0.5 = 150 kg/s and
// empties the tank at t* = mu0 / (q |u|) = 2/3 s; T/mu and G = sigma/mu blow up
// there. The integration over tf = 30 s must fail with a SolverError that names
// a time before t*.
TEST(IntegratorFailure, MassDepletionIsReportedWithItsTime) {
  const ProblemInstance inst = load_problem("powered_descent_open_loop", {"mu0=100"});
  const Ocp& o = *inst.ocp;
  const double q = inst.config.number("q");
  const Eigen::Vector2d u(0.3, 0.4);  // |u| = 0.5
  const double t_star = o.data().m0(4) / (q * u.norm());
  ASSERT_NEAR(t_star, 2.0 / 3.0, 1e-12);
  CvodesIntegrator integ(inst.ocp, {});
  try {
    integ.integrate(o.initial_state(), 30.0, ControlLaw::constant(u), uniform_grid(31));
    FAIL() << "integration through mass depletion did not throw";
  } catch (const SolverError& e) {
    const std::string msg = e.what();
    std::smatch m;
    ASSERT_TRUE(std::regex_search(msg, m, std::regex(R"(at t = ([-+0-9.eE]+))"))) << msg;
    const double t_fail = std::stod(m[1]);
    // The message prints 6 significant digits, and CVODES gets to within
    // h ~ 1e-85 of t* before giving up, so the printed time may be t* rounded
    // up (0.666667): "below t*" holds to the printed precision.
    EXPECT_LE(t_fail, t_star * (1 + 5e-6)) << msg;
    EXPECT_GT(t_fail, 0.5 * t_star) << "failed long before the depletion: " << msg;
  }
}

// ---- control laws -------------------------------------------------------------------------

TEST(ControlLawValidation, RejectsBadKnotsAndShapes) {
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.values = Eigen::MatrixXd::Zero(2, 4);
  law.knots = {0.0, 0.3, 0.7, 1.0};
  EXPECT_NO_THROW(law.validate());
  for (const std::vector<double>& knots :
       {std::vector<double>{0.0, 0.5, 0.5, 1.0}, std::vector<double>{0.0, 0.7, 0.3, 1.0},
        std::vector<double>{0.1, 0.3, 0.7, 1.0}, std::vector<double>{0.0, 0.3, 0.7, 0.9},
        std::vector<double>{0.0, 0.3, std::nan(""), 1.0}}) {
    law.knots = knots;
    EXPECT_THROW(law.validate(), InputError) << knots[1] << " " << knots[2];
  }
  law.knots = {0.0, 0.3, 0.7, 1.0};
  law.values = Eigen::MatrixXd::Zero(2, 3);  // linear needs K + 1 = 4 columns
  EXPECT_THROW(law.validate(), InputError);
  law.interpolation = Interpolation::piecewise_constant;  // ... constant needs K = 3
  EXPECT_NO_THROW(law.validate());
  law.values(1, 2) = std::nan("");
  EXPECT_THROW(law.validate(), InputError);
  law.knots = {0.0};
  EXPECT_THROW(law.validate(), InputError);

  // The integrator validates too.
  const ProblemInstance inst = load_problem("linear_oscillator", {});
  CvodesIntegrator integ(inst.ocp, {});
  ControlLaw bad;
  bad.interpolation = Interpolation::piecewise_constant;
  bad.knots = {0.0, 0.6, 0.6, 1.0};
  bad.values = Eigen::MatrixXd::Zero(1, 3);
  EXPECT_THROW(integ.integrate(inst.ocp->initial_state(), 1.0, bad, {1.0}), InputError);
  EXPECT_THROW(integrate_odeint(*inst.ocp, inst.ocp->initial_state(), 1.0, bad, {1.0}), InputError);
}

TEST(ControlLawValidation, EvaluationAndWeights) {
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.knots = {0.0, 0.25, 1.0};
  law.values.resize(2, 3);
  law.values << 1.0, 3.0, -1.0, 0.0, 2.0, 2.0;
  EXPECT_EQ(law.interval_of(0.0), 0);
  EXPECT_EQ(law.interval_of(0.25), 1);
  EXPECT_EQ(law.interval_of(1.0), 1);
  double u[2];
  law.evaluate(0.125, 0, law.values.data(), u);
  EXPECT_DOUBLE_EQ(u[0], 2.0);
  EXPECT_DOUBLE_EQ(u[1], 1.0);
  law.evaluate(0.625, 1, law.values.data(), u);
  EXPECT_DOUBLE_EQ(u[0], 1.0);
  EXPECT_DOUBLE_EQ(u[1], 2.0);
  // Continuity at the knot from both intervals.
  double left[2], right[2];
  law.evaluate(0.25, 0, law.values.data(), left);
  law.evaluate(0.25, 1, law.values.data(), right);
  EXPECT_DOUBLE_EQ(left[0], right[0]);
  EXPECT_DOUBLE_EQ(left[1], right[1]);
  double wk, wn;
  law.weights(0.4, 1, wk, wn);
  EXPECT_DOUBLE_EQ(wk, 0.8);
  EXPECT_DOUBLE_EQ(wn, 0.2);
  law.interpolation = Interpolation::piecewise_constant;
  law.weights(0.4, 1, wk, wn);
  EXPECT_EQ(wk, 1.0);
  EXPECT_EQ(wn, 0.0);
}

}  // namespace
}  // namespace statlin::testing
