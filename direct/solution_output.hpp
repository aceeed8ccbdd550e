#pragma once
// solution.json and trajectory.csv for a solved OCP (DESIGN.md §4), and the
// checks every solution gets: re-integration by CVODES under its own control
// law, and the approximation-error indicator of the paper's Proposition 3.
#include <nlohmann/json.hpp>
#include <string>

#include "direct/collocation.hpp"
#include "integrators/control_law.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

// The solution's control law: piecewise linear through its node controls.
ControlLaw control_law_of(const DirectSolution& solution);

struct SolutionChecks {
  double max_state_gap = 0.0;  // max over nodes and components of |z_NLP - z_CVODES| / max(1, |z|)
  Eigen::VectorXd final_mean_gap;   // m_NLP(tf) - m_CVODES(tf)
  double error_indicator = 0.0;     // int phi |P|_2 dt, see error_indicator()
  Trajectory reintegrated;          // at the nodes
  std::string reintegration_error;  // non-empty when CVODES could not re-integrate
};
SolutionChecks check_solution(std::shared_ptr<const Ocp> ocp, const DirectSolution& solution);

// The approximation-error indicator of the paper's Proposition 3 /
// eq. (approx_constraint), int_0^tf phi(t) |P(t)|_2 dt (trapezoidal rule on
// the solution's nodes), with phi(t) a bound of |D_x b|_2 for the TRUE drift b
// (the exported control law: feedback with the exact saturation) over the
// 3-sigma box of the SL at t, evaluated at the box's centre and its 2 nx axis
// end points m +- 3 sigma_i e_i (D_x b by central differences: b has kinks).
// 0 for a deterministic OCP.
double error_indicator(const Ocp& ocp, const DirectSolution& solution);
// phi at one node (z, u in the solver's form).
double drift_jacobian_bound(const Ocp& ocp, const double* z, const double* u);

nlohmann::json solution_json(const Ocp& ocp, const DirectSolution& solution,
                             const SolutionChecks& checks, const std::string& problem,
                             const nlohmann::json& config, const std::string& config_toml);

// The cost split as solution.json writes it (DESIGN.md §4).
nlohmann::json cost_json(const CostSplit& cost);

std::string solution_trajectory_csv(const Ocp& ocp, const DirectSolution& solution);

// Reads back what `solution_json` wrote: the control law, tf and the config.
struct StoredSolution {
  std::string problem, config_toml;
  // A relaxed solution (solve --relaxed): `law` and `guess` carry its dominant
  // control, u_a where alpha >= 1/2 and u_b elsewhere, a start for the
  // original problem (the relaxed optima of Problem 7 have u_a = u_b wherever
  // 0 < alpha < 1), but not the law that was optimised.
  bool relaxed = false;
  double tf = 0.0;
  ControlLaw law;
  InitialGuess guess;  // states and controls on the nodes, for --init
  // The costate on the nodes and at t = 0 (DESIGN.md §1), when the file has them.
  Eigen::MatrixXd costate;
  Eigen::VectorXd costate0;
};
StoredSolution read_solution(const std::string& path);

// The law a Monte Carlo (or any integration of the exported, absolute form)
// must apply to reproduce what the solver optimised. Where the solver's
// control form differs from the exported one (the deviation form of the
// feedback problems: commands at the mean), interpolating the exported values
// between nodes is wrong: theta = a - Kd.m reaches ~200 rad, so linear
// interpolation of theta is not the interpolation of a. The stored values are
// imported to the solver's form at the nodes, interpolated there (with the
// mean beside them) on a grid `refinement` times finer, and exported at each
// fine point. Where the two forms agree, the stored law is returned as it is.
ControlLaw exported_law(const Ocp& solver_form, const StoredSolution& stored, int refinement = 32);

}  // namespace statlin
