#pragma once
// Error-controlled mesh refinement of direct collocation (Betts, Practical
// Methods for Optimal Control, ch. 4.7; GPOPS-II's scheme in spirit): solve on
// a coarse mesh, estimate each interval's local error by integrating the
// exported control over it with CVODES from the interval's first node and
// comparing with the next node, cut the intervals whose error is above the
// tolerance, and solve again from the previous solution until every interval
// meets it. A control that jumps inside an interval (a switch of Problem 5's
// thrust direction) has an error of the order of the interval's length, so
// the intervals around a switch are cut repeatedly and the switch is
// bracketed by nodes at that tolerance.
#include <memory>
#include <string>
#include <vector>

#include "direct/collocation.hpp"
#include "ocp/ocp.hpp"
#include "solution/solution.hpp"

namespace statlin {

struct MeshRefinementOptions {
  // The largest interval error allowed: max over the interval's end state of
  // |z_CVODES - z_node| / max(1, max over the nodes of |z|), per component.
  double tolerance = 1e-6;
  int max_nodes = 2000;  // a pass that would exceed it is not made
  int max_passes = 15;
  int max_pieces = 4;  // an interval is cut into at most this many per pass
};

// One solve of the refinement, as solution.json's `mesh` records it.
struct MeshPass {
  int nodes = 0;
  double max_error = 0.0;  // the largest interval error of this pass's solution
  double cost = 0.0;
  int iterations = 0;
  double wall_s = 0.0;  // the NLP's wall time and the error estimate's
  std::string termination;
};

struct MeshRefinementSummary {
  bool converged = false;  // every interval of the last pass within the tolerance
  std::string reason;      // why not, when not
  double tolerance = 0.0;
  std::vector<MeshPass> passes;
};

struct RefinedSolution {
  DirectSolution solution;  // the last pass's
  MeshRefinementSummary mesh;
};

// The local error of each interval of `solution` (N - 1 values), as above.
// The control on an interval is the one the solution means there (linear
// between its nodes, or held). Throws SolverError when CVODES fails on one.
std::vector<double> interval_errors(std::shared_ptr<const Ocp> ocp, const DirectSolution& solution);

// Every interval whose error exceeds `tolerance` cut into
// ceil((error / tolerance)^(1 / order)) equal pieces, at least 2 and at most
// `max_pieces`; `orders` are the intervals' local error orders in h (3 for the
// trapezoid on a smooth interval; 1 across a jump of the control).
std::vector<double> refined_mesh(const std::vector<double>& mesh, const std::vector<double>& errors,
                                 const std::vector<double>& orders, double tolerance,
                                 int max_pieces);

// Collocation with refinement, from options.nodes uniform nodes (or
// options.mesh) and `guess` (nullptr: the problem's default start). Each pass
// starts from the previous pass's solution. The trapezoid with node-wise
// controls only (the scheme whose error the estimate bounds; InputError otherwise).
RefinedSolution solve_collocation_refined(std::shared_ptr<const Ocp> ocp,
                                          const DirectOptions& options,
                                          const MeshRefinementOptions& refinement,
                                          const InitialGuess* guess = nullptr);

}  // namespace statlin
