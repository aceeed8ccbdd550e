#include "cli/commands.hpp"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

#include "core/errors.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/outputs.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "registry.hpp"

namespace statlin::cli {

namespace {

// A control file: header t,<control columns>, strictly increasing t from 0.
// Returns the piecewise-linear law on normalised time and tf.
std::pair<ControlLaw, double> read_control_file(const std::string& path, const Ocp& ocp) {
  const CsvTable table = read_csv(path);
  const auto expected = ocp.control_column_names();
  std::string want = "t";
  for (const auto& c : expected) want += "," + c;
  bool ok = table.header.size() == expected.size() + 1 && table.header[0] == "t";
  for (std::size_t i = 0; ok && i < expected.size(); ++i) ok = table.header[i + 1] == expected[i];
  if (!ok) throw InputError(path + ": header must be '" + want + "'");
  if (table.rows.size() < 2) throw InputError(path + ": needs at least two rows");
  const std::size_t K = table.rows.size();
  if (std::abs(table.rows[0][0]) > 0.0) throw InputError(path + ": the first time must be 0");
  for (std::size_t k = 1; k < K; ++k)
    if (!(table.rows[k][0] > table.rows[k - 1][0]))
      throw InputError(path + ":" + std::to_string(k + 2) + ": time grid is not increasing");
  const double tf = table.rows.back()[0];
  ControlLaw law;
  law.interpolation = Interpolation::piecewise_linear;
  law.values.resize(ocp.nu(), static_cast<Eigen::Index>(K));
  for (std::size_t k = 0; k < K; ++k) {
    law.knots.push_back(table.rows[k][0] / tf);
    for (int i = 0; i < ocp.nu(); ++i) law.values(i, static_cast<Eigen::Index>(k)) = table.rows[k][i + 1];
  }
  law.knots.back() = 1.0;
  return {law, tf};
}

}  // namespace

Action add_problems_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("problems", "list the built-in problems, their configs and continuable keys");
  auto name = std::make_shared<std::string>();
  cmd->add_option("name", *name, "print this problem's default config (TOML)");
  return [name] {
    if (!name->empty()) {
      std::cout << find_problem(*name).default_config;
      return 0;
    }
    for (const auto& e : problem_registry()) {
      std::cout << e.name << "\n  " << e.summary << "\n  continuable:";
      for (const auto& k : e.continuable) std::cout << " " << k;
      const Config c = Config::from_toml(e.default_config, e.name);
      std::cout << "\n  config keys:";
      for (const auto& k : c.keys()) std::cout << " " << k;
      std::cout << "\n  default config: statlin problems " << e.name << "\n";
    }
    return 0;
  };
}

Action add_simulate_command(CLI::App& app) {
  struct Args {
    std::string config, control, out;
    long samples = 0;
    std::uint64_t seed = 1;
    int threads = 1, steps = 10000, outputs = 201;
    std::vector<std::string> overrides;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "simulate", "integrate the SL moments under a control file, optionally with Monte Carlo");
  cmd->add_option("config", a->config, "built-in problem name or TOML file")->required();
  cmd->add_option("--control", a->control, "CSV with header t,<control names>")->required();
  cmd->add_option("--samples", a->samples, "Monte Carlo samples (0: none)");
  cmd->add_option("--seed", a->seed, "Monte Carlo seed");
  cmd->add_option("--threads", a->threads, "Monte Carlo threads");
  cmd->add_option("--steps", a->steps, "Euler-Maruyama steps on [0, tf]");
  cmd->add_option("--outputs", a->outputs, "output times (uniform in t)");
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  cmd->add_option("--out", a->out, "output directory")->required();
  return [a] {
    // Everything is validated before the output directory is touched.
    if (a->samples < 0) throw InputError("--samples must not be negative");
    if (a->samples == 1) throw InputError("--samples must be at least 2");
    if (a->threads < 1) throw InputError("--threads must be at least 1");
    if (a->outputs < 2) throw InputError("--outputs must be at least 2");
    if (a->steps < 1 || a->steps % (a->outputs - 1) != 0)
      throw InputError("--steps must be a positive multiple of --outputs minus 1");
    ProblemInstance problem = load_problem(a->config, a->overrides);
    const Ocp& ocp = *problem.ocp;
    auto [law, tf] = read_control_file(a->control, ocp);

    CvodesIntegrator integrator(problem.ocp, IntegratorOptions{});
    const Trajectory sl =
        integrator.integrate(ocp.initial_state(), tf, law, uniform_grid(a->outputs));
    std::string mc_json_text, mc_errors_text;
    if (a->samples > 0) {
      MonteCarloOptions options;
      options.samples = a->samples;
      options.seed = a->seed;
      options.threads = a->threads;
      options.steps = a->steps;
      options.outputs = a->outputs;
      const MonteCarloResult mc = run_monte_carlo(ocp, tf, law, options);
      const MomentErrors errors = compare_moments(ocp, mc, sl);
      nlohmann::json j = mc_json(ocp, mc, errors, sl);
      j["config"] = problem.config.to_json();
      mc_json_text = j.dump(2) + "\n";
      mc_errors_text = mc_errors_csv(ocp, mc, errors);
      std::cout << "state     SL std        MC std (95% CI)\n";
      const Eigen::VectorXd sl_std = ocp.covariance(sl.z.col(sl.z.cols() - 1).data())
                                         .diagonal().cwiseMax(0.0).cwiseSqrt();
      for (int i = 0; i < ocp.nx(); ++i)
        std::printf("%-8s %12.5g  %12.5g +- %.2g\n", ocp.data().state_names[i].c_str(), sl_std(i),
                    mc.final_std(i), mc.final_std_ci(i));
      std::printf("max relative error of the SL mean %.3g, covariance %.3g (%ld samples, %.2f s)\n",
                  errors.max_rel_err_mean, errors.max_rel_err_cov, a->samples, mc.wall_s);
    }
    ensure_directory(a->out);
    const std::filesystem::path dir(a->out);
    write_file_atomically((dir / "trajectory.csv").string(), trajectory_csv(ocp, sl));
    if (a->samples > 0) {
      write_file_atomically((dir / "mc.json").string(), mc_json_text);
      write_file_atomically((dir / "mc_errors.csv").string(), mc_errors_text);
    }
    return 0;
  };
}

}  // namespace statlin::cli
