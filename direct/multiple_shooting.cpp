#include "direct/multiple_shooting.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <sstream>

#include "core/clock.hpp"
#include "core/errors.hpp"
#include "core/parallel_for.hpp"

namespace statlin {

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// The Ocp has no quadrature state, so the running cost of an interval of
// duration T with constant control u is Simpson's rule on the interval's own
// normalised time, T/6 (l(0) + 4 l(1/2) + l(1)), from CVODES' dense output.
// l is smooth along the exact flow, so the quadrature error is O(h^4) per unit
// time (h the interval length), two orders below the O(h^2) error that
// piecewise-constant controls cost; both methods here share it, so they solve
// the same NLP. The gradient follows from the same sensitivities:
// d l(z(sigma), u)/dp = l_z S(sigma) + l_u du/dp.
//
// S[j] (nz x np) are the sensitivities at sigma_j with respect to np
// parameters, u_col the parameter column of u[0] (the rest follow), T_col that
// of the duration parameter with dT/dp = dT (-1: none).

double simpson_running_cost(const Ocp& ocp, double T, const std::array<const double*, 3>& z,
                            const double* u, const std::array<const Eigen::MatrixXd*, 3>& S,
                            int u_col, int T_col, double dT, Eigen::VectorXd* grad) {
  const int nz = ocp.nz(), nu = ocp.nu();
  Eigen::VectorXd lz(nz), lu(nu);
  double integral = 0.0;
  for (int j = 0; j < 3; ++j) {
    const double l = ocp.running_cost(z[j], u);
    integral += kSimpsonWeights[j] * l;
    if (grad == nullptr) continue;
    ocp.running_cost_gradient(z[j], u, lz.data(), lu.data());
    const double w = T * kSimpsonWeights[j];
    grad->noalias() += w * (S[j]->transpose() * lz);
    grad->segment(u_col, nu) += w * lu;
    if (T_col >= 0) (*grad)(T_col) += dT * kSimpsonWeights[j] * l;
  }
  return T * integral;
}

// Natural magnitudes of z over a trajectory (columns): as the collocation's
// user scaling, means at least 1, off-diagonal covariances the geometric mean
// of their diagonals.
Eigen::VectorXd state_magnitudes(const Ocp& ocp, const Eigen::MatrixXd& Z) {
  const int nz = ocp.nz(), nx = ocp.nx();
  Eigen::VectorXd typ(nz);
  for (int i = 0; i < nz; ++i) typ(i) = std::max(Z.row(i).cwiseAbs().maxCoeff(), 1e-8);
  if (ocp.has_moments()) {
    std::vector<double> diag(nx);
    int k = nx;
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j, ++k)
        if (i == j) diag[i] = typ(k);
    k = nx;
    for (int i = 0; i < nx; ++i)
      for (int j = i; j < nx; ++j, ++k) typ(k) = std::sqrt(diag[i] * diag[j]);
  }
  for (int i = 0; i < nx; ++i) typ(i) = std::max(typ(i), 1.0);
  return typ;
}

IntegratorOptions tight_integration(double rtol, const Eigen::VectorXd& typ) {
  IntegratorOptions io;
  io.rtol = rtol;
  io.atol_vector = rtol * typ.cwiseMax(1e-6);
  return io;
}

void check_guess(const Ocp& ocp, const InitialGuess& g) {
  if (g.s.empty() || g.z.rows() != ocp.nz() || g.u.rows() != ocp.nu() ||
      g.z.cols() != static_cast<Eigen::Index>(g.s.size()) ||
      g.u.cols() != static_cast<Eigen::Index>(g.s.size()))
    throw InputError("initial guess: its shape does not match the problem");
}

}  // namespace

// ---- multiple shooting ------------------------------------------------------

