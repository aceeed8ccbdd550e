#include "direct/collocation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <sstream>

#include "core/errors.hpp"
#include "core/parallel_for.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "moments/packing.hpp"

namespace statlin {

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

// A block of nz defect rows:  sum_lin c z_p  -  tf sum_F beta F(z_e, u_e)  = 0,
// where each right-hand side term is an evaluation e: the state of one point
// with the control of one point. They are the same point except under the
// zero-order hold, where interval k uses u_k at both ends: F(z_{k+1}, u_k).
struct Defect {
  std::vector<std::pair<int, double>> linear;  // (point, c)
  std::vector<std::pair<int, double>> rhs;     // (evaluation, beta)
};

struct Evaluation {
  int z_point, u_point;
};

// The transcription as a sparse NLP. Variables are grouped per collocation
// point, x = [z_0, u_0, z_1, u_1, ..., tf], so the Jacobian is block banded.
class CollocationNlp final : public NlpProblem {
 public:
  CollocationNlp(std::shared_ptr<const Ocp> ocp, const DirectOptions& options,
                 const InitialGuess& guess)
      : ocp_(std::move(ocp)), opt_(options) {
    const Ocp& o = *ocp_;
    nz_ = o.nz();
    nu_ = o.nu();
    nc_ = o.nc();
    nw_ = nz_ + nu_;
    const int N = options.mesh.empty() ? options.nodes : static_cast<int>(options.mesh.size());
    if (N < 3) throw InputError("--nodes must be at least 3");
    node_s_ = options.mesh.empty() ? uniform_grid(N) : options.mesh;
    if (node_s_.front() != 0.0 || node_s_.back() != 1.0 ||
        std::adjacent_find(node_s_.begin(), node_s_.end(), std::greater_equal<>()) != node_s_.end())
      throw std::invalid_argument("collocation: the mesh must increase from 0 to 1");
    // Interval lengths in s: on the uniform grid exactly 1 / (N - 1) (not a
    // difference of two nodes), so that a uniform mesh keeps its bits.
    std::vector<double> h(static_cast<std::size_t>(N - 1), 1.0 / (N - 1));
    if (!options.mesh.empty())
      for (int k = 0; k + 1 < N; ++k) h[k] = node_s_[k + 1] - node_s_[k];
    hs_ = options.scheme == Scheme::hermite_simpson;
    hold_ = options.scheme == Scheme::trapezoidal_hold;
    points_ = hs_ ? 2 * N - 1 : N;
    free_tf_ = o.data().tf.free;
    // Every point is evaluated with its own control (the path constraints need
    // it); the hold adds F(z_{k+1}, u_k) per interval.
    for (int p = 0; p < points_; ++p) evaluations_.push_back({p, p});
    if (hold_)
      for (int k = 0; k + 1 < N; ++k) evaluations_.push_back({k + 1, k});
    weight_.assign(evaluations_.size(), 0.0);
    for (int k = 0; k + 1 < N; ++k) {
      const double ds = h[k];
      if (hold_) {
        const int right = points_ + k;  // (z_{k+1}, u_k)
        defects_.push_back({{{k + 1, 1.0}, {k, -1.0}}, {{k, ds / 2}, {right, ds / 2}}});
        weight_[k] += ds / 2;
        weight_[right] += ds / 2;
      } else if (!hs_) {
        defects_.push_back({{{k + 1, 1.0}, {k, -1.0}}, {{k, ds / 2}, {k + 1, ds / 2}}});
        weight_[k] += ds / 2;
        weight_[k + 1] += ds / 2;
      } else {
        const int a = 2 * k, c = 2 * k + 1, b = 2 * k + 2;
        // Simpson: z_b - z_a - (h/6)(F_a + 4 F_c + F_b);
        // Hermite: z_c - (z_a + z_b)/2 - (h/8)(F_a - F_b).
        defects_.push_back({{{b, 1.0}, {a, -1.0}}, {{a, ds / 6}, {c, 4 * ds / 6}, {b, ds / 6}}});
        defects_.push_back({{{c, 1.0}, {a, -0.5}, {b, -0.5}}, {{a, ds / 8}, {b, -ds / 8}}});
        weight_[a] += ds / 6;
        weight_[c] += 4 * ds / 6;
        weight_[b] += ds / 6;
      }
    }
    for (int p = 0; p < points_; ++p)
      if (!hs_ || p % 2 == 0) constrained_points_.push_back(p);
    eval_defects_.resize(evaluations_.size());
    for (int d = 0; d < static_cast<int>(defects_.size()); ++d)
      for (auto [e, beta] : defects_[d].rhs) eval_defects_[e].push_back({d, beta});
    // The last node's control is not used by any interval under the hold: tie
    // it to the last interval's, u_{N-1} = u_{N-2}, so that it is determined
    // and the path constraints at tf see the control actually applied.
    ntie_ = hold_ ? nu_ : 0;

    n_ = points_ * nw_ + (free_tf_ ? 1 : 0);
    if (o.has_moments() && options.covariance_minors) {
      const int nx = o.nx();
      for (int i = 0; i < nx; ++i)
        for (int j = i + 1; j < nx; ++j)
          minors_.push_back({nx + packed_index(i, i, nx), nx + packed_index(j, j, nx),
                             nx + packed_index(i, j, nx)});
    }
    nminor_ = static_cast<int>(minors_.size());
    m_ = static_cast<int>(defects_.size()) * nz_ +
         static_cast<int>(constrained_points_.size()) * (nc_ + nminor_) + ntie_;
    // Start: the guess interpolated onto the collocation points.
    x0_.resize(n_);
    for (int p = 0; p < points_; ++p) point_s_.push_back(point_time(p));
    for (int p = 0; p < points_; ++p) {
      const double s = point_s_[p];
      x0_.segment(p * nw_, nz_) = guess_state(guess, s);
      // Held: u_k acts on [s_k, s_{k+1}], so take the guess in the middle of
      // it (the last node is tied to the last interval's control).
      const int k = std::min(p, N - 2);
      const double su = !hold_ ? s : p + 1 < N ? s + h[k] / 2 : s - h[k] / 2;
      x0_.segment(p * nw_ + nz_, nu_) = guess_control(guess, su);
    }
    if (free_tf_) x0_(n_ - 1) = std::clamp(guess.tf, o.data().tf.min, o.data().tf.max);
    probe_sparsity();
    build_jacobian_structure();
    build_hessian_structure();
    tf_fixed_ = o.data().tf.value;
    scratch_.resize(evaluations_.size());
  }

