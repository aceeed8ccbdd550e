#include "montecarlo/monte_carlo.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "core/errors.hpp"
#include "core/parallel_for.hpp"
#include "montecarlo/random.hpp"
#include "ocp/sde_lanes.hpp"

namespace statlin {

namespace {

constexpr double z95 = 1.959963984540054;  // two-sided 95% normal quantile

// Welford accumulators of mean and covariance at every snapshot, in one
// contiguous buffer that the block owns (allocated by the thread that
// simulates it): snapshot k holds its mean (nx values), then its comoment
// sum (x - mean)(x - mean)^T (nx x nx, column-major).
struct MomentAccumulator {
  int nx = 0;
  long count = 0;
  std::vector<double> data;

  MomentAccumulator(int n, int M) : nx(n), data(static_cast<std::size_t>(M) * (n + n * n), 0.0) {}

  int snapshots() const { return static_cast<int>(data.size() / (nx + nx * nx)); }
  double* mean(int k) { return data.data() + static_cast<std::size_t>(k) * (nx + nx * nx); }
  const double* mean(int k) const {
    return data.data() + static_cast<std::size_t>(k) * (nx + nx * nx);
  }
  double* comoment(int k) { return mean(k) + nx; }
  const double* comoment(int k) const { return mean(k) + nx; }

  // Chan et al.'s pairwise merge; associative up to rounding, and always
  // applied in block order. The operations (and their order) are those of
  //   delta = m_b - m_a;  m_a += delta (n_b / n);  C_a += C_b + (delta delta^T) (n_a n_b / n).
  void merge(const MomentAccumulator& b) {
    if (b.count == 0) return;
    if (count == 0) {
      *this = b;
      return;
    }
    const double na = static_cast<double>(count), nb = static_cast<double>(b.count);
    const double n = na + nb;
    const double wm = nb / n, wc = na * nb / n;
    std::vector<double> delta(nx);
    for (int k = 0, K = snapshots(); k < K; ++k) {
      double* const ma = mean(k);
      const double* const mb = b.mean(k);
      for (int i = 0; i < nx; ++i) delta[i] = mb[i] - ma[i];
      for (int i = 0; i < nx; ++i) ma[i] += delta[i] * wm;
      double* const Ca = comoment(k);
      const double* const Cb = b.comoment(k);
      for (int j = 0; j < nx; ++j)
        for (int i = 0; i < nx; ++i) Ca[i + j * nx] += Cb[i + j * nx] + (delta[i] * delta[j]) * wc;
    }
    count += b.count;
  }
};

// Min, max and mean of the realised control norm at every snapshot. The mean is
// Welford's and merged like the moments (in block order), so samples that all
// realise the same norm give exactly that norm, and min <= mean <= max.
struct NormBand {
  long count = 0;
  std::vector<double> min, max, mean;

  explicit NormBand(int M)
      : min(M, std::numeric_limits<double>::infinity()),
        max(M, -std::numeric_limits<double>::infinity()),
        mean(M, 0.0) {}

