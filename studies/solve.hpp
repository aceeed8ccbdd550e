#pragma once
// One entry point for every method: solve(ocp, options, start) chooses the
// transcription or the indirect method from the options, starts it from what
// `start` holds, and returns the solution in the one shape every method
// writes (solution.json, trajectory.csv). The command line's `solve`,
// `compare` and the benchmarks call it.
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "direct/collocation.hpp"
#include "direct/mesh_refinement.hpp"
#include "direct/multiple_shooting.hpp"
#include "direct/relaxation.hpp"
#include "ocp/ocp.hpp"
#include "shooting/indirect_solver.hpp"
#include "solution/solution.hpp"

namespace statlin {

enum class Method { direct, indirect, multiple_shooting, single_shooting };

// "direct" | "indirect" | "multiple-shooting" | "single-shooting"; nullopt otherwise.
std::optional<Method> method_from_name(const std::string& name);
std::string method_name(Method method);
inline constexpr const char* kMethodNames = "direct, indirect, multiple-shooting, single-shooting";

struct SolveOptions {
  Method method = Method::direct;
  // Collocation. Its `nodes` is also the grid of the shooting transcriptions
  // (nodes - 1 intervals) and of the collocation that starts the indirect
  // method when `start` has no costate; its `ipopt` and `threads` are handed
  // to multiple shooting.
  DirectOptions direct;
  // Multiple shooting: the Lagrangian Hessian by differences of the exact
  // sensitivity gradient (MultipleShootingOptions::difference_hessian).
  bool difference_hessian = false;
  // The indirect method (its arcs, threads and wall-time limit).
  IndirectOptions indirect;
  // Single shooting (NLopt SLSQP): tolerance; the evaluation limit is
  // direct.ipopt.max_iter.
  double single_shooting_tol = 1e-10;
  // Collocation of the relaxed problem (controls (u_a, u_b, alpha)) with the
  // control held on each interval; the converged law is checked as a
  // chattering control with this many blocks per interval.
  bool relaxed = false;
  int chattering_pieces = 8;
  // Collocation with error-controlled mesh refinement from direct.nodes
  // uniform nodes (direct/mesh_refinement.hpp); none: the fixed mesh.
  std::optional<MeshRefinementOptions> refinement;
};

// Where a solve starts. Empty: the problem's own guess (the indirect method:
// a collocation on direct.nodes nodes, whose multipliers give the costate).
struct SolveStart {
  std::optional<InitialGuess> guess;      // the direct methods' start (solver form)
  std::optional<IndirectGuess> indirect;  // the indirect method's start
  std::string origin;                     // recorded as the indirect block's `initialisation`
};

// One solve of a strategy (studies/strategy.hpp), as solution.json's
// `strategy` block records it.
struct StrategyStage {
  std::string
      name;  // "coarse", "fine", "relaxed-1", "escape-coarse-1", "escape-1", "needle-1", ...
  int nodes = 0;
  bool converged = false;
  std::string termination;
  double cost = 0.0, tf = 0.0;
  int iterations = 0;
  double wall_s = 0.0;  // the stage's, all of it
  // Of which in the NLP's function and derivative evaluations (statlin's) and
  // in IPOPT itself (MUMPS' factorizations, mostly); the rest is the
  // stage's own work (the needle stage's check of the maximum condition).
  double eval_s = 0.0, ipopt_s = 0.0;
  int replaced_nodes = -1;    // needle stages: nodes whose control the maximiser of H replaced
  double largest_gain = 0.0;  // needle stages: the largest gain of H among them
};

struct StrategySummary {
  std::string strategy;  // plain | refine | global
  std::vector<StrategyStage> stages;
  std::string kept;     // the stage whose solution is the answer
  std::string ended;    // why the strategy stopped where it did
  double wall_s = 0.0;  // all its stages
};

struct Solution {
  std::shared_ptr<const Ocp> ocp;  // the problem solved (the relaxed one with options.relaxed)
  Method method = Method::direct;
  DirectSolution solution;  // on its nodes, whatever the method
  std::optional<IndirectSolution> indirect;
  std::string initialisation;  // indirect: where the shooting started
  int arcs = 1;                // indirect: shooting arcs
  std::optional<ChatteringCheck> chattering;
  std::optional<MeshRefinementSummary> mesh;  // the refinement's passes, when refined
  std::optional<StrategySummary> strategy;    // solve_with_strategy's stages
  std::string chattering_error;  // the relaxed law's check failed (the solution stands)
  bool converged() const { return solution.summary.converged; }
};

// InputError naming the option that is out of range or excludes another
// (the flag's spelling, as the command line reports it).
void validate(const SolveOptions& options);

// validate(options), then the solve. SolverError when the
// collocation that starts the indirect method does not converge. A method
// that does not converge returns its last iterate with converged() false.
Solution solve(std::shared_ptr<const Ocp> ocp, const SolveOptions& options,
               const SolveStart& start = {});

}  // namespace statlin
