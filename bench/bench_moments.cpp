// Benchmarks of the statistical-linearization (SL) moment system: the plain
// right-hand side F(z, u) (z of size 20 for the powered descent), its AD
// Jacobians (the cost of one sensitivity right-hand side), and whole CVODES
// integrations with and without forward sensitivities (AD versus CVODES'
// difference quotients). See bench/README.md for the targets and figures.
//
// Speed is reported, never asserted: compare the figures with the README's
// targets and, for ratios, with the other benchmarks of the same run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.hpp"

namespace {

using namespace statlin_bench;
using statlin::ControlLaw;
using statlin::CvodesIntegrator;
using statlin::Ocp;

// Realistic (z, u) pairs: the SL trajectory of the problem under its law at
// 64 times. The benchmarks cycle through them so that nothing can be hoisted
// out of the timing loop.
struct Inputs {
  std::shared_ptr<const Ocp> ocp;
  std::vector<std::vector<double>> z, u;
};

Inputs make_inputs(const std::string& problem) {
  Inputs in;
  in.ocp = statlin::load_problem(problem, {}).ocp;
  const ControlLaw law = in.ocp->nu() == 2 ? thrust_law() : feedback_law();
  CvodesIntegrator integrator(in.ocp);
  const auto traj =
      integrator.integrate(in.ocp->initial_state(), kTf, law, statlin::uniform_grid(64));
  for (int k = 0; k < 64; ++k) {
    in.z.emplace_back(traj.z.col(k).data(), traj.z.col(k).data() + traj.z.rows());
    in.u.emplace_back(traj.u.col(k).data(), traj.u.col(k).data() + traj.u.rows());
  }
  return in;
}

const Inputs& inputs(const std::string& problem) {
  static const Inputs open_loop = make_inputs("powered_descent_open_loop");
  static const Inputs saturated = make_inputs("powered_descent_saturated");
  return problem == "powered_descent_open_loop" ? open_loop : saturated;
}

// ---- F(z, u) ------------------------------------------------------------------

void BM_SlRhs(benchmark::State& state, const std::string& problem) {
  const Inputs& in = inputs(problem);
  const Ocp& ocp = *in.ocp;
  std::vector<double> dz(ocp.nz());
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & 63;
    ocp.rhs(in.z[k].data(), in.u[k].data(), dz.data());
    benchmark::DoNotOptimize(dz.data());
    benchmark::ClobberMemory();
  }
  state.counters["nz"] = ocp.nz();
}
BENCHMARK_CAPTURE(BM_SlRhs, open_loop, std::string("powered_descent_open_loop"));
BENCHMARK_CAPTURE(BM_SlRhs, saturated, std::string("powered_descent_saturated"));

// ---- F, Fz, Fu by nested AD (one sensitivity right-hand side) ---------------------

void BM_SlRhsDerivatives(benchmark::State& state, const std::string& problem) {
  const Inputs& in = inputs(problem);
  const Ocp& ocp = *in.ocp;
  const int nz = ocp.nz(), nu = ocp.nu();
  std::vector<double> dz(nz), Fz(static_cast<std::size_t>(nz) * nz),
      Fu(static_cast<std::size_t>(nz) * nu);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & 63;
    ocp.rhs_derivatives(in.z[k].data(), in.u[k].data(), dz.data(), Fz.data(), Fu.data());
    benchmark::DoNotOptimize(dz.data());
    benchmark::DoNotOptimize(Fz.data());
    benchmark::DoNotOptimize(Fu.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_CAPTURE(BM_SlRhsDerivatives, open_loop, std::string("powered_descent_open_loop"));
BENCHMARK_CAPTURE(BM_SlRhsDerivatives, saturated, std::string("powered_descent_saturated"));

// ---- the node Lagrangian's Hessian (once per node per IPOPT iteration) ------------

void BM_NodeHessian(benchmark::State& state, const std::string& problem) {
  const Inputs& in = inputs(problem);
  const Ocp& ocp = *in.ocp;
  const int nz = ocp.nz(), n = nz + ocp.nu();
  // Multipliers of the size a converged solve has: O(1) on the mean, small on P.
  std::vector<double> mu(nz), H(static_cast<std::size_t>(n) * n);
  for (int i = 0; i < nz; ++i) mu[i] = i < ocp.nx() ? 1.0 + 0.1 * i : 1e-3 * (1 + i % 3);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & 63;
    ocp.node_hessian(in.z[k].data(), in.u[k].data(), 1.0, mu.data(), nullptr, H.data());
    benchmark::DoNotOptimize(H.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK_CAPTURE(BM_NodeHessian, open_loop, std::string("powered_descent_open_loop"));
BENCHMARK_CAPTURE(BM_NodeHessian, saturated, std::string("powered_descent_saturated"));

// ---- one SL integration over 30 s (CVODES, default options) -----------------------

enum class Sens { none, ad, dq };

void BM_SlIntegration(benchmark::State& state, Sens sens) {
  const auto ocp = statlin::load_problem("powered_descent_open_loop", {}).ocp;
  statlin::IntegratorOptions options;  // defaults: BDF, rtol = atol = 1e-8
  if (sens == Sens::dq) options.sensitivity_rhs = statlin::SensitivityRhs::difference_quotient;
  CvodesIntegrator integrator(ocp, options);
  const ControlLaw law = thrust_law();
  const std::vector<double> grid = statlin::uniform_grid(101);
  statlin::SensitivityRequest request;
  if (sens != Sens::none) {
    for (int j = 0; j < ocp->nz(); ++j) request.initial.push_back(j);
    request.tf = true;
  }
  const Eigen::VectorXd z0 = ocp->initial_state();
  long steps = 0, runs = 0;
  for (auto _ : state) {
    // A slightly different initial mean each time (1e-9 m), so nothing is reused.
    Eigen::VectorXd z = z0;
    z(0) += 1e-9 * static_cast<double>(runs & 7);
    const auto traj = integrator.integrate(z, kTf, law, grid, request);
    benchmark::DoNotOptimize(traj.z.data());
    if (!traj.sensitivity.empty()) benchmark::DoNotOptimize(traj.sensitivity.back().data());
    steps += traj.steps;
    ++runs;
  }
  state.counters["cvodes_steps"] = static_cast<double>(steps) / static_cast<double>(runs);
  state.counters["sensitivities"] = request.count();
}
BENCHMARK_CAPTURE(BM_SlIntegration, no_sensitivities, Sens::none)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SlIntegration, sens21_ad, Sens::ad)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SlIntegration, sens21_dq, Sens::dq)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