MultipleShootingNlp::MultipleShootingNlp(std::shared_ptr<const Ocp> ocp,
                                         const MultipleShootingOptions& options,
                                         const InitialGuess& guess)
    : ocp_(std::move(ocp)), opt_(options) {
  const Ocp& o = *ocp_;
  nz_ = o.nz();
  nu_ = o.nu();
  nc_ = o.nc();
  nw_ = nz_ + nu_;
  K_ = options.intervals;
  if (K_ < 1) throw InputError("multiple shooting needs at least one interval");
  check_guess(o, guess);
  ds_ = 1.0 / K_;
  free_tf_ = o.data().tf.free;
  tf_fixed_ = o.data().tf.value;
  n_ = K_ * nw_ + nz_ + (free_tf_ ? 1 : 0);
  m_ = K_ * nz_ + (K_ + 1) * nc_;

  // Nodes from the guess; each control from the middle of its interval, the
  // best constant stand-in for a smooth guess, and the held value of a held one.
  x0_.resize(n_);
  Eigen::MatrixXd Z(nz_, K_ + 1);
  for (int k = 0; k <= K_; ++k) {
    const Eigen::VectorXd z = guess_state(guess, k * ds_);
    Z.col(k) = z;
    x0_.segment(z_index(k), nz_) = z;
    if (k == K_) break;
    const Eigen::VectorXd u = guess_control(guess, (k + 0.5) * ds_);
    x0_.segment(u_index(k), nu_) = u.cwiseMax(o.data().u_lower).cwiseMin(o.data().u_upper);
  }
  x0_.segment(0, nz_) = o.initial_state();
  if (free_tf_) x0_(n_ - 1) = std::clamp(guess.tf, o.data().tf.min, o.data().tf.max);
  typ_ = state_magnitudes(o, Z);
  if (opt_.threads < 1) throw InputError("multiple shooting: threads must be at least 1");
  for (int t = 0; t < opt_.threads; ++t)
    integrators_.push_back(
        std::make_unique<CvodesIntegrator>(ocp_, tight_integration(opt_.rtol, typ_)));
  jacobian_entries(nullptr, [&](int r, int c, double) {
    jac_rows_.push_back(r);
    jac_cols_.push_back(c);
  });
  // Hessian structure (lower triangle): each interval's (z_k, u_k) block and
  // its row of tf, z_K's block (terminal cost), and for path constraints at
  // the last node the (z_K, u_{K-1}) block.
  auto entry = [&](int r, int c) {
    if (r < c) std::swap(r, c);
    if (hess_slot_.emplace(std::make_pair(r, c), static_cast<int>(hess_rows_.size())).second) {
      hess_rows_.push_back(r);
      hess_cols_.push_back(c);
    }
  };
  for (int k = 0; k < K_; ++k)
    for (int c = 0; c < nw_; ++c) {
      for (int r = c; r < nw_; ++r) entry(z_index(k) + r, z_index(k) + c);
      if (free_tf_) entry(n_ - 1, z_index(k) + c);
    }
  if (free_tf_) entry(n_ - 1, n_ - 1);
  for (int c = 0; c < nz_; ++c)
    for (int r = c; r < nz_; ++r) entry(z_index(K_) + r, z_index(K_) + c);
  if (nc_ > 0)
    for (int r = 0; r < nz_; ++r)
      for (int c = 0; c < nu_; ++c) entry(z_index(K_) + r, u_index(K_ - 1) + c);
}

int MultipleShootingNlp::hessian_slot(int r, int c) const {
  if (r < c) std::swap(r, c);
  return hess_slot_.at(std::make_pair(r, c));
}

void MultipleShootingNlp::interval_gradients(const double* x, const IntervalFlows& f, double sigma,
                                             const double* lambda,
                                             std::vector<Eigen::VectorXd>& G) const {
  G.resize(K_);
  for (int k = 0; k < K_; ++k) {
    G[k] = sigma * interval_cost_gradient(x, k, f);
    G[k].noalias() -=
        f.S_end[k].transpose() * Eigen::Map<const Eigen::VectorXd>(lambda + k * nz_, nz_);
  }
}

void MultipleShootingNlp::hessian_values(const double* x, double sigma, const double* lambda,
                                         double* values) {
  std::fill(values, values + hess_rows_.size(), 0.0);
  const Eigen::Map<const Eigen::VectorXd> xv(x, n_);
  const int np = nw_ + (free_tf_ ? 1 : 0);
  // The base point's flows are the cache (IPOPT has evaluated the gradient there).
  integrate(x);
  if (cache_failed_) {
    std::fill(values, values + hess_rows_.size(), nan);
    return;
  }
  std::vector<Eigen::VectorXd> G0, G1;
  interval_gradients(x, flows_, sigma, lambda, G0);
  IntervalFlows perturbed;
  // B_k: the Hessian of interval k's Lagrangian in (z_k, u_k, tf), column by
  // column, each variable stepped by hessian_step times its magnitude.
  std::vector<Eigen::MatrixXd> B(K_, Eigen::MatrixXd::Zero(np, np));
  const double rel = opt_.hessian_step;
  for (int j = 0; j < np; ++j) {
    Eigen::VectorXd xp = xv;
    double h;
    if (j < nw_) {
      double m = j < nz_ ? typ_(j) : 0.0;
      for (int k = 0; k < K_; ++k) m = std::max(m, std::abs(xv(z_index(k) + j)));
      h = rel * std::max(m, 1e-8);
      for (int k = 0; k < K_; ++k) xp(z_index(k) + j) += h;
    } else {
      h = rel * std::max(1.0, xv(n_ - 1));
      xp(n_ - 1) += h;
    }
    if (!integrate_intervals(xp.data(), perturbed)) {
      std::fill(values, values + hess_rows_.size(), nan);
      return;
    }
    interval_gradients(xp.data(), perturbed, sigma, lambda, G1);
    for (int k = 0; k < K_; ++k) B[k].col(j) = (G1[k] - G0[k]) / h;
  }
  // G's last entry is d/dT_k, T_k = tf ds.
  for (int k = 0; k < K_; ++k) {
    if (free_tf_) B[k].row(nw_) *= ds_;
    const Eigen::MatrixXd Bs = 0.5 * (B[k] + B[k].transpose());
    for (int c = 0; c < nw_; ++c) {
      for (int r = c; r < nw_; ++r)
        values[hessian_slot(z_index(k) + r, z_index(k) + c)] += Bs(r, c);
      if (free_tf_) values[hessian_slot(n_ - 1, z_index(k) + c)] += Bs(nw_, c);
    }
    if (free_tf_) values[hessian_slot(n_ - 1, n_ - 1)] += Bs(nw_, nw_);
  }
  Eigen::MatrixXd Hphi(nz_, nz_);
  ocp_->terminal_cost_hessian(x + z_index(K_), Hphi.data());
  for (int c = 0; c < nz_; ++c)
    for (int r = c; r < nz_; ++r)
      values[hessian_slot(z_index(K_) + r, z_index(K_) + c)] += sigma * Hphi(r, c);
  if (nc_ > 0) {
    const double* lambda_c = lambda + num_continuity_rows();
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(nz_);
    Eigen::MatrixXd W(nw_, nw_);
    for (int k = 0; k <= K_; ++k) {
      const int ku = std::min(k, K_ - 1);
      ocp_->node_hessian(x + z_index(k), x + u_index(ku), 0.0, zero.data(), lambda_c + k * nc_,
                         W.data());
      auto var = [&](int i) { return i < nz_ ? z_index(k) + i : u_index(ku) + (i - nz_); };
      for (int c = 0; c < nw_; ++c)
        for (int r = 0; r < nw_; ++r)
          if (var(r) >= var(c) && W(r, c) != 0.0) values[hessian_slot(var(r), var(c))] += W(r, c);
    }
  }
}

