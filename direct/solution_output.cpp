#include "direct/solution_output.hpp"

#include <cmath>
#include <fstream>
#include <limits>

#include "core/errors.hpp"
#include "io/csv.hpp"
#include "io/outputs.hpp"
#include "ocp/relaxed_ocp.hpp"

namespace statlin {

namespace {
ControlLaw law_through_nodes(const std::vector<double>& s, const Eigen::MatrixXd& u,
                             Interpolation interpolation) {
  ControlLaw law;
  law.interpolation = interpolation;
  law.knots = s;
  law.values = interpolation == Interpolation::piecewise_constant
                   ? Eigen::MatrixXd(u.leftCols(u.cols() - 1))
                   : u;
  return law;
}
}  // namespace

nlohmann::json cost_json(const CostSplit& cost) {
  return {{"total", cost.total},
          {"fuel", cost.fuel},
          {"terminal_cov", cost.terminal_cov},
          {"running_cov", cost.running_cov},
          {"regularization", cost.regularization}};
}

ControlLaw control_law_of(const DirectSolution& solution) {
  return law_through_nodes(solution.s, solution.u, solution.control_interpolation);
}

SolutionChecks check_solution(std::shared_ptr<const Ocp> ocp, const DirectSolution& solution) {
  SolutionChecks c;
  IntegratorOptions opt;
  opt.rtol = 1e-10;
  opt.atol = 1e-10;
  CvodesIntegrator integrator(ocp, opt);
  const int N = static_cast<int>(solution.s.size()), nx = ocp->nx(), nz = ocp->nz();
  try {
    c.reintegrated = integrator.integrate(ocp->initial_state(), solution.tf,
                                          control_law_of(solution), solution.s);
  } catch (const SolverError& e) {
    c.reintegration_error = e.what();
    c.max_state_gap = std::numeric_limits<double>::infinity();
    c.final_mean_gap = Eigen::VectorXd::Constant(nx, std::numeric_limits<double>::quiet_NaN());
  }
  for (int k = 0; k < N && c.reintegration_error.empty(); ++k)
    for (int i = 0; i < nz; ++i) {
      const double a = solution.z(i, k), b = c.reintegrated.z(i, k);
      c.max_state_gap = std::max(c.max_state_gap, std::abs(a - b) / std::max(1.0, std::abs(b)));
    }
  if (c.reintegration_error.empty())
    c.final_mean_gap = solution.z.col(N - 1).head(nx) - c.reintegrated.z.col(N - 1).head(nx);
  c.error_indicator = error_indicator(*ocp, solution);
  return c;
}

double drift_jacobian_bound(const Ocp& ocp, const double* z, const double* u) {
  const int nx = ocp.nx();
  Eigen::VectorXd ue(ocp.nu());
  ocp.export_control(z, u, ue.data());
  const Eigen::VectorXd m = Eigen::Map<const Eigen::VectorXd>(z, nx);
  const Eigen::VectorXd sd = ocp.covariance(z).diagonal().cwiseMax(0.0).cwiseSqrt();
  Eigen::VectorXd x(nx), bp(nx), bm(nx);
  Eigen::MatrixXd J(nx, nx);
  double bound = 0.0;
  for (int p = -1; p < 2 * nx; ++p) {  // the centre, then m +- 3 sigma_i e_i
    x = m;
    if (p >= 0) {
      const int i = p / 2;
      if (sd(i) == 0.0) continue;
      x(i) += (p % 2 == 0 ? 3.0 : -3.0) * sd(i);
    }
    for (int j = 0; j < nx; ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(x(j)));
      const double xj = x(j);
      x(j) = xj + h;
      ocp.sde_drift(x.data(), ue.data(), bp.data());
      x(j) = xj - h;
      ocp.sde_drift(x.data(), ue.data(), bm.data());
      x(j) = xj;
      J.col(j) = (bp - bm) / (2 * h);
    }
    bound = std::max(bound, Eigen::JacobiSVD<Eigen::MatrixXd>(J).singularValues()(0));
  }
  return bound;
}

double error_indicator(const Ocp& ocp, const DirectSolution& solution) {
  const int N = static_cast<int>(solution.s.size());
  if (!ocp.has_moments() || N < 2) return 0.0;
  std::vector<double> integrand(N);
  for (int k = 0; k < N; ++k) {
    const double* z = solution.z.col(k).data();
    const Eigen::MatrixXd P = ocp.covariance(z);
    const double normP =
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().cwiseAbs().maxCoeff();
    integrand[k] = drift_jacobian_bound(ocp, z, solution.u.col(k).data()) * normP;
  }
  double sum = 0.0;
  for (int k = 0; k + 1 < N; ++k)
    sum +=
        0.5 * (integrand[k] + integrand[k + 1]) * (solution.s[k + 1] - solution.s[k]) * solution.tf;
  return sum;
}