  int num_variables() const override { return n_; }
  int num_constraints() const override { return m_; }

  std::string describe_nonfinite(const double* x) const override {
    const Ocp& o = *ocp_;
    const double tf_x = tf(x);
    const std::vector<std::string> names = o.state_column_names();
    const std::vector<std::string> controls = o.control_column_names();
    std::vector<double> dz(static_cast<std::size_t>(nz_));
    for (const Evaluation& e : evaluations_) {
      const double* z = x + static_cast<std::ptrdiff_t>(e.z_point) * nw_;
      const double* u = x + static_cast<std::ptrdiff_t>(e.u_point) * nw_ + nz_;
      std::ostringstream at;
      at << " at t = " << tf_x * point_s_[e.z_point] << " s";
      for (int i = 0; i < nz_; ++i)
        if (!std::isfinite(z[i])) return "the state " + names[i] + " is not finite" + at.str();
      for (int i = 0; i < nu_; ++i)
        if (!std::isfinite(u[i])) return "the control " + controls[i] + " is not finite" + at.str();
      o.rhs(z, u, dz.data());
      for (int i = 0; i < nz_; ++i)
        if (!std::isfinite(dz[i]))
          return "the right-hand side is not finite" + at.str() + ": the derivative of " + names[i];
    }
    return {};
  }
  int points() const { return points_; }
  // The nodes in normalised time (N of them; the Hermite–Simpson midpoints are not nodes).
  const std::vector<double>& node_times() const { return node_s_; }
  bool hermite_simpson() const { return hs_; }
  bool hold() const { return hold_; }
  const std::vector<Evaluation>& evaluations() const { return evaluations_; }
  int num_evaluations() const { return static_cast<int>(evaluations_.size()); }
  // Quadrature weights of the evaluations (sum 1).
  const std::vector<double>& weights() const { return weight_; }
  int num_defect_rows() const { return static_cast<int>(defects_.size()) * nz_; }
  // Rows: defects, then path constraints, then the covariance minors.
  int first_minor_row() const {
    return num_defect_rows() + static_cast<int>(constrained_points_.size()) * nc_;
  }
  int first_tie_row() const { return m_ - ntie_; }
  double tf(const double* x) const { return free_tf_ ? x[n_ - 1] : tf_fixed_; }

  void bounds(double* xl, double* xu, double* gl, double* gu) const override {
    const ProblemData& d = ocp_->data();
    const Eigen::VectorXd z0 = ocp_->initial_state();
    for (int p = 0; p < points_; ++p) {
      double* l = xl + p * nw_;
      double* u = xu + p * nw_;
      for (int i = 0; i < nz_; ++i) l[i] = -inf, u[i] = inf;
      // Variances cannot be negative. Every exact P satisfies this, so the
      // continuous problem is unchanged; without it the NLP lowers tr(Q P) by
      // gains for which the scheme's P (not the true one) goes indefinite.
      if (ocp_->has_moments())
        for (int i = 0; i < ocp_->nx(); ++i) l[ocp_->nx() + packed_index(i, i, ocp_->nx())] = 0.0;
      for (int i = 0; i < nu_; ++i) l[nz_ + i] = d.u_lower(i), u[nz_ + i] = d.u_upper(i);
      for (int i : opt_.frozen_controls) l[nz_ + i] = u[nz_ + i] = x0_(p * nw_ + nz_ + i);
    }
    for (int i = 0; i < nz_; ++i) xl[i] = xu[i] = z0(i);
    const int last = (points_ - 1) * nw_;
    for (const auto& t : d.target) xl[last + t.index] = xu[last + t.index] = t.value;
    if (free_tf_) xl[n_ - 1] = d.tf.min, xu[n_ - 1] = d.tf.max;
    const int nd = num_defect_rows();
    for (int r = 0; r < nd; ++r) gl[r] = gu[r] = 0.0;
    for (int r = nd; r < m_; ++r) gl[r] = 0.0, gu[r] = inf;
    for (int r = first_tie_row(); r < m_; ++r) gl[r] = gu[r] = 0.0;
  }

  void initial_point(double* x) const override { std::copy(x0_.data(), x0_.data() + n_, x); }

