#pragma once
// Direct collocation of a generic OCP (the paper's method, on its own
// transcription): N nodes on normalised time s in [0, 1] with t = s tf, tf a
// decision variable when free; trapezoidal or separated Hermite–Simpson
// defects; exact sparse constraint Jacobians and Lagrangian Hessians by AD;
// IPOPT; optionally the trapezoid with piecewise-constant controls. Costate estimates come from the
// defect multipliers: with defects written z_{k+1} - z_k - (h/2)(F_k + F_{k+1}) and IPOPT's
// Lagrangian f + lambda.g, the multipliers obey the discrete form of lambda' = l_z - F_z^T lambda,
// lambda(tf) = -Phi_z: the costate of the maximum-form Hamiltonian H = lambda.F - l of
// docs/methods.md §1, without rescaling.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "direct/nlp.hpp"
#include "ocp/ocp.hpp"
#include "solution/solution.hpp"

namespace statlin {

// trapezoidal_hold: the trapezoid with the control held constant on each
// interval (zero-order hold), z_{k+1} - z_k - (h/2)(F(z_k, u_k) + F(z_{k+1}, u_k)).
// Its solutions are exactly the controls CVODES re-integrates and the Monte
// Carlo applies; with node-wise controls a single node can take a control
// its neighbours do not, which the trapezoid averages like a relaxed
// (chattering) control that no re-integration reproduces (Problem 7).
enum class Scheme { trapezoidal, hermite_simpson, trapezoidal_hold };

// "trapezoidal" | "hermite-simpson" | "trapezoidal-hold"; nullopt otherwise.
std::optional<Scheme> scheme_from_name(const std::string& name);
// The inverse: the name solution.json carries.
std::string scheme_name(Scheme scheme);
inline constexpr const char* kSchemeNames = "trapezoidal | hermite-simpson | trapezoidal-hold";

struct DirectOptions {
  int nodes = 150;
  // The nodes in normalised time, 0 = s_0 < s_1 < ... < s_{N-1} = 1; empty:
  // `nodes` uniform nodes. Set by mesh refinement (direct/mesh_refinement.hpp).
  std::vector<double> mesh;
  Scheme scheme = Scheme::trapezoidal;
  IpoptOptions ipopt;
  // Controls held at their starting values (e.g. the feedback gains at 0, which
  // makes Problems 7 and 8 an open-loop plan).
  std::vector<int> frozen_controls;
  // Without a user guess, first solve with ProblemData::warm_start_frozen_controls
  // frozen, then free them from that solution.
  bool staged_start = true;
  // Moment systems: P_ii P_jj - P_ij^2 >= 0 at every node (see collocation.cpp).
  bool covariance_minors = true;
  // Threads evaluating the NLP's functions and derivatives at the collocation
  // points; the results are the same bits for any count.
  int threads = 1;
  // A primal-dual start for IPOPT (a solution on the same grid of a nearby
  // problem, e.g. the previous continuation step); ignored when its size differs.
  std::optional<NlpPoint> warm_start;
};

// The transcription itself, for tests that check its derivatives against
// finite differences (a start interpolated from `guess`).
std::unique_ptr<NlpProblem> make_collocation_nlp(std::shared_ptr<const Ocp> ocp,
                                                 const DirectOptions& options,
                                                 const InitialGuess& guess);

DirectSolution solve_collocation(std::shared_ptr<const Ocp> ocp, const DirectOptions& options,
                                 const InitialGuess* guess = nullptr);

}  // namespace statlin
