// solution.json's `law` block (docs/file-formats.md, "Flying a plan from the
// files"): the control in the form the solver held it, which trajectory.csv's
// absolute columns at the node means give back, and the verdict `flies` on
// the law's re-integration.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "diagnostics/solution_checks.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "support/direct_hold_support.hpp"

namespace statlin::testing {
namespace {

// A held solution of `problem` on N nodes whose states are its law integrated
// by CVODES (so the solver's states are those of its law), with controls
// that vary from interval to interval.
DirectSolution held_solution(const ProblemInstance& p, int N) {
  const Ocp& ocp = *p.ocp;
  DirectSolution sol;
  sol.method = "direct";
  sol.scheme = "trapezoidal-hold";
  sol.tf = 20.0;
  sol.s = uniform_grid(N);
  sol.control_interpolation = Interpolation::piecewise_constant;
  sol.u.resize(ocp.nu(), N);
  // Commands (thrust, or the feedback's s and a) within 0.05 of the guess;
  // gains of 5e-4 per m or per m/s: Kd.mbar ~ 1 rad at mbar_z = 4000 m.
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < ocp.nu(); ++i)
      sol.u(i, k) = ocp.data().u_guess(i) + (i < 2 ? 0.05 : 5e-4) * std::sin(1.0 + k + 2 * i);
  sol.u.col(N - 1) = sol.u.col(N - 2);
  IntegratorOptions opt;
  opt.rtol = opt.atol = 1e-10;
  CvodesIntegrator integrator(p.ocp, opt);
  sol.z = integrator.integrate(ocp.initial_state(), sol.tf, control_law_of(sol), sol.s).z;
  sol.costate = Eigen::MatrixXd::Zero(ocp.nz(), N);
  sol.costate0 = Eigen::VectorXd::Zero(ocp.nz());
  return sol;
}

nlohmann::json written(const ProblemInstance& p, const DirectSolution& sol) {
  const SolutionChecks checks = check_solution(p.ocp, sol);
  return solution_json(*p.ocp, sol, checks, p.entry.name, p.config.to_json(), p.config.to_toml());
}

TEST(SolutionLaw, CarriesTheDeviationFormAsHeldAndTrajectoryColumnsGiveItBack) {
  const auto p = load_problem("powered_descent_chance", {});  // feedback_form = deviation
  const int N = 6;
  const DirectSolution sol = held_solution(p, N);
  const nlohmann::json j = written(p, sol);
  const auto& law = j.at("law");
  EXPECT_EQ(law.at("form"), "deviation");
  EXPECT_EQ(law.at("interpolation"), "piecewise-constant");
  EXPECT_EQ(law.at("controls").at(0), "nu_s");
  EXPECT_EQ(law.at("controls").at(9), "nu_Kd_vz");
  EXPECT_NE(law.at("formula").get<std::string>().find("xbar - mbar"), std::string::npos);
  EXPECT_EQ(law.at("t"), j.at("t"));
  ASSERT_EQ(law.at("u").size(), static_cast<std::size_t>(N));
  double theta_offset = 0.0;
  for (int k = 0; k < N; ++k) {
    const auto v = law.at("u").at(k).get<std::vector<double>>();
    const auto u = j.at("u").at(k).get<std::vector<double>>();
    const auto z = j.at("z").at(k).get<std::vector<double>>();
    for (int i = 0; i < 10; ++i) EXPECT_EQ(v[i], sol.u(i, k)) << "node " << k << ", " << i;
    // The reading of trajectory.csv alone: s = rho + Kn.mbar, a = theta + Kd.mbar.
    double s = u[0], a = u[1];
    for (int i = 0; i < 4; ++i) s += u[2 + i] * z[i], a += u[6 + i] * z[i];
    EXPECT_NEAR(s, v[0], 1e-13 * std::max(1.0, std::abs(u[0])));
    EXPECT_NEAR(a, v[1], 1e-13 * std::max(1.0, std::abs(u[1])));
    theta_offset = std::max(theta_offset, std::abs(u[1] - v[1]));
  }
  // The absolute values differ from the held ones: holding them is another law.
  EXPECT_GT(theta_offset, 0.5);
  // The states are the law's, but this law does not land on the target.
  EXPECT_FALSE(law.at("flies").get<bool>());
  EXPECT_NE(law.at("flight").get<std::string>().find("target y missed"), std::string::npos)
      << law.at("flight");
}

TEST(SolutionLaw, IsTheExportedControlWhereTheFormsAgree) {
  const auto p = load_problem("powered_descent_open_loop", {});
  const nlohmann::json j = written(p, held_solution(p, 5));
  EXPECT_EQ(j.at("law").at("form"), "exported");
  EXPECT_EQ(j.at("law").at("controls"), j.at("controls"));
  EXPECT_EQ(j.at("law").at("u"), j.at("u"));
}

TEST(SolutionLaw, FliesOnlyWhenTheReintegrationLandsWhereTheSolverSays) {
  const auto p = load_problem("double_integrator", {});
  DirectSolution sol = solve_hold(p, 21);  // exact for held controls
  ASSERT_TRUE(sol.summary.converged) << sol.summary.report();
  const SolutionChecks good = check_solution(p.ocp, sol);
  EXPECT_TRUE(good.flies) << good.flight;
  // A control the states do not belong to: held 0.1 higher on one interval of
  // 0.05, it lands 3.5e-3 beyond x = 1 (tolerance 1e-4 max(1, |x|) = 1e-4).
  sol.u(0, 5) += 0.1;
  const SolutionChecks bad = check_solution(p.ocp, sol);
  EXPECT_FALSE(bad.flies);
  EXPECT_NE(bad.flight.find("target x missed"), std::string::npos) << bad.flight;
  const nlohmann::json j = written(p, sol);
  EXPECT_FALSE(j.at("law").at("flies").get<bool>());
  EXPECT_EQ(j.at("law").at("flight"), bad.flight);
}

}  // namespace
}  // namespace statlin::testing
