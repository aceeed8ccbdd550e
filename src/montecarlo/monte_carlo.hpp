#pragma once
// Monte Carlo on the true SDE dx = b(x, u) dt + G(x, u) dW under a control law
// (for feedback problems: the feedback with the exact saturation), by
// Euler–Maruyama on a uniform grid.
//
// Order: in the powered descent G = sigma / mu depends only on the mass, which
// carries no noise (the mass row of G is zero), so the Itô–Stratonovich
// correction (1/2) sum_k (D_x G_k) G_k vanishes and Euler–Maruyama has strong
// order 1, as for additive noise. For a model whose G depends on a noisy state
// the scheme is the Itô one, of strong order 1/2.
//
// Reproducibility: samples are split into fixed blocks (their size depends on
// the sample count only); each block is simulated and accumulated in order
// from per-sample random streams, and the blocks are merged in order. The
// result is bitwise identical for any thread count. Sample paths are recorded
// by sample index inside the block that simulates the sample, so they are too,
// and recording them changes no other number.
//
// Lanes: a block simulates lanes::kWidth consecutive samples at once (one per
// lane of a lanes::Pack, each with its own stream, LaneStreams), the last
// group of a block padded by repeating its last sample, whose copies are
// dropped. Every operation is element-wise, so a sample's numbers depend on
// (seed, sample index) only, not on its lane or on the padding.
//
// Processes: with options.group of K processes, block b is simulated by rank
// b mod K (on options.threads threads there), and every process receives every
// block's accumulators, final states and paths as exact doubles and merges
// them in block order as one process does: every process returns the result
// of one process, bit for bit, for any K and thread count.
#include <Eigen/Dense>
#include <cstdint>
#include <vector>

#include "core/errors.hpp"
#include "integrators/control_law.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "montecarlo/process_group.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

struct MonteCarloOptions {
  long samples = 1000;
  std::uint64_t seed = 1;
  int threads = 1;
  int steps = 10000;  // Euler–Maruyama steps on [0, tf]
  int outputs = 201;  // moment snapshots, uniform in t (steps must be a multiple of outputs - 1)
  long paths = 0;     // record the full state of samples 0 .. paths-1 at every snapshot
  StopFlag stop = nullptr;  // checked before every sample (group of lanes): once set, Interrupted
  ProcessGroup group;       // the processes sharing the blocks (default: this one alone)
  // false: the engine of statlin before vectorisation (one sample per call,
  // SampleStream's std::log/sin/cos normals, x0 by Eigen), kept as the
  // baseline of bench_monte_carlo; its numbers differ from the default's in
  // rounding only (a different but equally valid stream of variates).
  bool lanes = true;
};

struct MonteCarloResult {
  MonteCarloOptions options;
  double tf = 0.0, dt = 0.0, wall_s = 0.0;
  std::vector<double> t;             // snapshot times
  Eigen::MatrixXd mean;              // nx x M
  std::vector<Eigen::MatrixXd> cov;  // M entries, nx x nx (unbiased)
  // At tf, with 95% confidence half-widths (from the sample fourth moments).
  Eigen::VectorXd final_mean, final_std, final_mean_ci, final_std_ci;
  Eigen::MatrixXd final_cov, final_cov_ci;
  // The control norm each sample realises at each snapshot, ocp.applied_control_norm(x, u)
  // at the sample's state x with the control u the law applies from that
  // snapshot on (at tf: the law at tf): its min, mean and max over all samples.
  Eigen::VectorXd control_norm_min, control_norm_mean, control_norm_max;  // M
  // Samples 0 .. paths-1: the state (nx x M each) and that control norm (paths x M).
  std::vector<Eigen::MatrixXd> path_states;
  Eigen::MatrixXd path_control_norm;
};

// Throws InputError for bad options (samples < 2, threads < 1, steps not a
// multiple of outputs - 1, paths outside 0 .. samples) and SolverError when a
// sample leaves the finite numbers. With a group of several processes it is
// collective (every process calls it with the same arguments): it first
// agrees with the group (GroupFailed if a process failed before), and an error
// of a sample is thrown on every process (that of the lowest block, as with
// one process).
MonteCarloResult run_monte_carlo(const Ocp& ocp, double tf, const ControlLaw& law,
                                 const MonteCarloOptions& options);

// The option checks of run_monte_carlo, for callers that validate before any work.
void validate(const MonteCarloOptions& options);

// Relative errors of the SL moments against Monte Carlo over time (paper Fig. 5):
// |m_SL - m_MC| / |m_MC| and |P_SL - P_MC|_F / |P_MC|_F at each snapshot.
struct MomentErrors {
  std::vector<double> t, rel_err_mean, rel_err_cov;
  Eigen::MatrixXd sl_mean, sl_std;  // nx x M, for plots beside the MC values
  double max_rel_err_mean = 0.0, max_rel_err_cov = 0.0;
  // max over snapshots and states of |m_SL,i - m_MC,i| / sigma_SL,i: the mean
  // error in units of the predicted spread, meaningful where the relative form
  // is not (a mean through zero, or a target of zero, gives it 1 or more).
  // Entries with sigma_SL,i = 0 (no spread to measure against) are left out.
  double max_err_mean_over_std = 0.0;
};
// `sl` must be a moment trajectory at the MC snapshot times.
MomentErrors compare_moments(const Ocp& ocp, const MonteCarloResult& mc, const Trajectory& sl);

}  // namespace statlin
