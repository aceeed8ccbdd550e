// The eps path of paper Problem 7 (saturated feedback, eps 0.5 -> 0.005) end to
// end, against one cold direct collocation at eps = 0.02, in the same run and
// on the same grid. The path runs the direct method warm-started primal-dual
// (the indirect method does not yet solve Problem 7, see README). The grid is
// STATLIN_BENCH_NODES (default 150, the paper's); read the ratio, not the times.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>

#include "continuation/continuation.hpp"
#include "problems/registry.hpp"

namespace {

int nodes() {
  const char* n = std::getenv("STATLIN_BENCH_NODES");
  return n != nullptr ? std::atoi(n) : 150;
}

std::shared_ptr<const statlin::Ocp> saturated(double eps) {
  char v[64];
  std::snprintf(v, sizeof v, "eps=%.17g", eps);
  return statlin::load_problem("powered_descent_saturated", {v}).ocp;
}

void ColdDirectSolveAtEps002(benchmark::State& state) {
  statlin::DirectOptions d;
  d.nodes = nodes();
  for (auto _ : state) {
    const auto sol = statlin::solve_collocation(saturated(0.02), d);
    state.counters["converged"] = sol.summary.converged;
    state.counters["ipopt_iterations"] = sol.summary.iterations;
    state.counters["tf"] = sol.tf;
  }
  state.counters["nodes"] = d.nodes;
}

void EpsPathEndToEnd(benchmark::State& state) {
  statlin::ContinuationOptions o;
  o.method = statlin::ContinuationMethod::direct;
  o.direct.nodes = nodes();
  o.from = 0.5;
  o.to = 0.005;
  o.geometric = true;
  for (auto _ : state) {
    const statlin::PathPoint start = statlin::direct_start(saturated, o.from, nullptr, o.direct);
    int iterations = start.solution.summary.iterations;
    double tf = 0.0;
    const auto r = statlin::continue_solution(saturated, start, o, [&](const statlin::PathStep& s) {
      if (s.step > 0) iterations += s.iterations;
      if (s.point != nullptr) tf = s.point->solution.tf;
    });
    state.counters["completed"] = r.completed;
    state.counters["accepted"] = r.accepted;
    state.counters["rejected"] = r.rejected;
    state.counters["ipopt_iterations"] = iterations;
    state.counters["tf_at_0.005"] = tf;
  }
  state.counters["nodes"] = o.direct.nodes;
}

}  // namespace

BENCHMARK(ColdDirectSolveAtEps002)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK(EpsPathEndToEnd)->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_MAIN();