void MultipleShootingNlp::bounds(double* xl, double* xu, double* gl, double* gu) const {
  const ProblemData& d = ocp_->data();
  std::fill(xl, xl + n_, -inf);
  std::fill(xu, xu + n_, inf);
  for (int k = 0; k < K_; ++k)
    for (int i = 0; i < nu_; ++i)
      xl[u_index(k) + i] = d.u_lower(i), xu[u_index(k) + i] = d.u_upper(i);
  const Eigen::VectorXd z0 = ocp_->initial_state();
  for (int i = 0; i < nz_; ++i) xl[i] = xu[i] = z0(i);
  for (const auto& t : d.target) xl[z_index(K_) + t.index] = xu[z_index(K_) + t.index] = t.value;
  if (free_tf_) xl[n_ - 1] = d.tf.min, xu[n_ - 1] = d.tf.max;
  const int nd = num_continuity_rows();
  std::fill(gl, gl + nd, 0.0);
  std::fill(gu, gu + nd, 0.0);
  std::fill(gl + nd, gl + m_, 0.0);
  std::fill(gu + nd, gu + m_, inf);
}

void MultipleShootingNlp::initial_point(double* x) const {
  std::copy(x0_.data(), x0_.data() + n_, x);
}

bool MultipleShootingNlp::integrate_intervals(const double* x, IntervalFlows& f) {
  const Eigen::Map<const Eigen::VectorXd> xv(x, n_);
  SensitivityRequest request;
  for (int i = 0; i < nz_; ++i) request.initial.push_back(i);
  for (int i = 0; i < nu_; ++i) request.control_values.push_back(i);
  request.tf = free_tf_;
  // Each interval is its own normalised problem of duration tf ds, so that
  // the integrator's laws on [0, 1] serve unchanged.
  const double Tk = tf(x) * ds_;
  static const std::vector<double> output = {0.5, 1.0};
  f.z_mid.resize(K_);
  f.z_end.resize(K_);
  f.S_mid.resize(K_);
  f.S_end.resize(K_);
  try {
    parallel_for(K_, opt_.threads, [&](int k, int thread) {
      const Eigen::VectorXd zk = xv.segment(z_index(k), nz_);
      const ControlLaw law = ControlLaw::constant(xv.segment(u_index(k), nu_));
      Trajectory t;
      try {
        t = integrators_[thread]->integrate(zk, Tk, law, output, request);
      } catch (const SolverError& e) {
        std::ostringstream where;
        where << "interval " << k << " (from t = " << k * Tk
              << " s, the times below within it): " << e.what();
        throw SolverError(where.str());
      }
      f.z_mid[k] = t.z.col(0);
      f.z_end[k] = t.z.col(1);
      f.S_mid[k] = t.sensitivity[0];
      f.S_end[k] = t.sensitivity[1];
    });
  } catch (const std::exception& e) {
    last_failure_ = e.what();
    return false;
  }
  return true;
}

void MultipleShootingNlp::integrate(const double* x) {
  const Eigen::Map<const Eigen::VectorXd> xv(x, n_);
  if (cache_valid_ && cached_x_ == xv) return;
  cached_x_ = xv;
  cache_valid_ = true;
  // IPOPT treats the non-finite values that follow a failure as a failed
  // trial step and backtracks.
  cache_failed_ = !integrate_intervals(x, flows_);
}

