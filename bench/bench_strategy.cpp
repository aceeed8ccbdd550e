// `statlin solve PROBLEM` as a user runs it: the config's default strategy
// (studies/strategy.hpp; global for Problems 7 and 8, plain for Problem 5)
// against the cold plain solve on the same 150 nodes, in the same run. One
// solve per repetition. Counters: the cost reached (which local minimum),
// IPOPT iterations over all stages, and the wall time split between statlin's
// evaluations (eval_s), IPOPT's own work (ipopt_s, MUMPS mostly) and the rest
// (other_s: the needle stages' checks of the maximum condition).
#include <benchmark/benchmark.h>

#include "problems/registry.hpp"
#include "studies/solution_files.hpp"
#include "studies/strategy.hpp"

namespace {

void once_in_seconds(benchmark::internal::Benchmark* b) {
  b->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
}

void solve_as_configured(benchmark::State& state, const char* problem, bool cold) {
  const auto p = statlin::load_problem(problem, {});
  statlin::SolveOptions options;  // the direct method, on the config's grid and scheme
  options.direct.nodes = static_cast<int>(p.config.integer("nodes"));
  options.direct.scheme = statlin::collocation_scheme(p.config, "");
  const statlin::Strategy strategy =
      cold ? statlin::Strategy::plain : statlin::configured_strategy(p.config);
  statlin::Solution last;
  for (auto _ : state) {
    last = statlin::solve_with_strategy(p, strategy, options);
    benchmark::DoNotOptimize(last.solution.tf);
  }
  double iterations = 0, eval_s = 0, ipopt_s = 0;
  for (const statlin::StrategyStage& s : last.strategy->stages) {
    iterations += s.iterations;
    eval_s += s.eval_s;
    ipopt_s += s.ipopt_s;
  }
  state.counters["converged"] = last.converged() ? 1 : 0;
  state.counters["cost"] = last.solution.cost.total;
  state.counters["stages"] = static_cast<double>(last.strategy->stages.size());
  state.counters["iterations"] = iterations;
  state.counters["eval_s"] = eval_s;
  state.counters["ipopt_s"] = ipopt_s;
  state.counters["other_s"] = last.strategy->wall_s - eval_s - ipopt_s;
}

}  // namespace

BENCHMARK_CAPTURE(solve_as_configured, p5_cold, "powered_descent_open_loop", true)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_as_configured, p5_default, "powered_descent_open_loop", false)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_as_configured, p7_cold, "powered_descent_saturated", true)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_as_configured, p7_default, "powered_descent_saturated", false)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_as_configured, p8_cold, "powered_descent_chance", true)
    ->Apply(once_in_seconds);
BENCHMARK_CAPTURE(solve_as_configured, p8_default, "powered_descent_chance", false)
    ->Apply(once_in_seconds);

BENCHMARK_MAIN();
