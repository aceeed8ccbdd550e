// Direct solves of the paper problems at N = 150 (the paper's grid): wall
// time, IPOPT iterations, and the split between our function/derivative
// evaluation and IPOPT's own work (linear algebra). One solve per iteration:
// run with --benchmark_repetitions to get a spread.
#include <benchmark/benchmark.h>

#include <cmath>

#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "problems/registry.hpp"
#include "studies/solve.hpp"

namespace {

// MUMPS' fill-reducing orderings compared (ICNTL(7)): statlin's default (AMF)
// and SCOTCH, faster factorizations (the *_scotch rows, in the same run).
const int kDefaultOrdering = statlin::IpoptOptions{}.mumps_pivot_order;
constexpr int kScotch = 3;

// Every solve here runs once per repetition, timed in seconds of wall clock.
void once_in_seconds(benchmark::internal::Benchmark* b) {
  b->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
}

// The counters of every solve: converged (and its start too), iterations, and
// the split of the wall time between our evaluations and IPOPT.
void record(benchmark::State& state, const statlin::NlpSummary& last, bool start_converged = true) {
  state.counters["converged"] = last.converged && start_converged ? 1 : 0;
  state.counters["iterations"] = last.iterations;
  state.counters["eval_s"] = last.function_eval_s;
  state.counters["ipopt_s"] = last.wall_s - last.function_eval_s;
  state.counters["ipopt_s/iteration"] =
      last.iterations > 0 ? (last.wall_s - last.function_eval_s) / last.iterations : std::nan("");
  state.counters["objective"] = last.objective;  // which local minimum
}

// A held collocation of `problem` on `nodes` nodes: the start of the refined
// and shooting solves (set-up, not timed).
struct CoarseStart {
  statlin::ProblemInstance problem;
  statlin::DirectSolution solution;
  statlin::InitialGuess guess;
};
CoarseStart coarse_start(const char* problem, int nodes, int ordering = kDefaultOrdering) {
  CoarseStart c{statlin::load_problem(problem, {}), {}, {}};
  statlin::DirectOptions coarse;
  coarse.nodes = nodes;
  coarse.ipopt.mumps_pivot_order = ordering;
  coarse.scheme = statlin::Scheme::trapezoidal_hold;
  c.solution = statlin::solve_collocation(c.problem.ocp, coarse);
  c.guess = statlin::initial_guess_from(c.solution);
  return c;
}

void solve_direct(benchmark::State& state, const char* problem, statlin::Scheme scheme,
                  int ordering) {
  const auto p = statlin::load_problem(problem, {});
  statlin::SolveOptions options;  // the direct method
  options.direct.nodes = 150;
  options.direct.scheme = scheme;
  options.direct.ipopt.mumps_pivot_order = ordering;
  statlin::NlpSummary last;
  for (auto _ : state) {
    const auto sol = statlin::solve(p.ocp, options).solution;
    benchmark::DoNotOptimize(sol.tf);
    last = sol.summary;
  }
  record(state, last);
}

// Problems 7 and 8 by the held trapezoid (their configs' scheme), on the
// paper's grid from a 40-node solution of the same problem (mesh refinement,
// as make paper does): the timed solve is the 150-node one; the 40-node
// solve is set-up, reported as coarse_s. Once more on 2 threads (DirectOptions::threads).
void solve_refined(benchmark::State& state, const char* problem, int threads, int ordering) {
  const CoarseStart c = coarse_start(problem, 40, ordering);
  statlin::SolveOptions options;  // the direct method
  options.direct.nodes = 150;
  options.direct.ipopt.mumps_pivot_order = ordering;
  options.direct.scheme = statlin::Scheme::trapezoidal_hold;
  options.direct.threads = threads;  // the same bits for any count
  statlin::SolveStart start;
  start.guess = c.guess;
  statlin::NlpSummary last;
  for (auto _ : state) {
    const auto sol = statlin::solve(c.problem.ocp, options, start).solution;
    benchmark::DoNotOptimize(sol.tf);
    last = sol.summary;
  }
  record(state, last, c.solution.summary.converged);
  state.counters["coarse_s"] = c.solution.summary.wall_s;
  state.counters["coarse_iterations"] = c.solution.summary.iterations;
}

BENCHMARK_CAPTURE(solve_direct, open_loop_trapezoidal, "powered_descent_open_loop",
                  statlin::Scheme::trapezoidal, kDefaultOrdering)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_direct, open_loop_trapezoidal_scotch, "powered_descent_open_loop",
                  statlin::Scheme::trapezoidal, kScotch)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_direct, open_loop_hermite_simpson, "powered_descent_open_loop",
                  statlin::Scheme::hermite_simpson, kDefaultOrdering)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_direct, open_loop_hermite_simpson_scotch, "powered_descent_open_loop",
                  statlin::Scheme::hermite_simpson, kScotch)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_refined, chance_hold_from_40, "powered_descent_chance", 1, kDefaultOrdering)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_refined, chance_hold_from_40_2_threads, "powered_descent_chance", 2,
                  kDefaultOrdering)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_refined, chance_hold_from_40_scotch, "powered_descent_chance", 1, kScotch)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_refined, saturated_hold_from_40, "powered_descent_saturated", 1,
                  kDefaultOrdering)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_refined, saturated_hold_from_40_2_threads, "powered_descent_saturated", 2,
                  kDefaultOrdering)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_refined, saturated_hold_from_40_scotch, "powered_descent_saturated", 1,
                  kScotch)
    ->Apply(once_in_seconds);

// Multiple shooting with the difference Hessian on Problem 7, 40 intervals
// from the 40-node held collocation (as make paper runs it), on 1 and 2
// threads integrating the intervals (the same iterates: test
// MultipleShooting.ThreadsGiveTheSameBits).
void solve_shooting(benchmark::State& state, const char* problem, int threads) {
  const CoarseStart c = coarse_start(problem, 41);
  statlin::MultipleShootingOptions options;
  options.intervals = 40;
  options.difference_hessian = true;
  options.ipopt.max_iter = 100;
  options.threads = threads;
  statlin::NlpSummary last;
  for (auto _ : state) {
    const auto sol = statlin::solve_multiple_shooting(c.problem.ocp, options, &c.guess);
    benchmark::DoNotOptimize(sol.tf);
    last = sol.summary;
  }
  record(state, last, c.solution.summary.converged);
}
BENCHMARK_CAPTURE(solve_shooting, saturated_fd_hessian_40, "powered_descent_saturated", 1)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_shooting, saturated_fd_hessian_40_2_threads, "powered_descent_saturated", 2)
    ->Apply(once_in_seconds);

}  // namespace

BENCHMARK_MAIN();
