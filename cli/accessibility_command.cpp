// `statlin accessibility CONFIG`: the accessibility rank test of the paper's
// §4.2 (src/diagnostics/accessibility.hpp), as a JSON report on stdout.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "core/errors.hpp"
#include "diagnostics/accessibility.hpp"
#include "problems/registry.hpp"

namespace statlin::cli {

Action add_accessibility_command(CLI::App& app) {
  struct Args {
    std::string config;
    AccessibilityOptions options;
    long long seed = 1;  // signed, so that a negative seed is an error rather than a wrap-around
    std::vector<std::string> overrides;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "accessibility",
      "rank of the SL accessibility condition (paper eq. suffcondition2) at random points; JSON");
  cmd->add_option("config", a->config, "built-in problem name or TOML file")->required();
  cmd->add_option("--points", a->options.points, "random points m (default 8)");
  cmd->add_option("--depth", a->options.depth,
                  "Lie brackets nested up to this depth, 0..4 (default 3)");
  cmd->add_option("--controls", a->options.controls, "sampled controls (default 0: 2 nu + 2)");
  cmd->add_option("--seed", a->seed, "seed of the controls and points (default 1)");
  cmd->add_option("--rank-tol", a->options.rank_tolerance,
                  "sigma_i counts when sigma_i > tol * sigma_1 (default 1e-8)");
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  return [a] {
    if (a->seed < 0) throw InputError("--seed must not be negative");
    AccessibilityOptions options = a->options;
    options.seed = static_cast<std::uint64_t>(a->seed);
    const ProblemInstance problem = load_problem(a->config, a->overrides);
    if (!problem.entry.accessibility)
      throw InputError("problem '" + problem.entry.name + "' has no accessibility model");
    const AccessibilityProblem acc = problem.entry.accessibility(problem.config);
    const AccessibilityReport report = accessibility_report(*acc.fields, acc.sampling, options);
    std::cout << accessibility_json(report, problem.entry.name).dump(2) << "\n";
    return 0;
  };
}

}  // namespace statlin::cli
