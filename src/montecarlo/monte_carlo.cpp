#include "montecarlo/monte_carlo.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "core/errors.hpp"
#include "montecarlo/random.hpp"

namespace statlin {

namespace {

constexpr double z95 = 1.959963984540054;  // two-sided 95% normal quantile

// Welford accumulators of mean and covariance at every snapshot.
struct MomentAccumulator {
  long count = 0;
  Eigen::MatrixXd mean;               // nx x M
  std::vector<Eigen::MatrixXd> comoment;  // M entries, sum of (x - mean)(x - mean)^T

  MomentAccumulator(int nx, int M) : mean(Eigen::MatrixXd::Zero(nx, M)), comoment(M, Eigen::MatrixXd::Zero(nx, nx)) {}

  // Chan et al.'s pairwise merge; associative up to rounding, and always applied in block order.
  void merge(const MomentAccumulator& b) {
    if (b.count == 0) return;
    if (count == 0) {
      *this = b;
      return;
    }
    const double na = static_cast<double>(count), nb = static_cast<double>(b.count);
    const double n = na + nb;
    for (int k = 0; k < mean.cols(); ++k) {
      const Eigen::VectorXd delta = b.mean.col(k) - mean.col(k);
      mean.col(k) += delta * (nb / n);
      comoment[k] += b.comoment[k] + delta * delta.transpose() * (na * nb / n);
    }
    count += b.count;
  }
};

}  // namespace

MonteCarloResult run_monte_carlo(const Ocp& ocp, double tf, const ControlLaw& law,
                                 const MonteCarloOptions& options) {
  if (options.samples < 2) throw InputError("--samples must be at least 2");
  if (options.threads < 1) throw InputError("--threads must be at least 1");
  if (options.outputs < 2 || options.steps < 1 || options.steps % (options.outputs - 1) != 0)
    throw InputError("Monte Carlo: steps must be a positive multiple of outputs - 1");
  if (!(tf > 0.0)) throw InputError("Monte Carlo: final time must be positive");
  law.validate();
  const auto start = std::chrono::steady_clock::now();

  const int nx = ocp.nx(), nu = ocp.nu(), nw = ocp.nw(), nw_max = ocp.nw_max();
  const int steps = options.steps, M = options.outputs;
  const int stride = steps / (M - 1);
  const double dt = tf / steps, sqrt_dt = std::sqrt(dt);

  // The control law at every step, shared by all samples.
  Eigen::MatrixXd u_steps(nu, steps);
  const std::vector<double> params(law.values.data(), law.values.data() + law.values.size());
  for (int k = 0; k < steps; ++k) {
    const double s = static_cast<double>(k) / steps;
    law.evaluate(s, law.interval_of(s), params.data(), u_steps.col(k).data());
  }
  // x0 = m0 + L xi with L L^T = P0 (P0 is only semi-definite in general).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(ocp.data().P0);
  const Eigen::MatrixXd L =
      eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  const Eigen::VectorXd m0 = ocp.data().m0;

  const long N = options.samples;
  const long block_size = std::max<long>(16, (N + 255) / 256);
  const long blocks = (N + block_size - 1) / block_size;
  std::vector<MomentAccumulator> block_moments(blocks, MomentAccumulator(nx, M));
  Eigen::MatrixXd finals(nx, N);
  std::atomic<long> next_block{0};
  std::mutex error_mutex;
  std::string error;

  auto worker = [&] {
    Eigen::VectorXd x(nx), b(nx), xi0(nx), delta(nx);
    std::vector<double> G(static_cast<std::size_t>(nx) * nw_max), dW(std::max(1, nw));
    for (long blk; (blk = next_block.fetch_add(1)) < blocks;) {
      MomentAccumulator& acc = block_moments[blk];
      const long first = blk * block_size, last = std::min(N, first + block_size);
      for (long i = first; i < last; ++i) {
        SampleStream rng(options.seed, static_cast<std::uint64_t>(i));
        for (int j = 0; j < nx; ++j) xi0(j) = rng.normal();
        x = m0 + L * xi0;
        ++acc.count;
        const double inv_count = 1.0 / static_cast<double>(acc.count);
        auto snapshot = [&](int k) {
          delta = x - acc.mean.col(k);
          acc.mean.col(k) += delta * inv_count;
          acc.comoment[k].noalias() += delta * (x - acc.mean.col(k)).transpose();
        };
        snapshot(0);
        for (int k = 0; k < steps; ++k) {
          const double* u = u_steps.col(k).data();
          ocp.sde_drift(x.data(), u, b.data());
          ocp.dispersion(x.data(), u, G.data());
          for (int w = 0; w < nw; ++w) dW[w] = sqrt_dt * rng.normal();
          for (int r = 0; r < nx; ++r) {
            double noise = 0.0;
            for (int w = 0; w < nw; ++w) noise += G[r * nw_max + w] * dW[w];
            x(r) += b(r) * dt + noise;
          }
          if ((k + 1) % stride == 0) snapshot((k + 1) / stride);
        }
        if (!x.allFinite()) {
          std::lock_guard<std::mutex> lock(error_mutex);
          if (error.empty())
            error = "Monte Carlo: sample " + std::to_string(i) + " is not finite at tf";
        }
        finals.col(i) = x;
      }
    }
  };
  const int T = static_cast<int>(std::min<long>(options.threads, blocks));
  std::vector<std::thread> pool;
  for (int t = 1; t < T; ++t) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();
  if (!error.empty()) throw SolverError(error);

  MomentAccumulator total(nx, M);
  for (const auto& b : block_moments) total.merge(b);

  MonteCarloResult r;
  r.options = options;
  r.tf = tf;
  r.dt = dt;
  r.t.resize(M);
  for (int k = 0; k < M; ++k) r.t[k] = tf * k / (M - 1);
  r.mean = total.mean;
  r.cov.resize(M);
  for (int k = 0; k < M; ++k) r.cov[k] = total.comoment[k] / static_cast<double>(N - 1);

  // Final-time statistics with their confidence half-widths, two passes in sample order.
  const double n = static_cast<double>(N);
  r.final_mean = finals.rowwise().mean();
  const Eigen::MatrixXd c = finals.colwise() - r.final_mean;
  r.final_cov = c * c.transpose() / (n - 1);
  r.final_cov_ci.resize(nx, nx);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nx; ++j) {
      // Var of the sample covariance ~ (E[(xi-mi)^2 (xj-mj)^2] - P_ij^2) / N.
      const double m22 = (c.row(i).array().square() * c.row(j).array().square()).mean();
      const double Pij = (c.row(i).array() * c.row(j).array()).mean();
      r.final_cov_ci(i, j) = z95 * std::sqrt(std::max(0.0, m22 - Pij * Pij) / n);
    }
  r.final_std = r.final_cov.diagonal().cwiseSqrt();
  r.final_mean_ci = z95 * r.final_std / std::sqrt(n);
  r.final_std_ci.resize(nx);
  for (int i = 0; i < nx; ++i)
    r.final_std_ci(i) = r.final_std(i) > 0.0 ? r.final_cov_ci(i, i) / (2.0 * r.final_std(i)) : 0.0;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

MomentErrors compare_moments(const Ocp& ocp, const MonteCarloResult& mc, const Trajectory& sl) {
  const int nx = ocp.nx();
  const int M = static_cast<int>(mc.t.size());
  if (sl.z.cols() != M) throw std::logic_error("compare_moments: grids differ");
  MomentErrors e;
  e.t = mc.t;
  e.sl_mean.resize(nx, M);
  e.sl_std.resize(nx, M);
  for (int k = 0; k < M; ++k) {
    const Eigen::VectorXd m = ocp.mean(sl.z.col(k).data());
    const Eigen::MatrixXd P = ocp.covariance(sl.z.col(k).data());
    e.sl_mean.col(k) = m;
    e.sl_std.col(k) = P.diagonal().cwiseMax(0.0).cwiseSqrt();
    const double em = (m - mc.mean.col(k)).norm() / std::max(1e-300, mc.mean.col(k).norm());
    const double ec = (P - mc.cov[k]).norm() / std::max(1e-300, mc.cov[k].norm());
    e.rel_err_mean.push_back(em);
    e.rel_err_cov.push_back(ec);
    e.max_rel_err_mean = std::max(e.max_rel_err_mean, em);
    e.max_rel_err_cov = std::max(e.max_rel_err_cov, ec);
  }
  return e;
}

}  // namespace statlin