  double objective(const double* x) override {
    const double T = tf(x);
    double J = ocp_->terminal_cost(x + (points_ - 1) * nw_);
    for (std::size_t e = 0; e < evaluations_.size(); ++e)
      if (weight_[e] != 0.0) J += T * weight_[e] * ocp_->running_cost(ze(x, e), ue(x, e));
    return J;
  }

  void objective_gradient(const double* x, double* grad) override {
    std::fill(grad, grad + n_, 0.0);
    const double T = tf(x);
    std::vector<double> lz(nz_), lu(nu_);
    double dtf = 0.0;
    for (std::size_t e = 0; e < evaluations_.size(); ++e) {
      if (weight_[e] == 0.0) continue;
      ocp_->running_cost_gradient(ze(x, e), ue(x, e), lz.data(), lu.data());
      const double w = T * weight_[e];
      const int zb = evaluations_[e].z_point * nw_, ub = evaluations_[e].u_point * nw_ + nz_;
      for (int i = 0; i < nz_; ++i) grad[zb + i] += w * lz[i];
      for (int i = 0; i < nu_; ++i) grad[ub + i] += w * lu[i];
      dtf += weight_[e] * ocp_->running_cost(ze(x, e), ue(x, e));
    }
    std::vector<double> phi(nz_);
    ocp_->terminal_cost_gradient(zp(x, points_ - 1), phi.data());
    for (int i = 0; i < nz_; ++i) grad[(points_ - 1) * nw_ + i] += phi[i];
    if (free_tf_) grad[n_ - 1] = dtf;
  }

  void constraints(const double* x, double* g) override {
    const double T = tf(x);
    parallel_for(num_evaluations(), opt_.threads, [&](int e, int) {
      if (eval_defects_[e].empty()) return;
      scratch_[e].F.resize(nz_);
      ocp_->rhs(ze(x, e), ue(x, e), scratch_[e].F.data());
    });
    for (int d = 0; d < static_cast<int>(defects_.size()); ++d) {
      Eigen::Map<Eigen::VectorXd> gd(g + d * nz_, nz_);
      gd.setZero();
      for (auto [p, c] : defects_[d].linear)
        gd += c * Eigen::Map<const Eigen::VectorXd>(zp(x, p), nz_);
      for (auto [p, beta] : defects_[d].rhs) gd -= (T * beta) * scratch_[p].F;
    }
    double* gc = g + num_defect_rows();
    for (std::size_t q = 0; q < constrained_points_.size(); ++q) {
      const int p = constrained_points_[q];
      if (nc_ > 0) ocp_->path_constraints(zp(x, p), up(x, p), gc + q * nc_);
    }
    double* gm = g + first_minor_row();
    for (std::size_t q = 0; q < constrained_points_.size(); ++q) {
      const double* z = zp(x, constrained_points_[q]);
      for (int k = 0; k < nminor_; ++k) {
        const Minor& mi = minors_[k];
        gm[q * nminor_ + k] = z[mi.ii] * z[mi.jj] - z[mi.ij] * z[mi.ij];
      }
    }
    for (int i = 0; i < ntie_; ++i)
      g[first_tie_row() + i] = up(x, points_ - 1)[i] - up(x, points_ - 2)[i];
  }

  const std::vector<int>& jacobian_rows() const override { return jac_rows_; }
  const std::vector<int>& jacobian_cols() const override { return jac_cols_; }

  void jacobian_values(const double* x, double* values) override {
    const double T = tf(x);
    std::fill(values, values + jac_rows_.size(), 0.0);
    parallel_for(num_evaluations(), opt_.threads, [&](int e, int) {
      if (eval_defects_[e].empty()) return;
      auto& s = scratch_[e];
      s.F.resize(nz_);
      s.Fz.resize(nz_, nz_);
      s.Fu.resize(nz_, nu_);
      ocp_->rhs_derivatives(ze(x, e), ue(x, e), s.F.data(), s.Fz.data(), s.Fu.data());
    });
    for (int d = 0; d < static_cast<int>(defects_.size()); ++d) {
      const auto& idx = defect_index_[d];
      for (std::size_t t = 0; t < defects_[d].linear.size(); ++t) {
        const double c = defects_[d].linear[t].second;
        for (int i = 0; i < nz_; ++i) values[idx.linear[t][i]] += c;
      }
      for (std::size_t t = 0; t < defects_[d].rhs.size(); ++t) {
        const auto [p, beta] = defects_[d].rhs[t];
        const auto& s = scratch_[p];
        const auto& block = idx.rhs[t];
        for (int j = 0; j < nz_; ++j)
          for (int i = 0; i < nz_; ++i) add(values, block[i + j * nz_], -T * beta * s.Fz(i, j));
        for (int j = 0; j < nu_; ++j)
          for (int i = 0; i < nz_; ++i)
            add(values, block[i + (nz_ + j) * nz_], -T * beta * s.Fu(i, j));
        if (free_tf_)
          for (int i = 0; i < nz_; ++i) values[idx.tf[i]] -= beta * s.F(i);
      }
    }
    if (nc_ > 0) {
      Eigen::VectorXd c(nc_);
      Eigen::MatrixXd cz(nc_, nz_), cu(nc_, nu_);
      for (std::size_t q = 0; q < constrained_points_.size(); ++q) {
        const int p = constrained_points_[q];
        ocp_->path_constraint_derivatives(zp(x, p), up(x, p), c.data(), cz.data(), cu.data());
        const auto& block = path_index_[q];
        for (int j = 0; j < nz_; ++j)
          for (int i = 0; i < nc_; ++i) add(values, block[i + j * nc_], cz(i, j));
        for (int j = 0; j < nu_; ++j)
          for (int i = 0; i < nc_; ++i) add(values, block[i + (nz_ + j) * nc_], cu(i, j));
      }
    }
    for (std::size_t q = 0; q < constrained_points_.size(); ++q) {
      const double* z = zp(x, constrained_points_[q]);
      for (int k = 0; k < nminor_; ++k) {
        const Minor& mi = minors_[k];
        const auto& e = minor_jac_index_[q * nminor_ + k];
        values[e[0]] += z[mi.jj];
        values[e[1]] += z[mi.ii];
        values[e[2]] += -2.0 * z[mi.ij];
      }
    }
    for (int i = 0; i < ntie_; ++i) {
      values[tie_jac_index_[i][0]] += 1.0;
      values[tie_jac_index_[i][1]] -= 1.0;
    }
  }

