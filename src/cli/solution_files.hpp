#pragma once
// What `solve` and `continue` write for one solution: DIR/solution.json and
// DIR/trajectory.csv (DESIGN.md §4), each written atomically.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "direct/collocation.hpp"
#include "registry.hpp"
#include "shooting/indirect_solver.hpp"

namespace statlin::cli {

// The `indirect` block of solution.json: how the shooting started, its
// unknowns and residual, the Newton record and the maximum condition checked
// on the extremal.
nlohmann::json indirect_block(std::shared_ptr<const Ocp> ocp, const IndirectSolution& solution,
                              const std::string& initialisation, int arcs);

// Writes both files into `dir` (created if needed) and returns solution.json's content.
nlohmann::json write_solution_files(const std::filesystem::path& dir,
                                    const ProblemInstance& problem, const DirectSolution& solution,
                                    const nlohmann::json& indirect = nullptr);

}  // namespace statlin::cli