Eigen::VectorXd MultipleShootingNlp::interval_cost_gradient(const double* x, int k,
                                                            const IntervalFlows& f) const {
  const int np = nw_ + (free_tf_ ? 1 : 0);
  Eigen::MatrixXd S0 = Eigen::MatrixXd::Zero(nz_, np);
  S0.leftCols(nz_).setIdentity();
  Eigen::VectorXd g = Eigen::VectorXd::Zero(np);
  simpson_running_cost(*ocp_, tf(x) * ds_, {x + z_index(k), f.z_mid[k].data(), f.z_end[k].data()},
                       x + u_index(k), {&S0, &f.S_mid[k], &f.S_end[k]}, nz_, free_tf_ ? nw_ : -1,
                       1.0, &g);
  return g;
}

double MultipleShootingNlp::objective(const double* x) {
  integrate(x);
  if (cache_failed_) return nan;
  const double T = tf(x) * ds_;
  double J = ocp_->terminal_cost(x + z_index(K_));
  for (int k = 0; k < K_; ++k)
    J += simpson_running_cost(*ocp_, T,
                              {x + z_index(k), flows_.z_mid[k].data(), flows_.z_end[k].data()},
                              x + u_index(k), {nullptr, nullptr, nullptr}, 0, -1, 0.0, nullptr);
  return J;
}

void MultipleShootingNlp::objective_gradient(const double* x, double* grad) {
  integrate(x);
  if (cache_failed_) {
    std::fill(grad, grad + n_, nan);
    return;
  }
  std::fill(grad, grad + n_, 0.0);
  for (int k = 0; k < K_; ++k) {
    const Eigen::VectorXd g = interval_cost_gradient(x, k, flows_);
    for (int j = 0; j < nw_; ++j) grad[z_index(k) + j] += g(j);  // z_k, u_k are adjacent
    if (free_tf_) grad[n_ - 1] += ds_ * g(nw_);
  }
  Eigen::VectorXd phi(nz_);
  ocp_->terminal_cost_gradient(x + z_index(K_), phi.data());
  for (int i = 0; i < nz_; ++i) grad[z_index(K_) + i] += phi(i);
}

void MultipleShootingNlp::constraints(const double* x, double* g) {
  integrate(x);
  if (cache_failed_) {
    std::fill(g, g + m_, nan);
    return;
  }
  for (int k = 0; k < K_; ++k)
    for (int i = 0; i < nz_; ++i) g[k * nz_ + i] = x[z_index(k + 1) + i] - flows_.z_end[k](i);
  double* gc = g + num_continuity_rows();
  for (int k = 0; k <= K_ && nc_ > 0; ++k)
    ocp_->path_constraints(x + z_index(k), x + u_index(std::min(k, K_ - 1)), gc + k * nc_);
}

template <class Emit>
void MultipleShootingNlp::jacobian_entries(const double* x, Emit&& emit) {
  const bool values = x != nullptr;
  for (int k = 0; k < K_; ++k) {
    const int r0 = k * nz_;
    const Eigen::MatrixXd* S = values ? &flows_.S_end[k] : nullptr;
    auto s = [&](int i, int j) { return values ? -(*S)(i, j) : 0.0; };
    for (int j = 0; j < nw_; ++j)  // z_k, then u_k
      for (int i = 0; i < nz_; ++i) emit(r0 + i, z_index(k) + j, s(i, j));
    for (int i = 0; i < nz_; ++i) emit(r0 + i, z_index(k + 1) + i, 1.0);
    if (free_tf_)
      for (int i = 0; i < nz_; ++i) emit(r0 + i, n_ - 1, ds_ * s(i, nw_));
  }
  if (nc_ == 0) return;
  Eigen::VectorXd c(nc_);
  Eigen::MatrixXd cz = Eigen::MatrixXd::Zero(nc_, nz_), cu = Eigen::MatrixXd::Zero(nc_, nu_);
  for (int k = 0; k <= K_; ++k) {
    const int r0 = num_continuity_rows() + k * nc_;
    const int ku = std::min(k, K_ - 1);
    if (values)
      ocp_->path_constraint_derivatives(x + z_index(k), x + u_index(ku), c.data(), cz.data(),
                                        cu.data());
    for (int j = 0; j < nz_; ++j)
      for (int i = 0; i < nc_; ++i) emit(r0 + i, z_index(k) + j, cz(i, j));
    for (int j = 0; j < nu_; ++j)
      for (int i = 0; i < nc_; ++i) emit(r0 + i, u_index(ku) + j, cu(i, j));
  }
}

void MultipleShootingNlp::jacobian_values(const double* x, double* values) {
  integrate(x);
  if (cache_failed_) {
    std::fill(values, values + jac_rows_.size(), nan);
    return;
  }
  std::size_t e = 0;
  jacobian_entries(x, [&](int, int, double v) { values[e++] = v; });
}