  // One sample's norms at the M snapshots.
  void add(const double* norms) {
    ++count;
    const double inv_count = 1.0 / static_cast<double>(count);
    for (std::size_t k = 0; k < mean.size(); ++k) {
      min[k] = std::min(min[k], norms[k]);
      max[k] = std::max(max[k], norms[k]);
      mean[k] += (norms[k] - mean[k]) * inv_count;
    }
  }
  void merge(const NormBand& b) {
    if (b.count == 0) return;
    if (count == 0) {
      *this = b;
      return;
    }
    const double wm = static_cast<double>(b.count) / static_cast<double>(count + b.count);
    for (std::size_t k = 0; k < mean.size(); ++k) {
      min[k] = std::min(min[k], b.min[k]);
      max[k] = std::max(max[k], b.max[k]);
      mean[k] += (b.mean[k] - mean[k]) * wm;
    }
    count += b.count;
  }
};

// What one block of samples accumulates.
struct BlockResult {
  MomentAccumulator moments;
  NormBand norms;
  BlockResult(int nx, int M) : moments(nx, M), norms(M) {}
};

// What simulating one sample needs, passed by value so that the compiler keeps
// it in registers across the opaque (virtual) model calls of the hot loop.
struct SamplePlan {
  int nx, nu, nw, nw_max;
  int outputs, stride;  // snapshots, steps between two snapshots
  double dt, sqrt_dt;
  const double* u_steps;      // nu x steps, column-major
  const double* u_snapshots;  // nu x outputs: the control applied from each snapshot on
};

// Per-thread scratch, allocated once.
struct SampleScratch {
  std::vector<double> b, delta, G, dW, norms;
  explicit SampleScratch(const SamplePlan& p)
      : b(p.nx),
        delta(p.nx),
        G(static_cast<std::size_t>(p.nx) * p.nw_max),
        dW(static_cast<std::size_t>(p.stride) * p.nw),
        norms(p.outputs) {}
};

// What a thread reuses for lanes::kWidth samples at once: their state, the
// standard normals of x0, an interval's Brownian increments and the states at
// every snapshot (nx packs per snapshot).
struct LaneScratch {
  std::vector<lanes::Pack> x, xi0, dW, snapshots;
  std::vector<double> xl, delta, norms;
  explicit LaneScratch(const SamplePlan& p)
      : x(p.nx),
        xi0(p.nx),
        dW(static_cast<std::size_t>(p.stride) * p.nw),
        snapshots(static_cast<std::size_t>(p.outputs) * p.nx),
        xl(p.nx),
        delta(p.nx),
        norms(p.outputs) {}
};

// What a thread reuses from one block to the next: the scratch of
// simulate_sample, the sample's state and the standard normals of its x0.
struct ThreadScratch {
  SampleScratch sample;
  Eigen::VectorXd x, xi0;
  LaneScratch lane;
  explicit ThreadScratch(const SamplePlan& p) : sample(p), x(p.nx), xi0(p.nx), lane(p) {}
};

// Euler–Maruyama from x (the initial state, overwritten by the state at tf)
// with the sample's stream, and Welford updates of `acc` (whose count already
// includes this sample) at every snapshot, where it also stores the realised
// control norm in scratch.norms and, unless `path` is null, the state in
// column k of `path` (nx x outputs); neither touches x or the moments. These
// are exactly the floating-point operations of the straightforward Eigen version, in the same
// order, so the results are bitwise those of earlier statlin versions; what
// changed is no temporaries, no integer division per step, and each
// interval's Brownian increments drawn in one go (the same numbers in the same
// order from the same stream).
void simulate_sample(const Ocp& ocp, const SamplePlan p, SampleStream& rng, double* x,
                     MomentAccumulator& acc, SampleScratch& scratch, double* path) {
  const int nx = p.nx, nu = p.nu, nw = p.nw, nw_max = p.nw_max;
  const double dt = p.dt;
  double* const b = scratch.b.data();
  double* const delta = scratch.delta.data();
  double* const G = scratch.G.data();
  double* const dW = scratch.dW.data();
  double* const norms = scratch.norms.data();
  const double inv_count = 1.0 / static_cast<double>(acc.count);
  // mean += delta / n; comoment += delta (x - new mean)^T.
  auto snapshot = [&](int k) {
    double* const mean = acc.mean(k);
    double* const C = acc.comoment(k);  // column-major
    for (int r = 0; r < nx; ++r) delta[r] = x[r] - mean[r];
    for (int r = 0; r < nx; ++r) mean[r] += delta[r] * inv_count;
    for (int c = 0; c < nx; ++c) {
      const double after = x[c] - mean[c];
      for (int r = 0; r < nx; ++r) C[r + c * nx] += after * delta[r];
    }
    norms[k] = ocp.applied_control_norm(x, p.u_snapshots + static_cast<std::size_t>(k) * nu);
    if (path != nullptr) std::copy(x, x + nx, path + static_cast<std::size_t>(k) * nx);
  };
  snapshot(0);
  const double* u = p.u_steps;
  for (int k = 1; k < p.outputs; ++k) {
    const int draws = p.stride * nw;
    for (int j = 0; j < draws; ++j) dW[j] = p.sqrt_dt * rng.normal();
    const double* dw = dW;
    for (int step = 0; step < p.stride; ++step, u += nu, dw += nw) {
      ocp.sde_drift(x, u, b);
      ocp.dispersion(x, u, G);
      bool finite = true;
      for (int r = 0; r < nx; ++r) {
        double noise = 0.0;
        for (int w = 0; w < nw; ++w) noise += G[r * nw_max + w] * dw[w];
        x[r] += b[r] * dt + noise;
        finite = finite && std::isfinite(x[r]);
      }
      if (!finite) {
        int r = 0;
        while (std::isfinite(x[r])) ++r;
        const double t = ((k - 1) * p.stride + step + 1) * dt;
        std::ostringstream msg;
        msg << "the state " << ocp.data().state_names[r] << " is not finite at t = " << t
            << " s (its drift or dispersion at t = " << t - dt << " s was not)";
        throw SolverError(msg.str());
      }
    }
    snapshot(k);
  }
}

// Euler–Maruyama of samples ids[0..kWidth) from x0 = m0 + L xi0 (xi0 the
// first nx normals of each stream; the sum in column order), the state of
// each snapshot stored in s.snapshots. The same draws in the same order per
// sample as simulate_sample (x0, then each interval's increments in one go).
void simulate_lanes(const Ocp& ocp, const SamplePlan p, std::uint64_t seed,
                    const std::uint64_t* ids, const Eigen::VectorXd& m0, const Eigen::MatrixXd& L,
                    LaneScratch& s) {
  const int nx = p.nx, nw = p.nw;
  LaneStreams rng(seed, ids);
  for (int j = 0; j < nx; ++j) s.xi0[j] = rng.normal();
  for (int r = 0; r < nx; ++r) {
    lanes::Pack v(m0(r));
    for (int j = 0; j < nx; ++j) v += L(r, j) * s.xi0[j];
    s.x[r] = v;
  }
  std::copy(s.x.begin(), s.x.end(), s.snapshots.begin());
  const double* u = p.u_steps;
  const int draws = p.stride * nw;
  for (int k = 1; k < p.outputs; ++k, u += static_cast<std::size_t>(p.stride) * p.nu) {
    for (int j = 0; j < draws; ++j) s.dW[j] = p.sqrt_dt * rng.normal();
    euler_maruyama_lanes(ocp, s.x.data(), u, p.stride, nw, p.dt, s.dW.data());
    std::copy(s.x.begin(), s.x.end(), s.snapshots.begin() + static_cast<std::size_t>(k) * nx);
  }
}

// Lane l of the last simulate_lanes must have stayed finite: otherwise a
// SolverError naming its first non-finite state and the snapshot where it is
// first seen (the packs keep no per-step check, which would cost a compare
// per state and step; the interval between two snapshots is given instead).
void check_lane_finite(const Ocp& ocp, const SamplePlan p, int l, const LaneScratch& s,
                       long sample) {
  for (int k = 0; k < p.outputs; ++k) {
    const lanes::Pack* xs = s.snapshots.data() + static_cast<std::size_t>(k) * p.nx;
    for (int r = 0; r < p.nx; ++r) {
      if (std::isfinite(xs[r][l])) continue;
      const double t = static_cast<double>(k) * p.stride * p.dt;
      std::ostringstream msg;
      msg << "Monte Carlo: sample " << sample << ": the state " << ocp.data().state_names[r]
          << " is not finite at t = " << t << " s";
      if (k > 0) msg << " (it was at t = " << t - p.stride * p.dt << " s)";
      throw SolverError(msg.str());
    }
  }
}

// Lane l's Welford updates of `acc` (whose count already includes it) at every
// snapshot, as simulate_sample's, its realised control norms into s.norms and,
// unless `path` is null, its states into `path`; its state at tf into s.xl.
void accumulate_lane(const Ocp& ocp, const SamplePlan p, int l, MomentAccumulator& acc,
                     LaneScratch& s, double* path) {
  const int nx = p.nx;
  double* const x = s.xl.data();
  double* const dl = s.delta.data();
  const double inv_count = 1.0 / static_cast<double>(acc.count);
  for (int k = 0; k < p.outputs; ++k) {
    const lanes::Pack* xs = s.snapshots.data() + static_cast<std::size_t>(k) * nx;
    for (int r = 0; r < nx; ++r) x[r] = xs[r][l];
    double* const mean = acc.mean(k);
    double* const C = acc.comoment(k);
    for (int r = 0; r < nx; ++r) dl[r] = x[r] - mean[r];
    for (int r = 0; r < nx; ++r) mean[r] += dl[r] * inv_count;
    for (int c = 0; c < nx; ++c) {
      const double after = x[c] - mean[c];
      for (int r = 0; r < nx; ++r) C[r + c * nx] += after * dl[r];
    }
    s.norms[k] = ocp.applied_control_norm(x, p.u_snapshots + static_cast<std::size_t>(k) * p.nu);
    if (path != nullptr) std::copy(x, x + nx, path + static_cast<std::size_t>(k) * nx);
  }
}

// What a process sends the others: the error of its lowest failed block, if
// any, then each of its blocks in increasing order: the moment and norm
// accumulators, the block's final states and the paths it recorded, as the
// bytes of the doubles (exact).
struct BlockError {
  long block = -1;  // -1: none
  int kind = 0;     // 1 SolverError, 2 Interrupted, 3 InputError, 4 any other
  std::string message;
};

BlockError block_error(std::exception_ptr error, long block) {
  BlockError e;
  e.block = block;
  try {
    std::rethrow_exception(error);
  } catch (const SolverError& x) {
    e.kind = 1, e.message = x.what();
  } catch (const Interrupted& x) {
    e.kind = 2, e.message = x.what();
  } catch (const InputError& x) {
    e.kind = 3, e.message = x.what();
  } catch (const std::exception& x) {
    e.kind = 4, e.message = x.what();
  } catch (...) {
    e.kind = 4, e.message = "Monte Carlo: unknown error";
  }
  return e;
}

[[noreturn]] void throw_block_error(const BlockError& e) {
  switch (e.kind) {
    case 1:
      throw SolverError(e.message);
    case 2:
      throw Interrupted(e.message);
    case 3:
      throw InputError(e.message);
    default:
      throw std::runtime_error(e.message);
  }
}

template <class T>
void put(std::vector<char>& out, const T* values, std::size_t n) {
  const std::size_t at = out.size();
  out.resize(at + n * sizeof(T));
  if (n > 0) std::memcpy(out.data() + at, static_cast<const void*>(values), n * sizeof(T));
}
template <class T>
void put(std::vector<char>& out, const T& value) {
  put(out, &value, 1);
}

struct ByteReader {
  const std::vector<char>& bytes;
  std::size_t at = 0;
  template <class T>
  void get(T* values, std::size_t n) {
    if (at + n * sizeof(T) > bytes.size())
      throw std::runtime_error("Monte Carlo: a process sent fewer bytes than its blocks need");
    std::memcpy(static_cast<void*>(values), bytes.data() + at, n * sizeof(T));
    at += n * sizeof(T);
  }
  template <class T>
  T get() {
    T value;
    get(&value, 1);
    return value;
  }
  BlockError error() {
    BlockError e;
    e.block = static_cast<long>(get<std::int64_t>());
    e.kind = get<std::int32_t>();
    e.message.resize(static_cast<std::size_t>(get<std::int64_t>()));
    get(e.message.data(), e.message.size());
    return e;
  }
};

std::vector<char> pack_error(const BlockError& e) {
  std::vector<char> out;
  put(out, static_cast<std::int64_t>(e.block));
  put(out, static_cast<std::int32_t>(e.kind));
  put(out, static_cast<std::int64_t>(e.message.size()));
  put(out, e.message.data(), e.message.size());
  return out;
}

BlockError unpack_error(const std::vector<char>& bytes) {
  return ByteReader{bytes}.error();
}

struct BlockLayout {
  int nx, M;
  long samples, block_size, paths;
  long first(long blk) const { return blk * block_size; }
  long last(long blk) const { return std::min(samples, first(blk) + block_size); }
};

void pack_block(const BlockLayout& l, long blk, const BlockResult& b, const Eigen::MatrixXd& finals,
                const std::vector<Eigen::MatrixXd>& path_states,
                const Eigen::MatrixXd& path_control_norm, std::vector<char>& out) {
  const long first = l.first(blk), last = l.last(blk);
  put(out, static_cast<std::int64_t>(b.moments.count));
  put(out, b.moments.data.data(), b.moments.data.size());
  put(out, static_cast<std::int64_t>(b.norms.count));
  put(out, b.norms.min.data(), b.norms.min.size());
  put(out, b.norms.max.data(), b.norms.max.size());
  put(out, b.norms.mean.data(), b.norms.mean.size());
  put(out, finals.data() + first * l.nx, static_cast<std::size_t>((last - first) * l.nx));
  for (long i = first; i < std::min(last, l.paths); ++i) {
    put(out, path_states[i].data(), static_cast<std::size_t>(path_states[i].size()));
    for (int k = 0; k < l.M; ++k) put(out, path_control_norm(i, k));
  }
}

void unpack_block(const BlockLayout& l, long blk, ByteReader& in, BlockResult& b,
                  Eigen::MatrixXd& finals, std::vector<Eigen::MatrixXd>& path_states,
                  Eigen::MatrixXd& path_control_norm) {
  const long first = l.first(blk), last = l.last(blk);
  b.moments.count = static_cast<long>(in.get<std::int64_t>());
  in.get(b.moments.data.data(), b.moments.data.size());
  b.norms.count = static_cast<long>(in.get<std::int64_t>());
  in.get(b.norms.min.data(), b.norms.min.size());
  in.get(b.norms.max.data(), b.norms.max.size());
  in.get(b.norms.mean.data(), b.norms.mean.size());
  in.get(finals.data() + first * l.nx, static_cast<std::size_t>((last - first) * l.nx));
  for (long i = first; i < std::min(last, l.paths); ++i) {
    in.get(path_states[i].data(), static_cast<std::size_t>(path_states[i].size()));
    for (int k = 0; k < l.M; ++k) path_control_norm(i, k) = in.get<double>();
  }
}

}  // namespace

void validate(const MonteCarloOptions& options) {
  if (options.samples < 2) throw InputError("--samples must be at least 2");
  if (options.threads < 1) throw InputError("--threads must be at least 1");
  if (options.outputs < 2) throw InputError("--outputs must be at least 2");
  if (options.steps < 1 || options.steps % (options.outputs - 1) != 0)
    throw InputError("--steps must be a positive multiple of --outputs minus 1");
  if (options.paths < 0 || options.paths > options.samples)
    throw InputError("--paths must be between 0 and --samples (" + std::to_string(options.samples) +
                     ")");
}

MonteCarloResult run_monte_carlo(const Ocp& ocp, double tf, const ControlLaw& law,
                                 const MonteCarloOptions& options) {
  validate(options);
  if (!(tf > 0.0)) throw InputError("Monte Carlo: final time must be positive");
  law.validate();
  const auto start = std::chrono::steady_clock::now();

  const int nx = ocp.nx(), nu = ocp.nu();
  const int steps = options.steps, M = options.outputs;
  const double dt = tf / steps;

  // The control law at every step, shared by all samples.
  Eigen::MatrixXd u_steps(nu, steps);
  const std::vector<double> params(law.values.data(), law.values.data() + law.values.size());
  for (int k = 0; k < steps; ++k) {
    const double s = static_cast<double>(k) / steps;
    law.evaluate(s, law.interval_of(s), params.data(), u_steps.col(k).data());
  }
  // The control applied from each snapshot on (the step's), and at tf the law's value there.
  const int stride = steps / (M - 1);
  Eigen::MatrixXd u_snapshots(nu, M);
  for (int k = 0; k + 1 < M; ++k) u_snapshots.col(k) = u_steps.col(k * stride);
  law.evaluate(1.0, law.interval_of(1.0), params.data(), u_snapshots.col(M - 1).data());
  // x0 = m0 + L xi with L L^T = P0 (P0 is only semi-definite in general).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(ocp.data().P0);
  const Eigen::MatrixXd L =
      eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  const Eigen::VectorXd m0 = ocp.data().m0;

  const long N = options.samples;
  const long block_size = std::max<long>(16, (N + 255) / 256);
  const long blocks = (N + block_size - 1) / block_size;
  std::vector<std::unique_ptr<BlockResult>> block_results(blocks);
  Eigen::MatrixXd finals(nx, N);  // by sample index
  // Written by sample index by whichever thread simulates the sample.
  const long paths = options.paths;
  std::vector<Eigen::MatrixXd> path_states(paths, Eigen::MatrixXd(nx, M));
  Eigen::MatrixXd path_control_norm(paths, M);

  const SamplePlan plan{nx,     nu, ocp.nw(),      ocp.nw_max(),   M,
                        stride, dt, std::sqrt(dt), u_steps.data(), u_snapshots.data()};
  const ProcessGroup& group = options.group;
  const int ranks = group.size;
  if (ranks > 1) {
    const GroupOutcome before = group.agree(0);
    if (before.status != 0) throw GroupFailed(before.status);
  }
  // This process's blocks: rank, rank + K, rank + 2K, ...
  const long local_blocks = group.rank < blocks ? (blocks - group.rank + ranks - 1) / ranks : 0;
  const int threads = static_cast<int>(std::min<long>(options.threads, local_blocks));
  // Allocated by the thread that uses it, on its first block.
  std::vector<std::unique_ptr<ThreadScratch>> scratch(std::max(threads, 1));
  std::vector<long> failed_item(std::max(threads, 1), local_blocks);
  // One item per block: its samples in order, into its own accumulators. A
  // sample that leaves the finite numbers ends its block, and parallel_for
  // rethrows the error of the lowest such block: the first such sample, as
  // with one thread.
  auto simulate_block = [&](int item, int t) {
    const long blk = group.rank + static_cast<long>(item) * ranks;
    if (!scratch[t]) scratch[t] = std::make_unique<ThreadScratch>(plan);
    ThreadScratch& s = *scratch[t];
    block_results[blk] = std::make_unique<BlockResult>(nx, M);
    MomentAccumulator& acc = block_results[blk]->moments;
    const long first = blk * block_size, last = std::min(N, first + block_size);
    if (options.lanes) {
      BlockResult& out = *block_results[blk];
      LaneScratch& ls = s.lane;
      for (long i0 = first; i0 < last; i0 += lanes::kWidth) {
        if (stop_requested(options.stop)) throw Interrupted("the Monte Carlo was interrupted");
        std::uint64_t ids[lanes::kWidth];
        for (int l = 0; l < lanes::kWidth; ++l)
          ids[l] = static_cast<std::uint64_t>(std::min(i0 + l, last - 1));
        simulate_lanes(ocp, plan, options.seed, ids, m0, L, ls);
        for (int l = 0; l < lanes::kWidth && i0 + l < last; ++l) {
          const long i = i0 + l;
          check_lane_finite(ocp, plan, l, ls, i);
          ++acc.count;
          accumulate_lane(ocp, plan, l, acc, ls, i < paths ? path_states[i].data() : nullptr);
          out.norms.add(ls.norms.data());
          if (i < paths)
            path_control_norm.row(i) = Eigen::Map<const Eigen::RowVectorXd>(ls.norms.data(), M);
          const Eigen::Map<const Eigen::VectorXd> xf(ls.xl.data(), nx);
          if (!xf.allFinite())
            throw SolverError("Monte Carlo: sample " + std::to_string(i) + " is not finite at tf");
          finals.col(i) = xf;
        }
      }
      return;
    }
    for (long i = first; i < last; ++i) {
      if (stop_requested(options.stop)) throw Interrupted("the Monte Carlo was interrupted");
      SampleStream rng(options.seed, static_cast<std::uint64_t>(i));
      for (int j = 0; j < nx; ++j) s.xi0(j) = rng.normal();
      s.x = m0 + L * s.xi0;
      ++acc.count;
      try {
        simulate_sample(ocp, plan, rng, s.x.data(), acc, s.sample,
                        i < paths ? path_states[i].data() : nullptr);
      } catch (const SolverError& e) {
        throw SolverError("Monte Carlo: sample " + std::to_string(i) + ": " + e.what());
      }
      block_results[blk]->norms.add(s.sample.norms.data());
      if (i < paths)
        path_control_norm.row(i) = Eigen::Map<const Eigen::RowVectorXd>(s.sample.norms.data(), M);
      if (!s.x.allFinite())
        throw SolverError("Monte Carlo: sample " + std::to_string(i) + " is not finite at tf");
      finals.col(i) = s.x;
    }
  };
  if (ranks == 1) {
    parallel_for(static_cast<int>(blocks), threads, simulate_block);
  } else {
    // Every process reaches the exchange, with its blocks or with the error
    // of its lowest failed block; then every process throws the error of the
    // lowest failed block of all.
    BlockError error;
    try {
      parallel_for(static_cast<int>(local_blocks), threads, [&](int item, int t) {
        try {
          simulate_block(item, t);
        } catch (...) {
          failed_item[t] = item;  // a thread's first failure is its last item
          throw;
        }
      });
    } catch (...) {
      const long item = *std::min_element(failed_item.begin(), failed_item.end());
      error = block_error(std::current_exception(), group.rank + item * ranks);
    }
    const BlockLayout layout{nx, M, N, block_size, paths};
    std::vector<char> mine = pack_error(error);
    if (error.block < 0)
      for (long blk = group.rank; blk < blocks; blk += ranks)
        pack_block(layout, blk, *block_results[blk], finals, path_states, path_control_norm, mine);
    const std::vector<std::vector<char>> all = group.all_gather(mine);
    BlockError lowest;
    for (int r = 0; r < ranks; ++r) {
      const BlockError e = unpack_error(all[r]);
      if (e.block >= 0 && (lowest.block < 0 || e.block < lowest.block)) lowest = e;
    }
    if (lowest.block >= 0) throw_block_error(lowest);
    for (int r = 0; r < ranks; ++r) {
      if (r == group.rank) continue;
      ByteReader in{all[r]};
      in.error();
      for (long blk = r; blk < blocks; blk += ranks) {
        block_results[blk] = std::make_unique<BlockResult>(nx, M);
        unpack_block(layout, blk, in, *block_results[blk], finals, path_states, path_control_norm);
      }
    }
  }

  MomentAccumulator total(nx, M);
  NormBand band(M);
  for (const auto& b : block_results) {
    total.merge(b->moments);
    band.merge(b->norms);
  }

  MonteCarloResult r;
  r.options = options;
  r.tf = tf;
  r.dt = dt;
  r.t.resize(M);
  for (int k = 0; k < M; ++k) r.t[k] = tf * k / (M - 1);
  r.mean.resize(nx, M);
  r.cov.resize(M);
  for (int k = 0; k < M; ++k) {
    r.mean.col(k) = Eigen::Map<const Eigen::VectorXd>(total.mean(k), nx);
    r.cov[k] =
        Eigen::Map<const Eigen::MatrixXd>(total.comoment(k), nx, nx) / static_cast<double>(N - 1);
  }
  r.control_norm_min = Eigen::Map<const Eigen::VectorXd>(band.min.data(), M);
  r.control_norm_mean = Eigen::Map<const Eigen::VectorXd>(band.mean.data(), M);
  r.control_norm_max = Eigen::Map<const Eigen::VectorXd>(band.max.data(), M);
  r.path_states = std::move(path_states);
  r.path_control_norm = std::move(path_control_norm);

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
    for (int i = 0; i < nx; ++i)
      if (e.sl_std(i, k) > 0.0)
        e.max_err_mean_over_std =
            std::max(e.max_err_mean_over_std, std::abs(m(i) - mc.mean(i, k)) / e.sl_std(i, k));
  }
  return e;
}

}  // namespace statlin