  const std::vector<int>& hessian_rows() const override { return hess_rows_; }
  const std::vector<int>& hessian_cols() const override { return hess_cols_; }

  void hessian_values(const double* x, double sigma, const double* lambda,
                      double* values) override {
    const double T = tf(x);
    std::fill(values, values + hess_rows_.size(), 0.0);
    const double* lambda_c = lambda + num_defect_rows();
    std::vector<int> constraint_slot(points_, -1);
    for (std::size_t q = 0; q < constrained_points_.size(); ++q)
      constraint_slot[constrained_points_[q]] = static_cast<int>(q);
    // Each evaluation's second derivatives into its scratch (in parallel), then
    // added into the Hessian in evaluation order.
    parallel_for(num_evaluations(), opt_.threads, [&](int e, int) {
      // The evaluation's Lagrangian tf (sigma w_e l + mu_tilde . F) + rho . c,
      // mu_tilde = -sum beta nu_d; the path constraints sit on the evaluations
      // of a point with its own control (e < points_).
      auto& s = scratch_[e];
      const int q = e < points_ ? constraint_slot[e] : -1;
      s.hessian_used = !(eval_defects_[e].empty() && weight_[e] == 0.0 && q < 0);
      if (!s.hessian_used) return;
      // The evaluation's own buffers (sized once): no allocation per call.
      s.mu.setZero(nz_);
      for (auto [d, beta] : eval_defects_[e])
        s.mu -= beta * Eigen::Map<const Eigen::VectorXd>(lambda + d * nz_, nz_);
      s.rho.setZero(std::max(nc_, 1));
      for (int i = 0; i < nc_ && q >= 0; ++i) s.rho(i) = lambda_c[q * nc_ + i];
      s.tmu = T * s.mu;
      s.H.resize(nw_, nw_);
      ocp_->node_hessian(ze(x, e), ue(x, e), sigma * T * weight_[e], s.tmu.data(),
                         nc_ > 0 ? s.rho.data() : nullptr, s.H.data());
      s.tf_used = free_tf_ && (weight_[e] != 0.0 || !eval_defects_[e].empty());
      if (s.tf_used) {
        s.F.resize(nz_);
        s.Fz.resize(nz_, nz_);
        s.Fu.resize(nz_, nu_);
        s.lz.resize(nz_);
        s.lu.resize(nu_);
        ocp_->rhs_derivatives(ze(x, e), ue(x, e), s.F.data(), s.Fz.data(), s.Fu.data());
        ocp_->running_cost_gradient(ze(x, e), ue(x, e), s.lz.data(), s.lu.data());
        s.gz = sigma * weight_[e] * s.lz + s.Fz.transpose() * s.mu;
        s.gu = sigma * weight_[e] * s.lu + s.Fu.transpose() * s.mu;
      }
    });
    for (int e = 0; e < num_evaluations(); ++e) {
      const auto& s = scratch_[e];
      if (!s.hessian_used) continue;
      const auto& block = hess_eval_index_[e];
      for (int c = 0; c < nw_; ++c)
        for (int r = c; r < nw_; ++r) add(values, block[r + c * nw_], s.H(r, c));
      if (s.tf_used) {
        for (int j = 0; j < nz_; ++j) values[hess_tf_index_[e][j]] += s.gz(j);
        for (int j = 0; j < nu_; ++j) values[hess_tf_index_[e][nz_ + j]] += s.gu(j);
      }
    }
    const double* lambda_m = lambda + first_minor_row();
    for (std::size_t q = 0; q < constrained_points_.size(); ++q)
      for (int k = 0; k < nminor_; ++k) {
        const double l = lambda_m[q * nminor_ + k];
        const auto& e = minor_hess_index_[q * nminor_ + k];
        values[e[0]] += l;         // d2/dP_ii dP_jj
        values[e[1]] += -2.0 * l;  // d2/dP_ij^2
      }
    Eigen::MatrixXd Hphi(nz_, nz_);
    ocp_->terminal_cost_hessian(zp(x, points_ - 1), Hphi.data());
    for (int c = 0; c < nz_; ++c)
      for (int r = c; r < nz_; ++r)
        if (Hphi(r, c) != 0.0) values[hess_terminal_index_[r + c * nz_]] += sigma * Hphi(r, c);
  }

