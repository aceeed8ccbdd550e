#pragma once
// The checks every solution gets: re-integration by CVODES under its own
// control law, and the approximation-error indicator of the paper's
// Proposition 3.
#include <Eigen/Dense>
#include <memory>
#include <string>

#include "integrators/cvodes_integrator.hpp"
#include "ocp/ocp.hpp"
#include "solution/solution.hpp"

namespace statlin {

struct SolutionChecks {
  double max_state_gap = 0.0;  // max over nodes and components of |z_NLP - z_CVODES| / max(1, |z|)
  Eigen::VectorXd final_mean_gap;   // m_NLP(tf) - m_CVODES(tf)
  double error_indicator = 0.0;     // int phi |P|_2 dt, see error_indicator()
  Trajectory reintegrated;          // at the nodes
  std::string reintegration_error;  // non-empty when CVODES could not re-integrate
  // Whether the plan flies: the law re-integrated (as held between samples)
  // meets the target within data().flight_tolerance on the target components,
  // the solver's final mean within it on the others, and the solver's final
  // standard deviations within 0.5%; the figures, or what fails and why, in words.
  bool flies = false;
  std::string flight;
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

}  // namespace statlin
