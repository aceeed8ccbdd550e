#include "studies/solution_files.hpp"

#include <fstream>

#include "core/errors.hpp"
#include "io/atomic_file.hpp"
#include "io/outputs.hpp"
#include "io/solution_file.hpp"
#include "ocp/relaxed_ocp.hpp"
#include "shooting/maximum_condition.hpp"

namespace statlin {

nlohmann::json indirect_block(std::shared_ptr<const Ocp> ocp, const IndirectSolution& is,
                              const std::string& initialisation, int arcs) {
  nlohmann::json maximum = nullptr;
  if (!is.extremal.s.empty()) {
    const MaximumConditionCheck mc = check_maximum_condition(Hamiltonian(ocp), is.extremal);
    maximum = {{"worst_gap", mc.worst_gap},
               {"worst_relative_gap", mc.worst_relative_gap},
               {"worst_t", mc.worst_t},
               {"nodes", mc.nodes},
               {"samples_per_node", mc.samples_per_node},
               {"meaning",
                "max over nodes and sampled admissible v of H~(v) - H~(u*); <= 0 at a maximum"}};
  }
  return {{"initialisation", initialisation},
          {"arcs", arcs},
          {"unknowns", is.unknown_names},
          {"unknown_values", to_json_array(is.unknowns)},
          {"equations", is.equation_names},
          {"shooting_residual", to_json_array(is.residual)},
          {"residual_history", is.summary.residual_history},
          {"newton_iterations", is.summary.iterations},
          {"kinsol_runs", is.summary.kinsol_runs},
          {"jacobian_evaluations", is.summary.jacobian_evaluations},
          {"recoverable_failures", is.summary.recoverable_failures},
          {"scaled_residual", is.summary.scaled_residual},
          {"worst_equation", is.summary.worst_equation_name},
          {"report", is.summary.report()},
          {"switch_times", is.extremal.switch_t},
          {"maximum_condition", maximum}};
}

// io/solution_file.cpp writes t = s tf and read_solution divides by tf.
InitialGuess start_as_read_back(const Ocp& writer, const Ocp& reader, const DirectSolution& s) {
  InitialGuess g;
  g.tf = s.tf;
  g.z = s.z;
  g.control_interpolation = s.control_interpolation;
  const std::size_t N = s.s.size();
  g.s.resize(N);
  for (std::size_t k = 0; k < N; ++k) g.s[k] = s.s[k] * s.tf / s.tf;
  g.s.front() = 0.0;
  g.s.back() = 1.0;
  Eigen::MatrixXd u = writer.export_controls(s.z, s.u);
  if (dynamic_cast<const RelaxedOcp*>(&writer) != nullptr) {
    const Eigen::Index n = u.rows() / 2;
    Eigen::MatrixXd dominant(n, u.cols());
    for (Eigen::Index k = 0; k < u.cols(); ++k)
      dominant.col(k) = u.col(k).segment(u(2 * n, k) >= 0.5 ? 0 : n, n);
    u = std::move(dominant);
  }
  g.u = reader.import_controls(g.z, u);
  return g;
}

Scheme collocation_scheme(const Config& config, const std::string& flag) {
  if (!flag.empty()) {
    if (const auto scheme = scheme_from_name(flag)) return *scheme;
    throw InputError(std::string("--scheme must be ") + kSchemeNames);
  }
  if (!config.has("scheme")) return Scheme::trapezoidal;
  const std::string name = config.string("scheme");
  if (const auto scheme = scheme_from_name(name)) return *scheme;
  throw InputError("scheme: '" + name + "' is not " + kSchemeNames);
}

InitialGuess start_guess(const StoredSolution& stored, const std::string& problem, const Ocp& ocp,
                         const std::string& path) {
  if (stored.problem != problem)
    throw InputError(path + ": a solution of '" + stored.problem + "', not '" + problem + "'");
  if (stored.guess.z.rows() != ocp.nz() || stored.guess.u.rows() != ocp.nu())
    throw InputError(path + ": state or control dimension differs from the problem");
  InitialGuess guess = stored.guess;
  guess.u = ocp.import_controls(guess.z, guess.u);
  return guess;
}

IndirectGuess indirect_guess(const StoredSolution& stored, const Eigen::MatrixXd& u,
                             const std::string& path, int arcs) {
  IndirectGuess g;
  g.costate0 = stored.costate0;
  g.tf = stored.tf;
  g.s = stored.guess.s;
  g.z = stored.guess.z;
  g.u = u;
  g.costate = stored.costate;
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object() || !j.contains("indirect")) return g;
  const nlohmann::json& ind = j["indirect"];
  try {
    if (ind.is_object() && ind.contains("unknown_values") && ind.value("arcs", 0) == arcs) {
      const auto v = ind.at("unknown_values").get<std::vector<double>>();
      g.unknowns = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
      if (!g.unknowns.allFinite())
        throw InputError(path + ": indirect.unknown_values has a non-finite entry");
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path + ": malformed key indirect (" + std::string(e.what()) + ")");
  }
  return g;
}

