#pragma once
// A plan flown: the SL moments integrated by CVODES under a control law, and
// the true SDE sampled by Euler-Maruyama under the same law (Monte Carlo),
// compared with them (paper Fig. 5). simulate() takes a law (e.g. a control
// file); monte_carlo() takes a stored solution and applies its exported law.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "integrators/control_law.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "ocp/ocp.hpp"
#include "problems/registry.hpp"

namespace statlin {

struct Simulation {
  Trajectory sl;  // the SL moments at options.outputs uniform times
  // With options.samples > 0: the Monte Carlo and its comparison with `sl`.
  std::optional<MonteCarloResult> mc;
  std::optional<MomentErrors> errors;
};

// `ocp` in the form `law` is written in (the exported form for a control
// file). options.samples = 0: the moments only.
Simulation simulate(std::shared_ptr<const Ocp> ocp, const ControlLaw& law, double tf,
                    const MonteCarloOptions& options);

// DIR/trajectory.csv and, with a Monte Carlo, DIR/mc.json (with the effective
// config) and DIR/mc_errors.csv.
void write_simulation_files(const std::filesystem::path& dir, const ProblemInstance& problem,
                            const Simulation& simulation);

// The Monte Carlo check of a stored solution: its law (exported_law: the
// solver's interpolation) on the true SDE, beside the SL re-integrated by
// CVODES (rtol = atol = 1e-10) under the same law. InputError for a relaxed
// solution or one whose dimensions differ from its config's problem.
struct MonteCarloStudy {
  ProblemInstance problem;  // in the exported form
  MonteCarloResult result;
  Trajectory sl;
  MomentErrors errors;
  nlohmann::json json;  // mc.json
};
MonteCarloStudy monte_carlo(const std::string& solution_path, const MonteCarloOptions& options);

// DIR/mc.json, DIR/mc_errors.csv and, with paths recorded, DIR/samples.csv.
void write_monte_carlo_files(const std::filesystem::path& dir, const MonteCarloStudy& study);

}  // namespace statlin
