// Throughput of the Monte Carlo simulation of the true SDE (Euler–Maruyama,
// statlin::run_monte_carlo) in sample-steps per second, with 1 and 2 threads,
// on the open-loop powered descent (paper Problem 5) and on the saturated
// feedback problem (Problem 7, exact saturation in the SDE).
//
//   BM_MonteCarlo/...        the default engine: lanes::kWidth samples per
//                            lanes::Pack (core/lanes.hpp), 1 and 2 threads
//   BM_MonteCarloScalar/...  the engine of earlier versions, one sample per
//                            call (MonteCarloOptions::lanes = false), 1 thread:
//                            the baseline of the same run
//
// Counters (rates over wall-clock time, hence UseRealTime):
//   sample_steps/s             samples x steps / wall time
//   sample_steps/s/thread      the same divided by the thread count
//   sample_steps/cpu_s         samples x steps / CPU time of all threads (the
//                              per-thread rate while running, which preemption
//                              by other jobs does not lower)
// The 2-thread / 1-thread ratio is computed by scripts/run-benchmarks.sh from
// the medians of the same run. Speed is reported, never asserted.
#include <benchmark/benchmark.h>

#include <ctime>
#include <string>

#include "bench_common.hpp"
#include "montecarlo/monte_carlo.hpp"

namespace {

using namespace statlin_bench;

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

constexpr long kSamples = 2048;  // 128 blocks of 16: ~0.4 s with one thread (open loop)
constexpr int kSteps = 6000;     // a multiple of outputs - 1 = 200
constexpr int kOutputs = 201;

void run_benchmark(benchmark::State& state, const std::string& problem, bool lanes) {
  const int threads = static_cast<int>(state.range(0));
  const auto ocp = statlin::load_problem(problem, {}).ocp;
  const ControlLaw law = ocp->nu() == 2 ? thrust_law() : feedback_law();
  statlin::MonteCarloOptions options;
  options.samples = kSamples;
  options.steps = kSteps;
  options.outputs = kOutputs;
  options.threads = threads;
  options.lanes = lanes;
  double checksum = 0.0, work = 0.0, cpu = 0.0;
  for (auto _ : state) {
    const double cpu_start = process_cpu_seconds();
    ++options.seed;  // fresh random numbers for every run
    const statlin::MonteCarloResult r = statlin::run_monte_carlo(*ocp, kTf, law, options);
    checksum += r.final_mean(0);
    benchmark::DoNotOptimize(checksum);
    work += static_cast<double>(kSamples) * kSteps;
    cpu += process_cpu_seconds() - cpu_start;
  }
  state.counters["sample_steps/s"] = benchmark::Counter(work, benchmark::Counter::kIsRate);
  state.counters["sample_steps/s/thread"] =
      benchmark::Counter(work / threads, benchmark::Counter::kIsRate);
  // Over the CPU time of all threads: what one thread achieves while it runs,
  // whatever the load of the machine (wall-clock rates suffer from it).
  state.counters["sample_steps/cpu_s"] = work / cpu;
  state.counters["threads"] = threads;
  state.counters["samples"] = static_cast<double>(kSamples);
  state.counters["steps"] = kSteps;
}

void BM_MonteCarlo(benchmark::State& state, const std::string& problem) {
  run_benchmark(state, problem, true);
}
void BM_MonteCarloScalar(benchmark::State& state, const std::string& problem) {
  run_benchmark(state, problem, false);
}

BENCHMARK_CAPTURE(BM_MonteCarlo, open_loop, std::string("powered_descent_open_loop"))
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MonteCarlo, saturated, std::string("powered_descent_saturated"))
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MonteCarloScalar, open_loop, std::string("powered_descent_open_loop"))
    ->Arg(1)
    ->ArgName("threads")
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MonteCarloScalar, saturated, std::string("powered_descent_saturated"))
    ->Arg(1)
    ->ArgName("threads")
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