nlohmann::json strategy_json(const StrategySummary& strategy) {
  nlohmann::json stages = nlohmann::json::array();
  for (const StrategyStage& st : strategy.stages) {
    nlohmann::json j = {{"name", st.name},
                        {"nodes", st.nodes},
                        {"converged", st.converged},
                        {"termination", st.termination},
                        {"cost", st.cost},
                        {"tf", st.tf},
                        {"iterations", st.iterations},
                        {"wall_s", st.wall_s},
                        {"function_eval_s", st.eval_s},
                        {"ipopt_s", st.ipopt_s}};
    if (st.replaced_nodes >= 0) {
      j["replaced_nodes"] = st.replaced_nodes;
      j["largest_gain"] = st.largest_gain;
    }
    stages.push_back(j);
  }
  return {{"strategy", strategy.strategy},
          {"kept", strategy.kept},
          {"ended", strategy.ended},
          {"wall_s", strategy.wall_s},
          {"stages", stages}};
}

nlohmann::json write_solution_files(const std::filesystem::path& dir,
                                    const ProblemInstance& problem, const DirectSolution& solution,
                                    const nlohmann::json& indirect, const nlohmann::json& extra) {
  if (solution.s.size() < 2) {
    // Nothing to sample (an indirect solve whose final extremal could not be
    // integrated): the diagnostics still go to solution.json, without a
    // trajectory, and the run reports that it did not converge.
    nlohmann::json j = {{"problem", problem.entry.name},
                        {"method", solution.method},
                        {"converged", false},
                        {"tf", solution.tf},
                        {"costate0", to_json_array(solution.costate0)},
                        {"summary",
                         {{"solver", solution.summary.solver},
                          {"termination", solution.summary.termination},
                          {"iterations", solution.summary.iterations},
                          {"wall_s", solution.summary.wall_s}}},
                        {"error", "no trajectory: the solution could not be sampled"},
                        {"config", problem.config.to_json()},
                        {"config_toml", problem.config.to_toml()}};
    if (!indirect.is_null()) j["indirect"] = indirect;
    ensure_directory(dir.string());
    write_file_atomically((dir / "solution.json").string(), j.dump(2) + "\n");
    std::error_code ec;
    std::filesystem::remove(dir / "trajectory.csv", ec);  // not one from an earlier run
    return j;
  }
  const SolutionChecks checks = check_solution(problem.ocp, solution);
  nlohmann::json j = solution_json(*problem.ocp, solution, checks, problem.entry.name,
                                   problem.config.to_json(), problem.config.to_toml());
  if (!indirect.is_null()) j["indirect"] = indirect;
  if (extra.is_object())
    for (const auto& [key, value] : extra.items()) j[key] = value;
  ensure_directory(dir.string());
  write_files_atomically(
      {{(dir / "solution.json").string(), j.dump(2) + "\n"},
       {(dir / "trajectory.csv").string(), solution_trajectory_csv(*problem.ocp, solution)}});
  return j;
}

nlohmann::json chattering_json(const Solution& solution) {
  if (!solution.chattering_error.empty()) return {{"error", solution.chattering_error}};
  if (!solution.chattering) return nullptr;
  const ChatteringCheck& c = *solution.chattering;
  return {{"pieces", c.pieces},
          {"switches", c.switches},
          {"mixed_intervals", c.mixed_intervals},
          {"cost", cost_json(c.cost)},
          {"final_mean", to_json_array(c.final_mean)},
          {"target_miss", c.target_miss}};
}

nlohmann::json mesh_json(const MeshRefinementSummary& mesh) {
  nlohmann::json passes = nlohmann::json::array();
  for (const MeshPass& p : mesh.passes)
    passes.push_back({{"nodes", p.nodes},
                      {"max_interval_error", p.max_error},
                      {"cost", p.cost},
                      {"iterations", p.iterations},
                      {"wall_s", p.wall_s},
                      {"termination", p.termination}});
  return {{"tolerance", mesh.tolerance},
          {"converged", mesh.converged},
          {"reason", mesh.reason},
          {"passes", passes}};
}

nlohmann::json write_solution_files(const std::filesystem::path& dir,
                                    const ProblemInstance& problem, const Solution& solution) {
  ProblemInstance solved = problem;
  solved.ocp = solution.ocp;
  const nlohmann::json indirect =
      solution.indirect
          ? indirect_block(solution.ocp, *solution.indirect, solution.initialisation, solution.arcs)
          : nlohmann::json();
  nlohmann::json extra;
  if (const nlohmann::json c = chattering_json(solution); !c.is_null()) extra["chattering"] = c;
  if (const auto& m = solution.mesh) extra["mesh"] = mesh_json(*m);
  if (const auto& st = solution.strategy) extra["strategy"] = strategy_json(*st);
  return write_solution_files(dir, solved, solution.solution, indirect, extra);
}

}  // namespace statlin