Eigen::MatrixXd MultipleShootingNlp::dense_jacobian(const double* x) {
  std::vector<double> v(jac_rows_.size());
  jacobian_values(x, v.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m_, n_);
  for (std::size_t e = 0; e < v.size(); ++e) J(jac_rows_[e], jac_cols_[e]) += v[e];
  return J;
}

Eigen::VectorXd MultipleShootingNlp::midpoint_state(const double* x, int k) {
  integrate(x);
  if (cache_failed_) return Eigen::VectorXd::Constant(nz_, nan);
  return flows_.z_mid.at(k);
}

void MultipleShootingNlp::typical_magnitudes(double& objective, std::vector<double>& xs,
                                             std::vector<double>& gs) const {
  if (!opt_.ipopt.user_scaling) return;
  xs.assign(n_, 1.0);
  for (int k = 0; k <= K_; ++k)
    for (int i = 0; i < nz_; ++i) xs[z_index(k) + i] = typ_(i);
  if (free_tf_) xs[n_ - 1] = std::max(1.0, x0_(n_ - 1));
  // Each control by its largest magnitude over the starting point (1 where it
  // is zero throughout). L-BFGS starts from a multiple of the identity in the
  // scaled variables: feedback gains of 1e-3 /m under a penalty of 1e8 have a
  // curvature 1e8 times that of the thrust command unless scaled.
  if (opt_.scale_controls)
    for (int i = 0; i < nu_; ++i) {
      double m = 0.0;
      for (int k = 0; k < K_; ++k) m = std::max(m, std::abs(x0_(u_index(k) + i)));
      const double scale = m > 0.0 ? m : 1.0;
      for (int k = 0; k < K_; ++k) xs[u_index(k) + i] = scale;
    }
  gs.assign(m_, 1.0);
  for (int k = 0; k < K_; ++k)
    for (int i = 0; i < nz_; ++i) gs[k * nz_ + i] = typ_(i);
  auto* self = const_cast<MultipleShootingNlp*>(this);
  const double f0 = self->objective(x0_.data());
  objective = std::isfinite(f0) ? std::max(1.0, std::abs(f0)) : 1.0;
}

DirectSolution solve_multiple_shooting(std::shared_ptr<const Ocp> ocp,
                                       const MultipleShootingOptions& options,
                                       const InitialGuess* guess) {
  const int K = options.intervals;
  if (K < 1) throw InputError("multiple shooting needs at least one interval");
  const InitialGuess start = guess != nullptr ? *guess : default_initial_guess(ocp, K + 1);
  MultipleShootingNlp nlp(ocp, options, start);
  IpoptOptions io = options.ipopt;
  io.exact_hessian = options.difference_hessian;
  const NlpResult r = solve_with_ipopt(nlp, io);

  const int nz = ocp->nz(), nu = ocp->nu(), nc = ocp->nc();
  const double* x = r.x.data();
  DirectSolution sol;
  sol.method = "multiple-shooting";
  sol.scheme = "cvodes";
  sol.control_interpolation = Interpolation::piecewise_constant;
  sol.tf = nlp.tf(x);
  sol.summary = r.summary;
  sol.s = uniform_grid(K + 1);
  sol.z.resize(nz, K + 1);
  sol.u.resize(nu, K + 1);
  for (int k = 0; k <= K; ++k) {
    sol.z.col(k) = r.x.segment(nlp.z_index(k), nz);
    sol.u.col(k) = r.x.segment(nlp.u_index(std::min(k, K - 1)), nu);
  }

  // The cost split on Simpson's points, interval by interval (each with its
  // own control; the shared end points appear twice).
  Eigen::MatrixXd zq(nz, 3 * K), uq(nu, 3 * K);
  std::vector<double> w(3 * K);
  for (int k = 0; k < K; ++k) {
    zq.col(3 * k) = sol.z.col(k);
    zq.col(3 * k + 1) = nlp.midpoint_state(x, k);
    zq.col(3 * k + 2) = sol.z.col(k + 1);
    for (int j = 0; j < 3; ++j) {
      uq.col(3 * k + j) = sol.u.col(k);
      w[3 * k + j] = kSimpsonWeights[j] / K;
    }
  }
  sol.cost = cost_split(*ocp, sol.tf, zq, uq, w);

  // Stationarity of f + lambda.g in z_{k+1} is the discrete adjoint equation
  // nu_k = S_{k+1}^T nu_{k+1} - (running cost and path terms), with
  // nu_{K-1} = -Phi_z on the free components: nu_k is lambda(t_{k+1}). At the
  // fixed z_0 the same recursion, one step further, gives lambda(0) as minus
  // the Lagrangian gradient without the (absent) identity term.
  sol.costate = Eigen::MatrixXd::Constant(nz, K + 1, nan);
  if (r.lambda.size() == nlp.num_constraints()) {
    for (int k = 0; k < K; ++k) sol.costate.col(k + 1) = r.lambda.segment(k * nz, nz);
    Eigen::VectorXd grad(nlp.num_variables());
    nlp.objective_gradient(x, grad.data());
    const Eigen::VectorXd dL = grad + nlp.dense_jacobian(x).transpose() * r.lambda;
    sol.costate.col(0) = -dL.head(nz);
  }
  sol.costate0 = sol.costate.col(0);
  sol.path_constraints.resize(nc, K + 1);
  for (int k = 0; k <= K && nc > 0; ++k)
    ocp->path_constraints(sol.z.col(k).data(), sol.u.col(k).data(),
                          sol.path_constraints.col(k).data());
  return sol;
}