  void typical_magnitudes(double& objective, std::vector<double>& xs,
                          std::vector<double>& gs) const override {
    if (!opt_.ipopt.user_scaling) return;
    // Each z component by its largest magnitude over the starting trajectory
    // (off-diagonal covariances by the geometric mean of their diagonals);
    // defects in the units of their state; controls and constraints as they are.
    Eigen::VectorXd typ = Eigen::VectorXd::Ones(nz_);
    for (int i = 0; i < nz_; ++i) {
      double m = 0.0;
      for (int p = 0; p < points_; ++p) m = std::max(m, std::abs(x0_(p * nw_ + i)));
      typ(i) = std::max(m, 1e-8);
    }
    const int nx = ocp_->nx();
    if (ocp_->has_moments()) {
      int k = nx;
      std::vector<double> diag(nx);
      for (int i = 0; i < nx; ++i)
        for (int j = i; j < nx; ++j, ++k)
          if (i == j) diag[i] = std::max(typ(k), 1e-8);
      k = nx;
      for (int i = 0; i < nx; ++i)
        for (int j = i; j < nx; ++j, ++k) typ(k) = std::sqrt(diag[i] * diag[j]);
    }
    for (int i = 0; i < nx; ++i) typ(i) = std::max(typ(i), 1.0);
    xs.assign(n_, 1.0);
    for (int p = 0; p < points_; ++p)
      for (int i = 0; i < nz_; ++i) xs[p * nw_ + i] = typ(i);
    if (free_tf_) xs[n_ - 1] = std::max(1.0, x0_(n_ - 1));
    gs.assign(m_, 1.0);
    for (int d = 0; d < static_cast<int>(defects_.size()); ++d)
      for (int i = 0; i < nz_; ++i) gs[d * nz_ + i] = typ(i);
    const int rm = first_minor_row();
    for (std::size_t q = 0; q < constrained_points_.size(); ++q)
      for (int k = 0; k < nminor_; ++k)
        gs[rm + q * nminor_ + k] = typ(minors_[k].ii) * typ(minors_[k].jj);
    auto* self = const_cast<CollocationNlp*>(this);
    objective = std::max(1.0, std::abs(self->objective(x0_.data())));
  }

  const double* zp(const double* x, int p) const { return x + p * nw_; }
  const double* up(const double* x, int p) const { return x + p * nw_ + nz_; }
  const double* ze(const double* x, std::size_t e) const { return zp(x, evaluations_[e].z_point); }
  const double* ue(const double* x, std::size_t e) const { return up(x, evaluations_[e].u_point); }
  // The NLP variable of an evaluation's (z, u) component j.
  int variable(std::size_t e, int j) const {
    return j < nz_ ? evaluations_[e].z_point * nw_ + j : evaluations_[e].u_point * nw_ + j;
  }
  int variables_per_point() const { return nw_; }

 private:
  int entry(std::map<std::pair<int, int>, int>& index, std::vector<int>& rows,
            std::vector<int>& cols, int r, int c) {
    auto [it, inserted] = index.emplace(std::make_pair(r, c), static_cast<int>(rows.size()));
    if (inserted) {
      rows.push_back(r);
      cols.push_back(c);
    }
    return it->second;
  }

  void build_jacobian_structure() {
    std::map<std::pair<int, int>, int> index;
    defect_index_.resize(defects_.size());
    for (int d = 0; d < static_cast<int>(defects_.size()); ++d) {
      const int r0 = d * nz_;
      auto& idx = defect_index_[d];
      for (auto [e, beta] : defects_[d].rhs) {
        (void)beta;
        std::vector<int> block(static_cast<std::size_t>(nz_) * nw_);
        for (int j = 0; j < nw_; ++j)
          for (int i = 0; i < nz_; ++i)
            block[i + j * nz_] = jac_pattern_[i + j * nz_]
                                     ? entry(index, jac_rows_, jac_cols_, r0 + i, variable(e, j))
                                     : -1;
        idx.rhs.push_back(std::move(block));
      }
      for (auto [p, c] : defects_[d].linear) {
        (void)c;
        std::vector<int> diag(nz_);
        for (int i = 0; i < nz_; ++i)
          diag[i] = entry(index, jac_rows_, jac_cols_, r0 + i, p * nw_ + i);
        idx.linear.push_back(std::move(diag));
      }
      if (free_tf_) {
        idx.tf.resize(nz_);
        for (int i = 0; i < nz_; ++i)
          idx.tf[i] = entry(index, jac_rows_, jac_cols_, r0 + i, n_ - 1);
      }
    }
    const int rc = num_defect_rows();
    for (std::size_t q = 0; q < constrained_points_.size(); ++q) {
      const int p = constrained_points_[q];
      std::vector<int> block(static_cast<std::size_t>(nc_) * nw_);
      for (int j = 0; j < nw_; ++j)
        for (int i = 0; i < nc_; ++i)
          block[i + j * nc_] = path_pattern_[i + j * nc_]
                                   ? entry(index, jac_rows_, jac_cols_,
                                           rc + static_cast<int>(q) * nc_ + i, p * nw_ + j)
                                   : -1;
      path_index_.push_back(std::move(block));
    }
    const int rm = first_minor_row();
    for (std::size_t q = 0; q < constrained_points_.size(); ++q) {
      const int base = constrained_points_[q] * nw_;
      for (int k = 0; k < nminor_; ++k) {
        const int r = rm + static_cast<int>(q) * nminor_ + k;
        const Minor& mi = minors_[k];
        minor_jac_index_.push_back({entry(index, jac_rows_, jac_cols_, r, base + mi.ii),
                                    entry(index, jac_rows_, jac_cols_, r, base + mi.jj),
                                    entry(index, jac_rows_, jac_cols_, r, base + mi.ij)});
      }
    }
    for (int i = 0; i < ntie_; ++i) {
      const int r = first_tie_row() + i;
      tie_jac_index_.push_back(
          {entry(index, jac_rows_, jac_cols_, r, (points_ - 1) * nw_ + nz_ + i),
           entry(index, jac_rows_, jac_cols_, r, (points_ - 2) * nw_ + nz_ + i)});
    }
  }

