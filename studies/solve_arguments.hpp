#pragma once
// The arguments of `statlin solve` and `statlin mc` as values, and what they
// mean: the command line fills them from its flags, the Python module from
// its keyword arguments, and both go through the same checks, with the same
// messages (each names the flag: "--max-iter, --max-wall and --tol must be
// positive").
#include <optional>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "core/errors.hpp"
#include "montecarlo/monte_carlo.hpp"
#include "problems/registry.hpp"
#include "studies/solve.hpp"
#include "studies/strategy.hpp"

namespace statlin {

struct SolveArguments {
  std::string method = "direct", scheme, init;
  // arcs 0: the config's `arcs` (the indirect method's shooting arcs), else 1.
  int nodes = 0, max_iter = 3000, print_level = 0, arcs = 0, threads = 1;
  double max_wall = 600.0, tol = 1e-8;
  bool lbfgs = false, no_scaling = false, relaxed = false, fd_hessian = false;
  int chattering_pieces = 8, lbfgs_history = 6;
  // --mesh-tol: refine from --nodes (or the config's) coarse uniform nodes
  // until every interval's error is below it; none: a fixed mesh.
  std::optional<double> mesh_tol;
  int max_nodes = 2000;
  std::vector<std::string> ipopt_options;
  // --strategy (studies/strategy.hpp); empty: refine with --mesh-tol, plain
  // with --nodes, --init, --relaxed or a method other than direct, else the
  // config's `strategy` key (plain without one).
  std::string strategy;
  int coarse_nodes = 40;  // --coarse-nodes: the global strategy's coarse grid
};

// The strategy these arguments ask for, validated (InputError naming
// --strategy, the config key or the option that excludes it). For the
// indirect method without --init, the strategy of the collocation it starts
// from (the config's makes `solve --method indirect` start where `solve`
// ends); plain otherwise for the methods other than direct.
Strategy solve_strategy(const SolveArguments& arguments, const Config& config, Method method);

// The indirect method's shooting arcs: --arcs, else the config's `arcs`, else 1.
int shooting_arcs(const SolveArguments& arguments, const Config& config);

// The options, every argument validated (InputError naming the flag) before
// anything runs; `stop` goes to every long loop.
SolveOptions solve_options(const SolveArguments& arguments, const Config& config,
                           StopFlag stop = nullptr);

// --init as a start: the direct methods' guess, and for the indirect method
// the file's costate (InputError without one).
SolveStart solve_start(const SolveArguments& arguments, const ProblemInstance& problem,
                       Method method);

// `statlin solve` between reading the config and writing the files: the
// config records the grid actually used (`nodes`), then the options, the
// start and solve_with_strategy().
Solution solve_with_arguments(ProblemInstance& problem, const SolveArguments& arguments,
                              StopFlag stop = nullptr);

// The Monte Carlo arguments shared by `simulate` and `mc`.
struct MonteCarloArguments {
  long samples = 0;
  long long seed = 1;  // signed, so that a negative seed is an error rather than a wrap-around
  int threads = 1, steps = 10000, outputs = 201;
  long paths = 0;  // `mc --paths`: samples whose paths go to samples.csv
};

// Validated before anything is computed or written; `samples` = 0 means no
// Monte Carlo.
MonteCarloOptions monte_carlo_options(const MonteCarloArguments& arguments,
                                      StopFlag stop = nullptr);

}  // namespace statlin