nlohmann::json solution_json(const Ocp& ocp, const DirectSolution& sol,
                             const SolutionChecks& checks, const std::string& problem,
                             const nlohmann::json& config, const std::string& config_toml) {
  using nlohmann::json;
  const int N = static_cast<int>(sol.s.size());
  const double* zf = sol.z.col(N - 1).data();
  json j;
  j["problem"] = problem;
  j["method"] = sol.method;
  j["scheme"] = sol.scheme;
  if (dynamic_cast<const RelaxedOcp*>(&ocp) != nullptr) j["relaxed"] = true;
  j["nodes"] = N;
  j["converged"] = sol.summary.converged;
  j["tf"] = sol.tf;
  j["cost"] = cost_json(sol.cost);
  j["final_mean"] = to_json_array(ocp.mean(zf));
  j["final_std"] = to_json_array(ocp.covariance(zf).diagonal().cwiseMax(0.0).cwiseSqrt());
  j["iterations"] = sol.summary.iterations;
  j["residual"] = sol.summary.constraint_violation;
  j["wall_s"] = sol.summary.wall_s;
  j["error_indicator"] = checks.error_indicator;
  j["control_interpolation"] = sol.control_interpolation == Interpolation::piecewise_constant
                                   ? "piecewise-constant"
                                   : "piecewise-linear";
  j["summary"] = {{"solver", sol.summary.solver},
                  {"termination", sol.summary.termination},
                  {"iterations", sol.summary.iterations},
                  {"wall_s", sol.summary.wall_s},
                  {"function_eval_s", sol.summary.function_eval_s},
                  {"objective", sol.summary.objective},
                  {"constraint_violation", sol.summary.constraint_violation},
                  {"dual_infeasibility", sol.summary.dual_infeasibility}};
  j["reintegration"] = {
      {"max_state_gap",
       std::isfinite(checks.max_state_gap) ? json(checks.max_state_gap) : json(nullptr)},
      {"final_mean_gap", to_json_array(checks.final_mean_gap)},
      {"error", checks.reintegration_error}};
  j["states"] = ocp.data().state_names;
  j["controls"] = ocp.control_column_names();
  std::vector<double> t(N);
  for (int k = 0; k < N; ++k) t[k] = sol.s[k] * sol.tf;
  j["t"] = t;
  json u = json::array(), z = json::array(), lam = json::array();
  const Eigen::MatrixXd u_exported = ocp.export_controls(sol.z, sol.u);
  for (int k = 0; k < N; ++k) {
    u.push_back(to_json_array(u_exported.col(k)));
    z.push_back(to_json_array(sol.z.col(k)));
    lam.push_back(to_json_array(sol.costate.col(k)));
  }
  j["u"] = u;
  j["z"] = z;
  j["costate"] = lam;
  j["costate0"] = to_json_array(sol.costate0);
  j["costate_convention"] =
      "H = lambda.F - l, lambda' = -dH/dz (DESIGN.md section 1), z = (m, upper triangle of P)";
  j["config"] = config;
  j["config_toml"] = config_toml;
  return j;
}

std::string solution_trajectory_csv(const Ocp& ocp, const DirectSolution& sol) {
  Trajectory t;
  t.tf = sol.tf;
  t.s = sol.s;
  t.z = sol.z;
  t.u = ocp.export_controls(sol.z, sol.u);
  return trajectory_csv(ocp, t);
}