// ---- single shooting with NLopt SLSQP --------------------------------------

namespace {

// Unknowns xi = (u_k / u_scale, tf / tf_scale): SLSQP's quasi-Newton update
// and its tolerances are unit-blind, so every unknown is made O(1).
class SingleShooting {
 public:
  SingleShooting(std::shared_ptr<const Ocp> ocp, int K, const InitialGuess& guess, double rtol)
      : ocp_(std::move(ocp)), K_(K) {
    const Ocp& o = *ocp_;
    nz_ = o.nz();
    nu_ = o.nu();
    nc_ = o.nc();
    free_tf_ = o.data().tf.free;
    tf_fixed_ = o.data().tf.value;
    nt_ = static_cast<int>(o.data().target.size());
    n_ = nu_ * K_ + (free_tf_ ? 1 : 0);
    law_.interpolation = Interpolation::piecewise_constant;
    law_.knots = uniform_grid(K_ + 1);
    law_.values.resize(nu_, K_);
    output_ = uniform_grid(2 * K_ + 1);
    for (int p = 0; p < nu_ * K_; ++p) request_.control_values.push_back(p);
    request_.tf = free_tf_;
    scale_.resize(n_);
    xi0_.resize(n_);
    for (int k = 0; k < K_; ++k) {
      const Eigen::VectorXd u = guess_control(guess, (k + 0.5) / K_)
                                    .cwiseMax(o.data().u_lower)
                                    .cwiseMin(o.data().u_upper);
      for (int i = 0; i < nu_; ++i) {
        scale_(k * nu_ + i) = std::max(1.0, std::abs(o.data().u_guess(i)));
        xi0_(k * nu_ + i) = u(i) / scale_(k * nu_ + i);
      }
    }
    if (free_tf_) {
      const double tf0 = std::clamp(guess.tf, o.data().tf.min, o.data().tf.max);
      scale_(n_ - 1) = std::max(1.0, tf0);
      xi0_(n_ - 1) = tf0 / scale_(n_ - 1);
    }
    typ_ = state_magnitudes(o, guess.z);
    integrator_ = std::make_unique<CvodesIntegrator>(ocp_, tight_integration(rtol, typ_));
  }

  int n() const { return n_; }
  int num_targets() const { return nt_; }
  int num_path_rows() const { return (K_ + 1) * nc_; }
  const Eigen::VectorXd& start() const { return xi0_; }
  const Eigen::VectorXd& scale() const { return scale_; }
  double tf_of(const double* xi) const {
    return free_tf_ ? xi[n_ - 1] * scale_(n_ - 1) : tf_fixed_;
  }

  // Cost, target residuals (in units of the state's magnitude) and path
  // constraints with their gradients in xi; once per new xi.
  void evaluate(const double* xi) {
    const Eigen::Map<const Eigen::VectorXd> x(xi, n_);
    if (valid_ && cached_ == x) return;
    const auto start = Clock::now();
    valid_ = false;
    for (int k = 0; k < K_; ++k)
      for (int i = 0; i < nu_; ++i) law_.values(i, k) = xi[k * nu_ + i] * scale_(k * nu_ + i);
    const double tf = tf_of(xi);
    traj_ = integrator_->integrate(ocp_->initial_state(), tf, law_, output_, request_);
    const int np = n_;  // parameters in the integrator's order: control values, tf
    const double h = 1.0 / K_;
    const int T_col = free_tf_ ? n_ - 1 : -1;
    Eigen::VectorXd g = Eigen::VectorXd::Zero(np);
    const Eigen::VectorXd zf = traj_.z.col(2 * K_);
    J_ = ocp_->terminal_cost(zf.data());
    Eigen::VectorXd phi(nz_);
    ocp_->terminal_cost_gradient(zf.data(), phi.data());
    g.noalias() += traj_.sensitivity[2 * K_].transpose() * phi;
    for (int k = 0; k < K_; ++k) {
      const double* u = law_.values.col(k).data();
      J_ += simpson_running_cost(
          *ocp_, tf * h,
          {traj_.z.col(2 * k).data(), traj_.z.col(2 * k + 1).data(), traj_.z.col(2 * k + 2).data()},
          u,
          {&traj_.sensitivity[2 * k], &traj_.sensitivity[2 * k + 1], &traj_.sensitivity[2 * k + 2]},
          k * nu_, T_col, h, &g);
    }
    dJ_ = g.cwiseProduct(scale_);

    h_.resize(nt_);
    dh_.resize(nt_, n_);
    for (int t = 0; t < nt_; ++t) {
      const auto& target = ocp_->data().target[t];
      const double s = typ_(target.index);
      h_(t) = (zf(target.index) - target.value) / s;
      dh_.row(t) = traj_.sensitivity[2 * K_].row(target.index).cwiseProduct(scale_.transpose()) / s;
    }

    c_.resize(num_path_rows());
    dc_ = Eigen::MatrixXd::Zero(num_path_rows(), n_);
    Eigen::MatrixXd cz(nc_, nz_), cu(nc_, nu_);
    for (int k = 0; k <= K_ && nc_ > 0; ++k) {
      const int ku = std::min(k, K_ - 1);
      ocp_->path_constraint_derivatives(traj_.z.col(2 * k).data(), law_.values.col(ku).data(),
                                        c_.data() + k * nc_, cz.data(), cu.data());
      auto rows = dc_.middleRows(k * nc_, nc_);
      rows.noalias() += cz * traj_.sensitivity[2 * k];
      rows.middleCols(ku * nu_, nu_) += cu;
      rows = rows * scale_.asDiagonal();
    }
    cached_ = x;
    valid_ = true;
    ++evaluations_;
    eval_s_ += std::chrono::duration<double>(Clock::now() - start).count();
  }

