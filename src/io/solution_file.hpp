#pragma once
// solution.json and trajectory.csv for a solved OCP (docs/file-formats.md):
// writing them from a solution and its checks, reading them back.
#include <nlohmann/json.hpp>
#include <string>

#include "diagnostics/solution_checks.hpp"
#include "ocp/ocp.hpp"
#include "solution/solution.hpp"

namespace statlin {

nlohmann::json solution_json(const Ocp& ocp, const DirectSolution& solution,
                             const SolutionChecks& checks, const std::string& problem,
                             const nlohmann::json& config, const std::string& config_toml);

// The cost split as solution.json writes it (docs/file-formats.md).
nlohmann::json cost_json(const CostSplit& cost);
// The solver's summary as solution.json writes it ("summary").
nlohmann::json summary_json(const NlpSummary& summary);

std::string solution_trajectory_csv(const Ocp& ocp, const DirectSolution& solution);

StoredSolution read_solution(const std::string& path);

}  // namespace statlin