  void build_hessian_structure() {
    std::map<std::pair<int, int>, int> index;
    auto structural = [&](int r, int c) {
      return hess_pattern_[r + c * nw_] || hess_pattern_[c + r * nw_];
    };
    hess_eval_index_.assign(evaluations_.size(),
                            std::vector<int>(static_cast<std::size_t>(nw_) * nw_, -1));
    for (std::size_t e = 0; e < evaluations_.size(); ++e)
      for (int c = 0; c < nw_; ++c)
        for (int r = c; r < nw_; ++r)
          if (structural(r, c)) {
            // Under the hold, (z_{k+1}, u_k) puts a control before its state.
            const int a = variable(e, r), b = variable(e, c);
            hess_eval_index_[e][r + c * nw_] =
                entry(index, hess_rows_, hess_cols_, std::max(a, b), std::min(a, b));
          }
    for (int q : constrained_points_) {
      const int base = q * nw_;
      for (const Minor& mi : minors_)
        minor_hess_index_.push_back(
            {entry(index, hess_rows_, hess_cols_, base + std::max(mi.ii, mi.jj),
                   base + std::min(mi.ii, mi.jj)),
             entry(index, hess_rows_, hess_cols_, base + mi.ij, base + mi.ij)});
    }
    hess_terminal_index_.assign(static_cast<std::size_t>(nz_) * nz_, -1);
    const int last = (points_ - 1) * nw_;
    for (int c = 0; c < nz_; ++c)
      for (int r = c; r < nz_; ++r)
        hess_terminal_index_[r + c * nz_] =
            entry(index, hess_rows_, hess_cols_, last + r, last + c);
    if (free_tf_) {
      hess_tf_index_.assign(evaluations_.size(), std::vector<int>(nw_));
      for (std::size_t e = 0; e < evaluations_.size(); ++e)
        for (int j = 0; j < nw_; ++j)
          hess_tf_index_[e][j] = entry(index, hess_rows_, hess_cols_, n_ - 1, variable(e, j));
    }
  }

  // Entries that a model leaves structurally zero (most of Fz in a moment
  // system: P' depends on P only through A; the P-P block of the Hessian) are
  // found by evaluating the AD derivatives at random points near the start,
  // where an accidental zero has probability zero. A nonzero that later lands
  // outside the pattern is counted (and must never happen: tests check it).
  void probe_sparsity() {
    jac_pattern_.assign(static_cast<std::size_t>(nz_) * nw_, 0);
    path_pattern_.assign(static_cast<std::size_t>(std::max(nc_, 1)) * nw_, 0);
    hess_pattern_.assign(static_cast<std::size_t>(nw_) * nw_, 0);
    std::mt19937 rng(20261214);
    std::uniform_real_distribution<double> d(-1.0, 1.0);
    Eigen::VectorXd F(nz_), c(std::max(nc_, 1)), mu(nz_), rho(std::max(nc_, 1));
    Eigen::MatrixXd Fz(nz_, nz_), Fu(nz_, nu_), cz(std::max(nc_, 1), nz_),
        cu(std::max(nc_, 1), nu_);
    Eigen::MatrixXd H(nw_, nw_);
    for (int trial = 0; trial < 4; ++trial) {
      const int p = (trial * (points_ - 1)) / 3;
      Eigen::VectorXd w = x0_.segment(p * nw_, nw_);
      for (int i = 0; i < nw_; ++i) w(i) += 0.1 * d(rng) * std::max(1e-2, std::abs(w(i)));
      for (int i = 0; i < nz_; ++i) mu(i) = d(rng);
      for (int i = 0; i < rho.size(); ++i) rho(i) = d(rng);
      ocp_->rhs_derivatives(w.data(), w.data() + nz_, F.data(), Fz.data(), Fu.data());
      for (int j = 0; j < nz_; ++j)
        for (int i = 0; i < nz_; ++i) jac_pattern_[i + j * nz_] |= Fz(i, j) != 0.0;
      for (int j = 0; j < nu_; ++j)
        for (int i = 0; i < nz_; ++i) jac_pattern_[i + (nz_ + j) * nz_] |= Fu(i, j) != 0.0;
      if (nc_ > 0) {
        ocp_->path_constraint_derivatives(w.data(), w.data() + nz_, c.data(), cz.data(), cu.data());
        for (int j = 0; j < nz_; ++j)
          for (int i = 0; i < nc_; ++i) path_pattern_[i + j * nc_] |= cz(i, j) != 0.0;
        for (int j = 0; j < nu_; ++j)
          for (int i = 0; i < nc_; ++i) path_pattern_[i + (nz_ + j) * nc_] |= cu(i, j) != 0.0;
      }
      ocp_->node_hessian(w.data(), w.data() + nz_, 0.5 + 0.5 * d(rng) + 1.0, mu.data(),
                         nc_ > 0 ? rho.data() : nullptr, H.data());
      for (int i = 0; i < nw_ * nw_; ++i) hess_pattern_[i] |= H.data()[i] != 0.0;
    }
  }