  double J_ = 0.0;
  Eigen::VectorXd dJ_, h_, c_;
  Eigen::MatrixXd dh_, dc_;
  Trajectory traj_;
  ControlLaw law_;
  int evaluations_ = 0;
  double eval_s_ = 0.0;
  std::string error_;  // why the last evaluation failed

 private:
  std::shared_ptr<const Ocp> ocp_;
  int K_, nz_ = 0, nu_ = 0, nc_ = 0, nt_ = 0, n_ = 0;
  bool free_tf_ = true;
  double tf_fixed_ = 1.0;
  std::vector<double> output_;
  SensitivityRequest request_;
  Eigen::VectorXd scale_, xi0_, typ_, cached_;
  bool valid_ = false;
  std::unique_ptr<CvodesIntegrator> integrator_;
};

struct SlsqpData {
  SingleShooting* problem;
  double objective_scale;
};

// NLopt swallows a callback's exception and reports only a generic failure,
// so the reason is kept here and NLopt is stopped explicitly.
bool evaluate_or_stop(SingleShooting& p, const double* x) {
  try {
    p.evaluate(x);
    return true;
  } catch (const std::exception& e) {
    p.error_ = e.what();
    throw nlopt::forced_stop();
  }
}

double slsqp_objective(unsigned n, const double* x, double* grad, void* data) {
  auto& d = *static_cast<SlsqpData*>(data);
  evaluate_or_stop(*d.problem, x);
  if (grad)
    for (unsigned j = 0; j < n; ++j) grad[j] = d.problem->dJ_(j) / d.objective_scale;
  return d.problem->J_ / d.objective_scale;
}

void slsqp_targets(unsigned m, double* result, unsigned n, const double* x, double* grad,
                   void* data) {
  auto& p = *static_cast<SlsqpData*>(data)->problem;
  evaluate_or_stop(p, x);
  for (unsigned i = 0; i < m; ++i) {
    result[i] = p.h_(i);
    for (unsigned j = 0; grad && j < n; ++j) grad[i * n + j] = p.dh_(i, j);
  }
}

// NLopt's inequalities are fc(x) <= 0: fc = -c.
void slsqp_path(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto& p = *static_cast<SlsqpData*>(data)->problem;
  evaluate_or_stop(p, x);
  for (unsigned i = 0; i < m; ++i) {
    result[i] = -p.c_(i);
    for (unsigned j = 0; grad && j < n; ++j) grad[i * n + j] = -p.dc_(i, j);
  }
}

std::string nlopt_result_name(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "NLOPT_SUCCESS";
    case nlopt::STOPVAL_REACHED:
      return "NLOPT_STOPVAL_REACHED";
    case nlopt::FTOL_REACHED:
      return "NLOPT_FTOL_REACHED";
    case nlopt::XTOL_REACHED:
      return "NLOPT_XTOL_REACHED";
    case nlopt::MAXEVAL_REACHED:
      return "NLOPT_MAXEVAL_REACHED";
    case nlopt::MAXTIME_REACHED:
      return "NLOPT_MAXTIME_REACHED";
    default:
      return "NLOPT_result_" + std::to_string(static_cast<int>(r));
  }
}

}  // namespace

