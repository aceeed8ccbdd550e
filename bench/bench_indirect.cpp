// The indirect method against collocation, in the same run: on paper
// Problem 5 as printed (eps_b = 0.1) one shooting-function evaluation, one
// Jacobian by CVODES forward sensitivities against one by forward differences
// of S, and one Newton solve warm-started from a 1% perturbation of the
// converged unknowns, beside one direct collocation at N = 150 from its usual
// start; on Problem 7 the same solve against collocation, and its shooting
// function with and without the switches as events. Read ratios, not times.
#include <benchmark/benchmark.h>

#include "direct/collocation.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "shooting/indirect_solver.hpp"

namespace {

struct Converged {
  statlin::ProblemInstance problem;
  statlin::IndirectGuess guess;
  statlin::IndirectSolution solution;
};

const Converged& converged() {
  static const Converged c = [] {
    Converged r{
        statlin::load_problem("powered_descent_open_loop_as_printed", {"eps_b=0.1"}), {}, {}};
    statlin::DirectOptions d;
    d.nodes = 20;
    r.guess = statlin::guess_from_direct(statlin::solve_collocation(r.problem.ocp, d));
    r.solution = statlin::solve_indirect(r.problem.ocp, r.guess);
    return r;
  }();
  return c;
}

void ShootingFunctionEvaluation(benchmark::State& state) {
  const Converged& c = converged();
  statlin::ShootingFunction S(c.problem.ocp);
  Eigen::VectorXd F;
  for (auto _ : state) S.evaluate(c.solution.unknowns, F);
  state.counters["residual"] = F.cwiseAbs().maxCoeff();
}

void ShootingJacobianBySensitivities(benchmark::State& state) {
  const Converged& c = converged();
  statlin::ShootingFunction S(c.problem.ocp);
  Eigen::VectorXd F;
  Eigen::MatrixXd J;
  for (auto _ : state) S.evaluate(c.solution.unknowns, F, J);
}

void ShootingJacobianByDifferences(benchmark::State& state) {
  const Converged& c = converged();
  statlin::ShootingFunction S(c.problem.ocp);
  const Eigen::VectorXd& x = c.solution.unknowns;
  Eigen::VectorXd F0, F;
  Eigen::MatrixXd J(x.size(), x.size());
  for (auto _ : state) {
    S.evaluate(x, F0);
    for (int j = 0; j < x.size(); ++j) {
      Eigen::VectorXd xp = x;
      const double h = 1e-7 * std::max(1.0, std::abs(x(j)));
      xp(j) += h;
      S.evaluate(xp, F);
      J.col(j) = (F - F0) / h;
    }
  }
}

void IndirectWarmStartOnePercent(benchmark::State& state) {
  const Converged& c = converged();
  statlin::IndirectGuess g;
  g.costate0 = 1.01 * c.solution.costate0;
  g.tf = 1.01 * c.solution.tf;
  int iterations = 0;
  bool ok = false;
  for (auto _ : state) {
    const auto sol = statlin::solve_indirect(c.problem.ocp, g);
    iterations = sol.summary.iterations;
    ok = sol.summary.converged;
  }
  state.counters["converged"] = ok;
  state.counters["newton_iterations"] = iterations;
}

void DirectCollocation150(benchmark::State& state) {
  const Converged& c = converged();
  statlin::DirectOptions d;
  d.nodes = 150;
  int iterations = 0;
  for (auto _ : state) iterations = statlin::solve_collocation(c.problem.ocp, d).summary.iterations;
  state.counters["ipopt_iterations"] = iterations;
}

// Problem 7 (eps = 0.02), 20 arcs from its 40-node held-trapezoid collocation
// (multipliers, nodes, controls): S, and S with its Jacobian, with the
// switches between maxima of H as events (range 1) and with the restarts
// inside every right-hand side (range 0), as before d974bdc.
struct SaturatedStart {
  statlin::ProblemInstance problem;
  statlin::IndirectGuess guess;
};

const SaturatedStart& saturated_start() {
  static const SaturatedStart c = [] {
    SaturatedStart r{statlin::load_problem("powered_descent_saturated", {}), {}};
    statlin::DirectOptions d;
    d.nodes = 40;
    d.scheme = statlin::Scheme::trapezoidal_hold;
    r.guess = statlin::guess_from_direct(statlin::solve_collocation(r.problem.ocp, d));
    return r;
  }();
  return c;
}

void SaturatedShooting(benchmark::State& state, bool jacobian) {
  const SaturatedStart& c = saturated_start();
  statlin::ShootingOptions o;
  o.arcs = 20;
  o.branch_switching = state.range(0) != 0;
  statlin::ShootingFunction S(c.problem.ocp, o);
  S.set_control_guess(c.guess.s, c.guess.u);
  const Eigen::VectorXd x =
      S.unknowns(c.guess.costate0, c.guess.tf, c.guess.s, c.guess.z, c.guess.costate);
  S.set_typical_magnitudes(x);
  Eigen::VectorXd F;
  Eigen::MatrixXd J;
  for (auto _ : state) {
    if (jacobian)
      S.evaluate(x, F, J);
    else
      S.evaluate(x, F);
  }
  state.counters["switches"] = static_cast<double>(S.last_switch_times().size());
  state.counters["cvodes_steps"] = static_cast<double>(S.last_steps());
}

void SaturatedShootingFunction(benchmark::State& state) {
  SaturatedShooting(state, false);
}
void SaturatedShootingJacobian(benchmark::State& state) {
  SaturatedShooting(state, true);
}

// Problem 7 (eps = 0.02), the comparison: the indirect method (20
// arcs) converged once from data/p7_direct_75652.json (about 70 s, outside
// the timing), then solved from its unknowns times 1.01 (interior states and
// costates included) with the extremal's controls as the maximisation's warm
// starts; against collocation on 150 held-trapezoid nodes from the config's
// guess (the usual start of `solve`), and from a 40-node solve as `make
// paper` starts it (both solves timed).
struct SaturatedConverged {
  statlin::ProblemInstance problem;
  statlin::IndirectOptions options;
  statlin::IndirectSolution solution;
};

const SaturatedConverged& saturated_converged() {
  static const SaturatedConverged c = [] {
    SaturatedConverged r{statlin::load_problem("powered_descent_saturated", {}), {}, {}};
    const statlin::StoredSolution stored =
        statlin::read_solution(std::string(STATLIN_SOURCE_DIR) + "/data/p7_direct_75652.json");
    statlin::IndirectGuess g;
    g.costate0 = stored.costate0;
    g.tf = stored.tf;
    g.s = stored.guess.s;
    g.z = stored.guess.z;
    g.costate = stored.costate;
    g.u = r.problem.ocp->import_controls(stored.guess.z, stored.guess.u);
    r.options.shooting.arcs = 20;
    r.solution = statlin::solve_indirect(r.problem.ocp, g, r.options);
    return r;
  }();
  return c;
}

void SaturatedIndirectWarmStartOnePercent(benchmark::State& state) {
  const SaturatedConverged& c = saturated_converged();
  statlin::IndirectGuess g;
  g.unknowns = 1.01 * c.solution.unknowns;
  g.costate0 = 1.01 * c.solution.costate0;
  g.tf = 1.01 * c.solution.tf;
  g.s = c.solution.extremal.s;
  g.z = c.solution.extremal.z;
  g.costate = c.solution.extremal.costate;
  g.u = c.solution.extremal.u;
  bool ok = false;
  int iterations = 0;
  statlin::IndirectOptions options = c.options;
  options.shooting.threads = static_cast<int>(state.range(0));
  // The second argument: restarts repeated every 0.002 of normalised time
  // (ShootingOptions::branch_search_interval), in thousandths; 0 = every step.
  options.shooting.branch_search_interval = 1e-3 * static_cast<double>(state.range(1));
  double tf_change = 0.0;
  for (auto _ : state) {
    const auto sol = statlin::solve_indirect(c.problem.ocp, g, options);
    ok = sol.summary.converged;
    iterations = sol.summary.iterations;
    tf_change = sol.tf - c.solution.tf;  // the same extremal: ~1e-12 s
  }
  state.counters["tf_minus_start"] = tf_change;
  state.counters["start_converged"] = c.solution.summary.converged;
  state.counters["converged"] = ok;
  state.counters["newton_iterations"] = iterations;
}

void SaturatedDirectCollocation150(benchmark::State& state) {
  const auto problem = statlin::load_problem("powered_descent_saturated", {});
  statlin::DirectOptions d;
  d.scheme = statlin::Scheme::trapezoidal_hold;
  int iterations = 0;
  bool ok = false;
  for (auto _ : state) {
    statlin::DirectSolution sol;
    if (state.range(0) == 0) {
      d.nodes = 150;
      sol = statlin::solve_collocation(problem.ocp, d);
    } else {
      d.nodes = 40;
      const statlin::DirectSolution coarse = statlin::solve_collocation(problem.ocp, d);
      d.nodes = 150;
      const statlin::InitialGuess start = statlin::initial_guess_from(coarse);
      sol = statlin::solve_collocation(problem.ocp, d, &start);
    }
    iterations = sol.summary.iterations;
    ok = sol.summary.converged;
  }
  state.counters["converged"] = ok;
  state.counters["ipopt_iterations"] = iterations;
}

BENCHMARK(SaturatedIndirectWarmStartOnePercent)
    ->ArgNames({"threads", "search_interval_1e3"})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 2})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(SaturatedDirectCollocation150)
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(SaturatedShootingFunction)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(SaturatedShootingJacobian)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK(ShootingFunctionEvaluation)->Unit(benchmark::kMillisecond);
BENCHMARK(ShootingJacobianBySensitivities)->Unit(benchmark::kMillisecond);
BENCHMARK(ShootingJacobianByDifferences)->Unit(benchmark::kMillisecond);
BENCHMARK(IndirectWarmStartOnePercent)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(DirectCollocation150)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