  void add(double* values, int index, double v) {
    if (index >= 0)
      values[index] += v;
    else if (v != 0.0)
      ++sparsity_misses_;
  }

 public:
  long sparsity_misses() const { return sparsity_misses_; }

 private:
  struct DefectIndex {
    std::vector<std::vector<int>> linear, rhs;
    std::vector<int> tf;
  };
  // One evaluation's workspace, filled by one thread at a time.
  struct PointScratch {
    Eigen::VectorXd F;
    Eigen::MatrixXd Fz, Fu;
    Eigen::VectorXd mu, tmu, rho, lz, lu;  // the Hessian's multipliers and cost gradient
    Eigen::MatrixXd H;                     // node Hessian of the evaluation's Lagrangian
    Eigen::VectorXd gz, gu;                // its derivative in tf
    bool hessian_used = false, tf_used = false;
  };

  std::shared_ptr<const Ocp> ocp_;
  DirectOptions opt_;
  int nz_ = 0, nu_ = 0, nc_ = 0, nw_ = 0, points_ = 0, n_ = 0, m_ = 0, ntie_ = 0;
  bool hs_ = false, hold_ = false, free_tf_ = true;
  double tf_fixed_ = 1.0;
  std::vector<Defect> defects_;
  std::vector<Evaluation> evaluations_;
  std::vector<double> weight_;  // per evaluation
  std::vector<int> constrained_points_;
  std::vector<std::vector<std::pair<int, double>>> eval_defects_;
  std::vector<int> jac_rows_, jac_cols_, hess_rows_, hess_cols_;
  std::vector<DefectIndex> defect_index_;
  std::vector<std::vector<int>> path_index_, hess_eval_index_, hess_tf_index_;
  std::vector<std::array<int, 2>> tie_jac_index_;
  std::vector<int> hess_terminal_index_;
  // The 2x2 principal minors of P, P_ii P_jj - P_ij^2 >= 0, at every node: a
  // necessary condition of P >= 0 that every exact P meets. The trapezoid's P
  // is not kept semi-definite by the scheme, and with gains the grid cannot
  // resolve the NLP made P indefinite to zero the variances (issue: direct methods).
  struct Minor {
    int ii, jj, ij;  // z indices of P_ii, P_jj, P_ij
  };
  std::vector<Minor> minors_;
  int nminor_ = 0;
  std::vector<std::array<int, 3>> minor_jac_index_;
  std::vector<std::array<int, 2>> minor_hess_index_;
  // Collocation point p's normalised time: on the uniform grid p / (points - 1)
  // exactly; on a mesh its node, or (Hermite–Simpson) its interval's midpoint.
  double point_time(int p) const {
    if (opt_.mesh.empty()) return static_cast<double>(p) / (points_ - 1);
    if (!hs_) return node_s_[p];
    return p % 2 == 0 ? node_s_[p / 2] : 0.5 * (node_s_[p / 2] + node_s_[p / 2 + 1]);
  }
  std::vector<double> node_s_, point_s_;
  Eigen::VectorXd x0_;
  std::vector<PointScratch> scratch_;
  std::vector<char> jac_pattern_, path_pattern_, hess_pattern_;
  long sparsity_misses_ = 0;
};

}  // namespace

namespace {
constexpr std::pair<Scheme, const char*> kSchemes[] = {
    {Scheme::trapezoidal, "trapezoidal"},
    {Scheme::hermite_simpson, "hermite-simpson"},
    {Scheme::trapezoidal_hold, "trapezoidal-hold"}};
}  // namespace

std::optional<Scheme> scheme_from_name(const std::string& name) {
  for (const auto& [scheme, text] : kSchemes)
    if (name == text) return scheme;
  return std::nullopt;
}

std::string scheme_name(Scheme scheme) {
  for (const auto& [s, text] : kSchemes)
    if (s == scheme) return text;
  throw std::logic_error("scheme_name: unknown scheme");
}

std::unique_ptr<NlpProblem> make_collocation_nlp(std::shared_ptr<const Ocp> ocp,
                                                 const DirectOptions& options,
                                                 const InitialGuess& guess) {
  return std::make_unique<CollocationNlp>(std::move(ocp), options, guess);
}