DirectSolution solve_single_shooting_nlopt(std::shared_ptr<const Ocp> ocp, int intervals,
                                           double tol, int max_eval, const InitialGuess* guess) {
  const int K = intervals;
  if (K < 1) throw InputError("single shooting needs at least one interval");
  const InitialGuess start = guess != nullptr ? *guess : default_initial_guess(ocp, K + 1);
  check_guess(*ocp, start);
  SingleShooting p(ocp, K, start, 1e-10);
  const int n = p.n();
  const ProblemData& d = ocp->data();

  std::vector<double> lower(n), upper(n);
  for (int k = 0; k < K; ++k)
    for (int i = 0; i < ocp->nu(); ++i) {
      const int j = k * ocp->nu() + i;
      lower[j] = d.u_lower(i) / p.scale()(j);
      upper[j] = d.u_upper(i) / p.scale()(j);
    }
  if (d.tf.free) {
    lower[n - 1] = d.tf.min / p.scale()(n - 1);
    upper[n - 1] = d.tf.max / p.scale()(n - 1);
  }

  DirectSolution sol;
  sol.method = "single-shooting";
  sol.scheme = "cvodes";
  sol.control_interpolation = Interpolation::piecewise_constant;
  sol.summary.solver = "NLopt SLSQP";
  std::vector<double> xi(p.start().data(), p.start().data() + n);
  const auto t0 = Clock::now();
  SlsqpData data{&p, 1.0};
  double f = nan;
  try {
    p.evaluate(xi.data());
    data.objective_scale = std::max(1.0, std::abs(p.J_));
    nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(n));
    opt.set_lower_bounds(lower);
    opt.set_upper_bounds(upper);
    opt.set_min_objective(slsqp_objective, &data);
    const double feas = 1e-10;
    if (p.num_targets() > 0)
      opt.add_equality_mconstraint(slsqp_targets, &data,
                                   std::vector<double>(p.num_targets(), feas));
    if (p.num_path_rows() > 0)
      opt.add_inequality_mconstraint(slsqp_path, &data,
                                     std::vector<double>(p.num_path_rows(), feas));
    opt.set_ftol_rel(tol);
    opt.set_xtol_rel(tol);
    opt.set_maxeval(max_eval);
    const nlopt::result r = opt.optimize(xi, f);
    sol.summary.termination = nlopt_result_name(r);
    sol.summary.converged = r == nlopt::SUCCESS || r == nlopt::FTOL_REACHED ||
                            r == nlopt::XTOL_REACHED || r == nlopt::STOPVAL_REACHED;
  } catch (const nlopt::forced_stop&) {
    sol.summary.termination = "stopped: " + p.error_;
  } catch (const nlopt::roundoff_limited&) {
    sol.summary.termination = "NLOPT_ROUNDOFF_LIMITED";
  } catch (const std::exception& e) {
    sol.summary.termination = std::string("NLopt failed: ") + e.what();
  }
  sol.summary.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  sol.summary.function_eval_s = p.eval_s_;
  sol.summary.iterations = p.evaluations_;

  // The reported solution is re-evaluated at NLopt's final point.
  const int nz = ocp->nz(), nu = ocp->nu(), nc = ocp->nc();
  sol.s = uniform_grid(K + 1);
  sol.tf = p.tf_of(xi.data());
  sol.z = Eigen::MatrixXd::Constant(nz, K + 1, nan);
  sol.u.resize(nu, K + 1);
  for (int k = 0; k <= K; ++k)
    for (int i = 0; i < nu; ++i) {
      const int j = std::min(k, K - 1) * nu + i;
      sol.u(i, k) = xi[j] * p.scale()(j);
    }
  sol.costate = Eigen::MatrixXd::Constant(nz, K + 1, nan);
  sol.costate0 = sol.costate.col(0);
  sol.path_constraints = Eigen::MatrixXd::Constant(nc, K + 1, nan);
  try {
    p.evaluate(xi.data());
  } catch (const std::exception& e) {
    sol.summary.converged = false;
    sol.summary.termination += "; final point not integrable: " + std::string(e.what());
    return sol;
  }
  for (int k = 0; k <= K; ++k) sol.z.col(k) = p.traj_.z.col(2 * k);
  for (int k = 0; k <= K && nc > 0; ++k) sol.path_constraints.col(k) = p.c_.segment(k * nc, nc);
  double violation = p.h_.size() ? p.h_.cwiseAbs().maxCoeff() : 0.0;
  if (p.c_.size()) violation = std::max(violation, (-p.c_).maxCoeff());
  sol.summary.objective = p.J_;
  sol.summary.constraint_violation = violation;
  sol.summary.dual_infeasibility = nan;  // SLSQP does not report its multipliers
  // SLSQP can stop on a small step at an infeasible point: converged means feasible too.
  if (!(violation <= 1e-6)) sol.summary.converged = false;

  Eigen::MatrixXd zq(nz, 3 * K), uq(nu, 3 * K);
  std::vector<double> w(3 * K);
  for (int k = 0; k < K; ++k)
    for (int j = 0; j < 3; ++j) {
      zq.col(3 * k + j) = p.traj_.z.col(2 * k + j);
      uq.col(3 * k + j) = sol.u.col(k);
      w[3 * k + j] = kSimpsonWeights[j] / K;
    }
  sol.cost = cost_split(*ocp, sol.tf, zq, uq, w);
  return sol;
}

}  // namespace statlin
