#pragma once
// What `solve`, `compare` and `continue` write for one solution: DIR/solution.json
// and DIR/trajectory.csv (docs/file-formats.md), each written atomically; and
// the starts a stored solution gives each method.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "direct/collocation.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "shooting/indirect_solver.hpp"
#include "studies/solve.hpp"

namespace statlin {

// The `indirect` block of solution.json: how the shooting started, its
// unknowns and residual, the Newton record and the maximum condition checked
// on the extremal.
nlohmann::json indirect_block(std::shared_ptr<const Ocp> ocp, const IndirectSolution& solution,
                              const std::string& initialisation, int arcs);

// A stored solution as a start for `problem` (its name) on `ocp`: InputError
// naming `path` when it belongs to another problem or its dimensions differ;
// the guess's controls imported to the solver's form.
InitialGuess start_guess(const StoredSolution& stored, const std::string& problem, const Ocp& ocp,
                         const std::string& path);

// The start `solve --init` reads from the solution.json of `solution`
// written for `writer`, to the bit, without the file: the nodes through
// t = s tf and back, the controls through their exported form (for a relaxed
// solution its dominant control, u_a where alpha >= 1/2, else u_b) imported
// by `reader`. A chain of solves started from these is the `solve --init`
// chain a user runs by hand, and reaches the same minima (which local minimum
// a solve reaches depends on rounding-level differences of its start).
InitialGuess start_as_read_back(const Ocp& writer, const Ocp& reader,
                                const DirectSolution& solution);

// The collocation scheme: `flag` (--scheme) when given, else the config's
// `scheme` key when the problem declares one (the feedback problems hold the
// control on each interval), else the trapezoid. InputError naming the flag or
// the key for an unknown name.
Scheme collocation_scheme(const Config& config, const std::string& flag);

// Where the indirect method starts from a stored solution (u: its controls in
// the solver's form): costate0, tf and the trajectory, and the shooting
// unknowns themselves when the file is an indirect solution with `arcs` arcs.
IndirectGuess indirect_guess(const StoredSolution& stored, const Eigen::MatrixXd& u,
                             const std::string& path, int arcs);

// Writes both files into `dir` (created if needed) and returns solution.json's
// content; `extra` (an object) adds top-level blocks, e.g. `chattering`.
nlohmann::json write_solution_files(const std::filesystem::path& dir,
                                    const ProblemInstance& problem, const DirectSolution& solution,
                                    const nlohmann::json& indirect = nullptr,
                                    const nlohmann::json& extra = nullptr);

// The files of a solve (studies/solve.hpp): the indirect block when the
// indirect method ran, the `chattering` block of a relaxed solve.
nlohmann::json write_solution_files(const std::filesystem::path& dir,
                                    const ProblemInstance& problem, const Solution& solution);

// A relaxed solve's `chattering` block (null when there was no check).
nlohmann::json chattering_json(const Solution& solution);
// The refinement's passes, as solution.json's `mesh` (docs/file-formats.md).
nlohmann::json mesh_json(const MeshRefinementSummary& mesh);
// solution.json's `strategy` block: the stages of solve_with_strategy.
nlohmann::json strategy_json(const StrategySummary& strategy);

}  // namespace statlin