StoredSolution read_solution(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read solution file");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception&) {
    throw InputError(path + ": not a JSON solution file");
  }
  StoredSolution s;
  try {
    s.problem = j.at("problem").get<std::string>();
    s.relaxed = j.value("relaxed", false);
    s.config_toml = j.at("config_toml").get<std::string>();
    s.tf = j.at("tf").get<double>();
    const auto t = j.at("t").get<std::vector<double>>();
    auto u = j.at("u").get<std::vector<std::vector<double>>>();
    if (s.relaxed)
      // The dominant control (u_a where alpha >= 1/2, else u_b) of each node.
      for (auto& row : u) {
        if (row.size() % 2 != 1) throw InputError(path + ": a relaxed control has 2n+1 entries");
        const std::size_t n = row.size() / 2;
        const bool a = row.back() >= 0.5;
        row = std::vector<double>(row.begin() + (a ? 0 : n), row.begin() + (a ? n : 2 * n));
      }
    const auto z = j.at("z").get<std::vector<std::vector<double>>>();
    const int N = static_cast<int>(t.size());
    if (N < 2 || static_cast<int>(u.size()) != N || static_cast<int>(z.size()) != N || !(s.tf > 0))
      throw InputError(path + ": inconsistent solution arrays");
    const std::string interp = j.value("control_interpolation", std::string("piecewise-linear"));
    if (interp != "piecewise-linear" && interp != "piecewise-constant")
      throw InputError(path + ": unknown control_interpolation '" + interp + "'");
    s.law.values.resize(static_cast<Eigen::Index>(u[0].size()), N);
    s.guess.z.resize(static_cast<Eigen::Index>(z[0].size()), N);
    for (int k = 0; k < N; ++k) {
      s.law.knots.push_back(t[k] / s.tf);
      for (std::size_t i = 0; i < u[k].size(); ++i)
        s.law.values(static_cast<Eigen::Index>(i), k) = u[k][i];
      for (std::size_t i = 0; i < z[k].size(); ++i)
        s.guess.z(static_cast<Eigen::Index>(i), k) = z[k][i];
    }
    s.law.knots.front() = 0.0;
    s.law.knots.back() = 1.0;
    s.guess.s = s.law.knots;
    s.guess.u = s.law.values;
    s.law = law_through_nodes(s.law.knots, s.law.values,
                              interp == "piecewise-constant" ? Interpolation::piecewise_constant
                                                             : Interpolation::piecewise_linear);
    s.guess.tf = s.tf;
    s.guess.control_interpolation = s.law.interpolation;
    if (j.contains("costate0") && j.contains("costate")) {
      const auto l0 = j.at("costate0").get<std::vector<double>>();
      const auto lam = j.at("costate").get<std::vector<std::vector<double>>>();
      if (static_cast<int>(lam.size()) == N && !l0.empty()) {
        s.costate0 =
            Eigen::Map<const Eigen::VectorXd>(l0.data(), static_cast<Eigen::Index>(l0.size()));
        s.costate.resize(static_cast<Eigen::Index>(l0.size()), N);
        for (int k = 0; k < N; ++k) {
          if (lam[k].size() != l0.size()) throw InputError(path + ": inconsistent costate arrays");
          for (std::size_t i = 0; i < l0.size(); ++i)
            s.costate(static_cast<Eigen::Index>(i), k) = lam[k][i];
        }
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": missing or malformed solution key (" + std::string(e.what()) + ")");
  }
  return s;
}

ControlLaw exported_law(const Ocp& solver_form, const StoredSolution& stored, int refinement) {
  const Eigen::MatrixXd& z = stored.guess.z;
  const Eigen::MatrixXd& u = stored.guess.u;
  const std::vector<double>& s = stored.guess.s;
  const auto N = static_cast<Eigen::Index>(s.size());
  if (N < 2 || z.cols() != N || u.cols() != N || refinement < 2) return stored.law;
  const Eigen::MatrixXd v = solver_form.import_controls(z, u);
  if ((v - u).cwiseAbs().maxCoeff() <= 1e-14 * std::max(1.0, u.cwiseAbs().maxCoeff()))
    return stored.law;
  const bool constant = stored.law.interpolation == Interpolation::piecewise_constant;
  const Eigen::Index M = (N - 1) * refinement + 1;
  std::vector<double> knots(static_cast<std::size_t>(M));
  Eigen::MatrixXd zf(z.rows(), M), vf(v.rows(), M);
  for (Eigen::Index k = 0; k + 1 < N; ++k)
    for (int j = 0; j < refinement; ++j) {
      const double w = static_cast<double>(j) / refinement;
      const Eigen::Index i = k * refinement + j;
      knots[static_cast<std::size_t>(i)] = s[k] + w * (s[k + 1] - s[k]);
      zf.col(i) = (1 - w) * z.col(k) + w * z.col(k + 1);
      vf.col(i) = constant ? Eigen::VectorXd(v.col(k))
                           : Eigen::VectorXd((1 - w) * v.col(k) + w * v.col(k + 1));
    }
  knots.back() = 1.0;
  zf.col(M - 1) = z.col(N - 1);
  vf.col(M - 1) = constant ? v.col(N - 2) : v.col(N - 1);
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.knots = std::move(knots);
  law.values = solver_form.export_controls(zf, vf);
  law.validate();
  return law;
}

}  // namespace statlin
