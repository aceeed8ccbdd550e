// `statlin compare`: every method on one problem, side by side
// (studies/compare.hpp). Each method's files go to DIR/<method>/;
// DIR/compare.json and DIR/compare.csv hold the comparison.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "cli/commands.hpp"
#include "core/errors.hpp"
#include "io/atomic_file.hpp"
#include "problems/registry.hpp"
#include "studies/compare.hpp"
#include "studies/solution_files.hpp"

namespace statlin::cli {

namespace {

struct CompareArgs {
  std::string config, out;
  std::vector<std::string> methods{"direct", "multiple-shooting", "indirect"}, overrides;
  int nodes = 0, intervals = 40, arcs = 1, threads = 1;
  double max_wall = 600.0;
};

CompareOptions compare_options(const CompareArgs& a, const Config& config) {
  CompareOptions o;
  o.methods.clear();
  for (const auto& m : a.methods) {
    const auto method = method_from_name(m);
    if (!method)
      throw InputError("--methods: '" + m + "' is not direct, multiple-shooting or indirect");
    o.methods.push_back(*method);
  }
  o.nodes = a.nodes > 0 ? a.nodes : static_cast<int>(config.integer("nodes"));
  o.scheme = collocation_scheme(config, "");
  o.intervals = a.intervals;
  o.arcs = a.arcs;
  o.threads = a.threads;
  o.max_wall_s = a.max_wall;
  validate(o);
  return o;
}

void print_comparison(const CompareSummary& summary) {
  std::printf("%-18s %-5s %12s %16s %10s %10s %12s\n", "method", "conv", "tf (s)", "cost", "iters",
              "wall (s)", "mean gap");
  for (const auto& r : summary.rows) {
    const DirectSolution& s = r.solution.solution;
    std::printf("%-18s %-5s %12.6g %16.10g %10d %10.3g %12.3g\n", method_name(r.method).c_str(),
                s.summary.converged ? "yes" : "no", s.tf, s.cost.total, s.summary.iterations,
                s.summary.wall_s, r.mean_gap_direct);
  }
}

}  // namespace

Action add_compare_command(CLI::App& app) {
  auto a = std::make_shared<CompareArgs>();
  auto* cmd = app.add_subcommand("compare", "all methods on one problem, side by side");
  cmd->add_option("config", a->config, "built-in problem name or TOML file")->required();
  cmd->add_option("--methods", a->methods,
                  "any of direct multiple-shooting indirect (direct always runs first)");
  cmd->add_option("--nodes", a->nodes, "collocation nodes (default: the config's `nodes`)");
  cmd->add_option("--intervals", a->intervals, "multiple-shooting intervals");
  cmd->add_option("--arcs", a->arcs, "indirect: shooting arcs");
  cmd->add_option("--max-wall", a->max_wall, "time limit of each method, s");
  cmd->add_option("--threads", a->threads,
                  "threads of each method (collocation: NLP evaluation; multiple shooting: "
                  "intervals; indirect: arcs); the same numbers for any count");
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  cmd->add_option("--out", a->out, "output directory")->required();
  return [a] {
    const ProblemInstance problem = load_problem(a->config, a->overrides);
    const CompareOptions options = compare_options(*a, problem.config);
    const std::filesystem::path dir(a->out);
    ensure_directory(a->out);
    const CompareSummary summary = compare(problem.ocp, options);
    for (const auto& why : summary.skipped) std::cerr << "statlin: compare: " << why << "\n";
    write_compare_files(dir, problem, options, summary);
    print_comparison(summary);
    if (!summary.all_converged()) {
      std::cerr << "statlin: compare: not every method converged; see " << (dir / "compare.json")
                << "\n";
      return 1;
    }
    return 0;
  };
}

}  // namespace statlin::cli
