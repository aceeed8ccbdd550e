#include "studies/simulate.hpp"

#include "core/errors.hpp"
#include "io/atomic_file.hpp"
#include "io/outputs.hpp"
#include "io/solution_file.hpp"

namespace statlin {

Simulation simulate(std::shared_ptr<const Ocp> ocp, const ControlLaw& law, double tf,
                    const MonteCarloOptions& options) {
  Simulation s;
  CvodesIntegrator integrator(ocp, IntegratorOptions{});
  s.sl = integrator.integrate(ocp->initial_state(), tf, law, uniform_grid(options.outputs));
  if (options.samples > 0) {
    s.mc = run_monte_carlo(*ocp, tf, law, options);
    s.errors = compare_moments(*ocp, *s.mc, s.sl);
  }
  return s;
}

void write_simulation_files(const std::filesystem::path& dir, const ProblemInstance& problem,
                            const Simulation& simulation) {
  const Ocp& ocp = *problem.ocp;
  std::string mc_json_text, mc_errors_text;
  if (simulation.mc) {
    nlohmann::json j = mc_json(ocp, *simulation.mc, *simulation.errors, simulation.sl);
    j["config"] = problem.config.to_json();
    mc_json_text = j.dump(2) + "\n";
    mc_errors_text = mc_errors_csv(ocp, *simulation.mc, *simulation.errors);
  }
  ensure_directory(dir.string());
  std::vector<std::pair<std::string, std::string>> files{
      {(dir / "trajectory.csv").string(), trajectory_csv(ocp, simulation.sl)}};
  if (simulation.mc) {
    files.emplace_back((dir / "mc.json").string(), mc_json_text);
    files.emplace_back((dir / "mc_errors.csv").string(), mc_errors_text);
  }
  write_files_atomically(files);
}

MonteCarloStudy monte_carlo(const std::string& solution_path, const MonteCarloOptions& options) {
  const StoredSolution stored = read_solution(solution_path);
  if (stored.relaxed)
    throw InputError(solution_path +
                     ": a relaxed solution (solve --relaxed): its law chatters between two "
                     "controls, which the Monte Carlo does not sample (its `chattering` block "
                     "has the check on the original problem)");
  const ProblemInstance solver_form = load_problem_from_toml(stored.config_toml, solution_path);
  MonteCarloStudy f{in_exported_form(solver_form), {}, {}, {}, {}};
  const Ocp& ocp = *f.problem.ocp;
  if (stored.law.nu() != ocp.nu()) throw InputError(solution_path + ": control dimension differs");
  if (stored.guess.z.rows() != ocp.nz())
    throw InputError(solution_path + ": state dimension differs");
  const ControlLaw law = exported_law(*solver_form.ocp, stored);
  f.result = run_monte_carlo(ocp, stored.tf, law, options);
  IntegratorOptions iopt;
  iopt.rtol = 1e-10;
  iopt.atol = 1e-10;
  CvodesIntegrator integrator(f.problem.ocp, iopt);
  f.sl = integrator.integrate(ocp.initial_state(), stored.tf, law, uniform_grid(options.outputs));
  f.errors = compare_moments(ocp, f.result, f.sl);
  f.json = mc_json(ocp, f.result, f.errors, f.sl);
  f.json["solution"] = solution_path;
  return f;
}

void write_monte_carlo_files(const std::filesystem::path& dir, const MonteCarloStudy& study) {
  const Ocp& ocp = *study.problem.ocp;
  ensure_directory(dir.string());
  std::vector<std::pair<std::string, std::string>> files{
      {(dir / "mc.json").string(), study.json.dump(2) + "\n"},
      {(dir / "mc_errors.csv").string(), mc_errors_csv(ocp, study.result, study.errors)}};
  if (!study.result.path_states.empty())
    files.emplace_back((dir / "samples.csv").string(), samples_csv(ocp, study.result));
  write_files_atomically(files);
}

}  // namespace statlin