DirectSolution solve_collocation(std::shared_ptr<const Ocp> ocp, const DirectOptions& options,
                                 const InitialGuess* guess) {
  const int nodes = options.mesh.empty() ? options.nodes : static_cast<int>(options.mesh.size());
  const int points = options.scheme == Scheme::hermite_simpson ? 2 * nodes - 1 : nodes;
  InitialGuess start = guess != nullptr ? *guess : default_initial_guess(ocp, points);
  const std::vector<int>& staged = ocp->data().warm_start_frozen_controls;
  int stage_iterations = 0;
  double stage_wall = 0.0, stage_eval = 0.0;
  if (guess == nullptr && options.staged_start && !staged.empty() &&
      options.frozen_controls.empty()) {
    DirectOptions first = options;
    first.frozen_controls = staged;
    first.staged_start = false;
    const DirectSolution plan = solve_collocation(ocp, first, &start);
    stage_iterations = plan.summary.iterations;
    stage_wall = plan.summary.wall_s;
    stage_eval = plan.summary.function_eval_s;
    // A failed first stage still starts the second nearer than the constant guess.
    start = initial_guess_from(plan);
  }
  CollocationNlp nlp(ocp, options, start);
  IpoptOptions ipopt = options.ipopt;
  if (ocp->data().strict_control_bounds) ipopt.bound_relax_factor = 0.0;
  if (options.warm_start) ipopt.warm_start = options.warm_start;
  NlpResult r = solve_with_ipopt(nlp, ipopt);
  r.summary.iterations += stage_iterations;
  r.summary.wall_s += stage_wall;
  r.summary.function_eval_s += stage_eval;
  if (stage_iterations > 0)
    r.summary.termination += " (after a first stage with " + std::to_string(staged.size()) +
                             " controls frozen: " + std::to_string(stage_iterations) +
                             " iterations)";
  if (nlp.sparsity_misses() > 0)
    throw std::logic_error("collocation: " + std::to_string(nlp.sparsity_misses()) +
                           " derivative entries fell outside the probed sparsity pattern");

  const int nz = ocp->nz(), nu = ocp->nu(), nc = ocp->nc();
  const int N = static_cast<int>(nlp.node_times().size());
  const int stride = nlp.hermite_simpson() ? 2 : 1;
  DirectSolution sol;
  sol.method = "direct";
  sol.scheme = scheme_name(options.scheme);
  if (nlp.hold()) sol.control_interpolation = Interpolation::piecewise_constant;
  sol.tf = nlp.tf(r.x.data());
  sol.summary = r.summary;
  sol.nlp = r.point();
  sol.s = nlp.node_times();
  sol.z.resize(nz, N);
  sol.u.resize(nu, N);
  Eigen::MatrixXd zp(nz, nlp.points()), upts(nu, nlp.points());
  for (int p = 0; p < nlp.points(); ++p) {
    zp.col(p) = Eigen::Map<const Eigen::VectorXd>(nlp.zp(r.x.data(), p), nz);
    upts.col(p) = Eigen::Map<const Eigen::VectorXd>(nlp.up(r.x.data(), p), nu);
  }
  for (int k = 0; k < N; ++k) {
    sol.z.col(k) = zp.col(stride * k);
    sol.u.col(k) = upts.col(stride * k);
  }
  {
    const auto& ev = nlp.evaluations();
    Eigen::MatrixXd ze(nz, ev.size()), ue(nu, ev.size());
    for (std::size_t e = 0; e < ev.size(); ++e) {
      ze.col(e) = zp.col(ev[e].z_point);
      ue.col(e) = upts.col(ev[e].u_point);
    }
    sol.cost = cost_split(*ocp, sol.tf, ze, ue, nlp.weights());
  }

  // Costate: the multiplier of interval k's (Simpson) defect estimates lambda at
  // its midpoint; nodes take the mean of their neighbours, the ends a linear
  // extrapolation (second order, like the multipliers themselves).
  const int K = N - 1;
  Eigen::MatrixXd nu_k(nz, K);
  const int blocks_per_interval = nlp.hermite_simpson() ? 2 : 1;
  for (int k = 0; k < K; ++k)
    nu_k.col(k) = r.lambda.segment(static_cast<Eigen::Index>(k) * blocks_per_interval * nz, nz);
  sol.costate.resize(nz, N);
  if (options.mesh.empty()) {
    for (int k = 1; k < K; ++k) sol.costate.col(k) = 0.5 * (nu_k.col(k - 1) + nu_k.col(k));
    if (K >= 2) {
      sol.costate.col(0) = 1.5 * nu_k.col(0) - 0.5 * nu_k.col(1);
      sol.costate.col(K) = 1.5 * nu_k.col(K - 1) - 0.5 * nu_k.col(K - 2);
    } else {
      sol.costate.col(0) = sol.costate.col(K) = nu_k.col(0);
    }
  } else {
    // The same, linear in s between (or beyond) the neighbouring midpoints.
    const std::vector<double>& sn = sol.s;
    auto mid = [&](int k) { return 0.5 * (sn[k] + sn[k + 1]); };
    auto line = [&](int a, int b, double s) -> Eigen::VectorXd {
      const double w = (s - mid(a)) / (mid(b) - mid(a));
      return (1 - w) * nu_k.col(a) + w * nu_k.col(b);
    };
    for (int k = 1; k < K; ++k) sol.costate.col(k) = line(k - 1, k, sn[k]);
    if (K >= 2) {
      sol.costate.col(0) = line(0, 1, sn[0]);
      sol.costate.col(K) = line(K - 2, K - 1, sn[K]);
    } else {
      sol.costate.col(0) = sol.costate.col(K) = nu_k.col(0);
    }
  }
  // At tf the free components are known exactly: lambda_i(tf) = -dPhi/dz_i.
  {
    Eigen::VectorXd phi_z(nz);
    ocp->terminal_cost_gradient(sol.z.col(K).data(), phi_z.data());
    std::vector<bool> fixed(nz, false);
    for (const auto& t : ocp->data().target) fixed[t.index] = true;
    for (int i = 0; i < nz; ++i)
      if (!fixed[i]) sol.costate(i, K) = -phi_z(i);
  }
  sol.costate0 = sol.costate.col(0);
  sol.path_constraints.resize(nc, N);
  for (int k = 0; k < N && nc > 0; ++k)
    ocp->path_constraints(sol.z.col(k).data(), sol.u.col(k).data(),
                          sol.path_constraints.col(k).data());
  return sol;
}

}  // namespace statlin
