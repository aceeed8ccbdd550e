#include "io/solution_file.hpp"

#include <cmath>
#include <fstream>
#include <limits>

#include "core/errors.hpp"
#include "io/csv.hpp"
#include "io/outputs.hpp"
#include "ocp/relaxed_ocp.hpp"

namespace statlin {

nlohmann::json cost_json(const CostSplit& cost) {
  return {{"total", cost.total},
          {"fuel", cost.fuel},
          {"terminal_cov", cost.terminal_cov},
          {"running_cov", cost.running_cov},
          {"regularization", cost.regularization}};
}

nlohmann::json summary_json(const NlpSummary& summary) {
  return {{"solver", summary.solver},
          {"termination", summary.termination},
          {"iterations", summary.iterations},
          {"wall_s", summary.wall_s},
          {"function_eval_s", summary.function_eval_s},
          {"objective", summary.objective},
          {"constraint_violation", summary.constraint_violation},
          {"dual_infeasibility", summary.dual_infeasibility}};
}

namespace {

const char* interpolation_name(Interpolation interpolation) {
  return interpolation == Interpolation::piecewise_constant ? "piecewise-constant"
                                                            : "piecewise-linear";
}

// The law as the solver held it between samples (docs/file-formats.md, "Flying
// a plan from the files"): in the solver's form where it differs from the
// exported one, since interpolating the exported values is another law.
nlohmann::json law_json(const Ocp& ocp, const DirectSolution& sol, const SolutionChecks& checks,
                        const std::vector<double>& t) {
  using nlohmann::json;
  const ProblemData& d = ocp.data();
  const auto& form = d.solver_control_form;
  json law;
  law["form"] = form ? form->name : std::string("exported");
  if (form) {
    std::vector<std::string> names;
    for (const auto& n : form->control_names) names.push_back(d.control_prefix + n);
    law["controls"] = names;
    law["formula"] = form->formula;
  } else {
    law["controls"] = ocp.control_column_names();
    law["formula"] = "u(t) = the exported control u (the columns of `controls`), interpolated in t";
  }
  law["interpolation"] = interpolation_name(sol.control_interpolation);
  law["t"] = t;
  const Eigen::MatrixXd values = form ? sol.u : ocp.export_controls(sol.z, sol.u);
  json u = json::array();
  for (Eigen::Index k = 0; k < values.cols(); ++k) u.push_back(to_json_array(values.col(k)));
  law["u"] = u;
  law["flies"] = checks.flies;
  law["flight"] = checks.flight;
  return law;
}

}  // namespace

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
  j["control_interpolation"] = interpolation_name(sol.control_interpolation);
  j["summary"] = summary_json(sol.summary);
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
  j["law"] = law_json(ocp, sol, checks, t);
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
    if (N < 2 || static_cast<int>(u.size()) != N || static_cast<int>(z.size()) != N ||
        !(s.tf > 0) || !std::isfinite(s.tf))
      throw InputError(path + ": inconsistent solution arrays");
    // Every node has as many controls (states) as the first, and at least one.
    const auto rectangular = [&](const std::vector<std::vector<double>>& rows, const char* key) {
      for (const auto& row : rows) {
        if (row.empty() || row.size() != rows[0].size())
          throw InputError(path + ": '" + key +
                           "' has not the same number of entries at every node");
        for (const double v : row)
          if (!std::isfinite(v)) throw InputError(path + ": '" + key + "' has a non-finite entry");
      }
    };
    rectangular(u, "u");
    rectangular(z, "z");
    for (const double v : t)
      if (!std::isfinite(v)) throw InputError(path + ": 't' has a non-finite entry");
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
    try {
      s.law.validate();  // the times increase strictly
    } catch (const InputError& e) {
      throw InputError(path + ": " + e.what());
    }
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
        if (!s.costate.allFinite() || !s.costate0.allFinite())
          throw InputError(path + ": a costate entry is not finite");
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": missing or malformed solution key (" + std::string(e.what()) + ")");
  }
  return s;
}

}  // namespace statlin
