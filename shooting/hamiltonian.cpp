#include "shooting/hamiltonian.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "ad/jet.hpp"

namespace statlin {

namespace {

constexpr int kMaxNormControls = 3;  // the thrust of a 2-D or 3-D vehicle

// eps_b (log(|u| - a) + log(b - |u|)), written once for doubles and Jets.
template <class T>
T norm_barrier(const T* u, int nu, double a, double b, double eps_b) {
  using std::log;
  using std::sqrt;
  T n2 = u[0] * u[0];
  for (int i = 1; i < nu; ++i) n2 += u[i] * u[i];
  const T n = sqrt(n2);
  return eps_b * (log(n - a) + log(b - n));
}

// The norm barrier's gradient and Hessian by a second-order Jet.
void norm_barrier_derivatives(const double* u, int nu, double a, double b, double eps_b,
                              double& value, double* grad, Eigen::Ref<Eigen::MatrixXd> hess) {
  using Inner = ad::Jet<double, kMaxNormControls>;
  using Outer = ad::Jet<Inner, kMaxNormControls>;
  Outer uj[kMaxNormControls];
  ad::seed_twice(u, nu, 0, uj);
  const Outer B = norm_barrier(uj, nu, a, b, eps_b);
  value = B.a.a;
  for (int r = 0; r < nu; ++r) {
    if (grad != nullptr) grad[r] = B.a.v[r];
    for (int c = 0; c < nu; ++c) hess(r, c) = B.v[r].v[c];
  }
}

std::string vector_text(const double* v, int n) {
  std::ostringstream s;
  s.precision(6);
  s << "[";
  for (int i = 0; i < n; ++i) s << (i ? ", " : "") << v[i];
  s << "]";
  return s.str();
}

}  // namespace

std::string describe_control_hessian(const Eigen::MatrixXd& Huu) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (Huu + Huu.transpose()),
                                                     Eigen::EigenvaluesOnly);
  const Eigen::VectorXd ev = eig.eigenvalues();
  return "eigenvalues of H_uu " + vector_text(ev.data(), static_cast<int>(ev.size()));
}

HamiltonianData::HamiltonianData(const Ocp& ocp) {
  const int nz = ocp.nz(), nu = ocp.nu(), nc = std::max(ocp.nc(), 1);
  F.resize(nz);
  Hz.resize(nz);
  Hu.resize(nu);
  Fz.resize(nz, nz);
  Fu.resize(nz, nu);
  W.resize(nz + nu, nz + nu);
  lz.resize(nz);
  lu.resize(nu);
  c.resize(nc);
  rho.resize(nc);
  u_trial.resize(nu);
  Mu.resize(nu);
  step.resize(nu);
  Fvalue.resize(nz);
  cz.resize(nc, nz);
  cu.resize(nc, nu);
  Huu.resize(nu, nu);
  Uz.resize(nu, nz);
  Ul.resize(nu, nz);
  // Sized by a first factorisation: Eigen's sizing constructor leaves the
  // factorisation's status uninitialised (undefined behaviour to copy).
  llt.compute(Eigen::MatrixXd::Identity(nu, nu));
  chord_llt.compute(Eigen::MatrixXd::Identity(nu, nu));
  chord_active.assign(nu, 0);
  active.assign(nu, 0);
}

Hamiltonian::Hamiltonian(std::shared_ptr<const Ocp> ocp)
    : Hamiltonian(ocp, ocp->data().control_maximisation) {}

Hamiltonian::Hamiltonian(std::shared_ptr<const Ocp> ocp, ControlMaximisation maximisation)
    : ocp_(std::move(ocp)), max_(maximisation) {
  nz_ = ocp_->nz();
  nu_ = ocp_->nu();
  nc_ = ocp_->nc();
  constraint_barrier_ =
      max_.kind == ControlMaximisation::Kind::smooth && max_.barrier > 0.0 && nc_ > 0;
  check_fits_problem();
}

void Hamiltonian::check_fits_problem() const {
  const ProblemData& d = ocp_->data();
  const std::string who = "indirect method on '" + d.name + "': ";
  if (max_.kind == ControlMaximisation::Kind::norm_bounded) {
    if (nu_ > kMaxNormControls)
      throw InputError(who + "the norm-bounded control maximisation takes at most " +
                       std::to_string(kMaxNormControls) + " control components");
    // The flow must be smooth for Newton and sensitivities: eps_b = 0 is the bang-bang limit.
    if (!(max_.eps_b > 0.0)) throw InputError(who + "config key 'eps_b' must be positive");
    if (!(max_.norm_min >= 0.0 && max_.norm_min < max_.norm_max && std::isfinite(max_.norm_max)))
      throw InputError(who + "the thrust bounds must satisfy 0 <= umin < umax < inf");
    // Bounds outside the ball are inert; a sign constraint (bound 0, e.g.
    // thrust_up_only: u_z >= 0) keeps the closed form (see maximise_norm_bounded).
    for (int i = 0; i < nu_; ++i) {
      const bool lower_ok = d.u_lower(i) <= -max_.norm_max || d.u_lower(i) == 0.0;
      const bool upper_ok = d.u_upper(i) >= max_.norm_max || d.u_upper(i) == 0.0;
      if (!lower_ok || !upper_ok || !(d.u_lower(i) < d.u_upper(i)))
        throw InputError(who + "control '" + d.control_names[i] +
                         "' has a box bound inside the thrust ball other than a sign "
                         "constraint, which the closed-form maximisation does not honour");
    }
  } else if (max_.barrier < 0.0) {
    throw InputError(who + "the barrier weight must not be negative");
  }
}

double Hamiltonian::plain_value(const double* z, const double* lambda, const double* u,
                                HamiltonianData& d) const {
  ocp_->rhs(z, u, d.Fvalue.data());
  return Eigen::Map<const Eigen::VectorXd>(lambda, nz_).dot(d.Fvalue) - ocp_->running_cost(z, u);
}

double Hamiltonian::barrier_value(const double* z, const double* u, HamiltonianData& d) const {
  if (max_.kind == ControlMaximisation::Kind::norm_bounded)
    return norm_barrier(u, nu_, max_.norm_min, max_.norm_max, max_.eps_b);
  if (!constraint_barrier_) return 0.0;
  ocp_->path_constraints(z, u, d.c.data());
  double B = 0.0;
  for (int k = 0; k < nc_; ++k) B += std::log(d.c(k));  // NaN for c_k < 0: outside the domain
  return max_.barrier * B;
}

double Hamiltonian::barrier(const double* z, const double* u, HamiltonianData& d) const {
  return barrier_value(z, u, d);
}

double Hamiltonian::value_without_barrier(const double* z, const double* lambda, const double* u,
                                          HamiltonianData& d) const {
  return plain_value(z, lambda, u, d);
}

double Hamiltonian::value(const double* z, const double* lambda, const double* u,
                          HamiltonianData& d) const {
  return plain_value(z, lambda, u, d) + barrier_value(z, u, d);
}

double Hamiltonian::gradient(const double* z, const double* lambda, const double* u,
                             HamiltonianData& d) const {
  const Eigen::Map<const Eigen::VectorXd> l(lambda, nz_);
  ocp_->rhs_derivatives(z, u, d.F.data(), d.Fz.data(), d.Fu.data());
  ocp_->running_cost_gradient(z, u, d.lz.data(), d.lu.data());
  d.H = l.dot(d.F) - ocp_->running_cost(z, u);
  d.Hz.noalias() = d.Fz.transpose() * l;
  d.Hz -= d.lz;
  d.Hu.noalias() = d.Fu.transpose() * l;
  d.Hu -= d.lu;
  if (max_.kind == ControlMaximisation::Kind::norm_bounded) {
    double B;
    norm_barrier_derivatives(u, nu_, max_.norm_min, max_.norm_max, max_.eps_b, B, d.step.data(),
                             d.Huu);
    d.H += B;
    d.Hu += d.step;
  } else if (constraint_barrier_) {
    const int nc = nc_;
    ocp_->path_constraint_derivatives(z, u, d.c.data(), d.cz.data(), d.cu.data());
    double B = 0.0;
    for (int k = 0; k < nc; ++k) {
      B += std::log(d.c(k));
      d.rho(k) = max_.barrier / d.c(k);
    }
    d.H += max_.barrier * B;
    d.Hz.noalias() += d.cz.topRows(nc).transpose() * d.rho.head(nc);
    d.Hu.noalias() += d.cu.topRows(nc).transpose() * d.rho.head(nc);
  }
  return d.H;
}

void Hamiltonian::hessian(const double* z, const double* lambda, const double* u,
                          HamiltonianData& d) const {
  gradient(z, lambda, u, d);
  // H~ = (-1) l + lambda . F + rho . c + ..., with rho = barrier / c the first-order part
  // of barrier sum log c; the Hessian of log c adds -c' c'^T / c^2.
  ocp_->node_hessian(z, u, -1.0, lambda, constraint_barrier_ ? d.rho.data() : nullptr, d.W.data());
  if (max_.kind == ControlMaximisation::Kind::norm_bounded) {
    double B;
    norm_barrier_derivatives(u, nu_, max_.norm_min, max_.norm_max, max_.eps_b, B, nullptr, d.Huu);
    d.W.bottomRightCorner(nu_, nu_) += d.Huu;
  } else if (constraint_barrier_) {
    for (int k = 0; k < nc_; ++k) {
      const double w = max_.barrier / (d.c(k) * d.c(k));
      for (int j = 0; j < nz_ + nu_; ++j) {
        const double gj = j < nz_ ? d.cz(k, j) : d.cu(k, j - nz_);
        if (gj == 0.0) continue;
        for (int i = 0; i < nz_ + nu_; ++i) {
          const double gi = i < nz_ ? d.cz(k, i) : d.cu(k, i - nz_);
          d.W(i, j) -= w * gi * gj;
        }
      }
    }
  }
}

void Hamiltonian::control_hessian(const double* z, const double* lambda, const double* u,
                                  HamiltonianData& d) const {
  gradient(z, lambda, u, d);
  Eigen::MatrixXd& Huu = d.Huu;  // scratch here; reduced_hessian refills it from d.W
  ocp_->control_hessian(z, u, -1.0, lambda, constraint_barrier_ ? d.rho.data() : nullptr,
                        Huu.data());
  if (max_.kind == ControlMaximisation::Kind::norm_bounded) {
    double B;
    d.W.bottomRightCorner(nu_, nu_) = Huu;
    norm_barrier_derivatives(u, nu_, max_.norm_min, max_.norm_max, max_.eps_b, B, nullptr, d.Huu);
    d.W.bottomRightCorner(nu_, nu_) += d.Huu;
    return;
  }
  if (constraint_barrier_)
    for (int k = 0; k < nc_; ++k) {
      const double w = max_.barrier / (d.c(k) * d.c(k));
      Huu.noalias() -= w * d.cu.row(k).transpose() * d.cu.row(k);
    }
  d.W.bottomRightCorner(nu_, nu_) = Huu;
}

void Hamiltonian::maximise(const double* z, const double* lambda, double* u,
                           HamiltonianData& d) const {
  if (max_.kind == ControlMaximisation::Kind::norm_bounded)
    maximise_norm_bounded(z, lambda, u, d);
  else
    maximise_smooth(z, lambda, u, d);
}

void Hamiltonian::restart_start(int j, const Eigen::VectorXd& u, Eigen::VectorXd& start) const {
  const auto& offsets = max_.restart_offsets;
  if (j < static_cast<int>(offsets.size())) {
    start = u + offsets[j];
    return;
  }
  start = max_.restart_points.at(j - offsets.size());
  for (int i = 0; i < nu_; ++i)
    if (std::isnan(start(i))) start(i) = u(i);
}

void Hamiltonian::maximise_local(const double* z, const double* lambda, double* u,
                                 HamiltonianData& d) const {
  if (max_.kind == ControlMaximisation::Kind::norm_bounded)
    maximise_norm_bounded(z, lambda, u, d);
  else
    ascend_smooth(z, lambda, u, d);
}

namespace {
// u^T M u for M = L L^T: the size of u in the metric of -H~_uu, against which
// the Newton decrement |du|_M^2 is measured. Both are invariant to the units of
// each control, and the ratio does not shrink on an ascent towards an asymptote
// (a thrust command growing without bound through a saturation, where H~ ->
// c0 - k / s^2 and decrement / u^T M u -> 1/9), only at a strict maximum.
// Active controls are left out (`active`), as in the reduced Hessian.
double curvature_size(const Eigen::LLT<Eigen::MatrixXd>& llt, const Eigen::VectorXd& v,
                      const std::vector<char>& active, Eigen::VectorXd& scratch) {
  scratch = v;
  for (std::size_t i = 0; i < active.size(); ++i)
    if (active[i]) scratch(i) = 0.0;
  scratch = llt.matrixU() * scratch;
  return scratch.squaredNorm();
}
}  // namespace

void Hamiltonian::project(Eigen::VectorXd& v) const {
  const ProblemData& pd = ocp_->data();
  for (int i = 0; i < nu_; ++i) v(i) = std::clamp(v(i), pd.u_lower(i), pd.u_upper(i));
}

// A control at a bound is held there when the ascent direction dH~/du points
// out of the box (the bound's multiplier is positive); the projected Newton
// method of Bertsekas then acts on the free controls only.
void Hamiltonian::active_set(const Eigen::VectorXd& v, HamiltonianData& d) const {
  const ProblemData& pd = ocp_->data();
  for (int i = 0; i < nu_; ++i)
    d.active[i] =
        (v(i) <= pd.u_lower(i) && d.Hu(i) < 0.0) || (v(i) >= pd.u_upper(i) && d.Hu(i) > 0.0);
}

void Hamiltonian::reduced_hessian(HamiltonianData& d) const {
  d.Huu = -d.W.bottomRightCorner(nu_, nu_);
  for (int i = 0; i < nu_; ++i)
    if (d.active[i]) {
      d.Huu.row(i).setZero();
      d.Huu.col(i).setZero();
      d.Huu(i, i) = 1.0;
    }
}

// Chord iterations v <- v + M^{-1} dH~/du with M = -H~_uu factorised at a
// nearby maximum (with its active set). They start only where the decrement is
// already small (the quadratic model of that maximum holds), must keep the same
// active set and must contract; otherwise the full Newton ascent takes over.
// They converge to the same stationary point, and every flow Jacobian re-checks
// Legendre-Clebsch there with the exact Hessian (and refreshes M).
bool Hamiltonian::chord_steps(const double* z, const double* lambda, Eigen::VectorXd& v,
                              HamiltonianData& d) const {
  constexpr int max_chord = 12;
  double decrement_prev = std::numeric_limits<double>::infinity();
  const ProblemData& pd = ocp_->data();
  for (int k = 1; k <= max_chord; ++k) {
    gradient(z, lambda, v.data(), d);
    active_set(v, d);
    if (d.active != d.chord_active) return false;
    for (int i = 0; i < nu_; ++i)
      if (d.active[i]) d.Hu(i) = 0.0;
    d.step = d.chord_llt.solve(d.Hu);
    const double decrement = d.Hu.dot(d.step);
    const double size = curvature_size(d.chord_llt, v, d.active, d.Mu);
    const double floor = 1e-28 * std::max(1.0, std::abs(d.H));
    if (!std::isfinite(decrement) || decrement > 1e-4 * size + floor ||
        (k > 1 && decrement > 0.25 * decrement_prev))
      return false;
    v += d.step;
    for (int i = 0; i < nu_; ++i)  // a free control reaching its bound changes the active set
      if (!d.active[i] && !(v(i) > pd.u_lower(i) && v(i) < pd.u_upper(i))) return false;
    if (decrement <= 1e-24 * size + floor) {
      d.newton_iterations = 0;
      d.chord_iterations = k;
      return true;
    }
    decrement_prev = decrement;
  }
  return false;
}

// Projected Newton ascent on H~ over the box of u with the exact AD Hessian: a
// Levenberg shift makes the step an ascent direction where H~_uu is not
// negative definite on the free controls, and an Armijo search along the
// projected path globalises it. Convergence is declared only at an unshifted
// step, i.e. where the Cholesky factorisation of -H~_uu on the free controls
// exists: a strict local maximum (Legendre-Clebsch). A saddle or an unbounded
// H~ never passes.
// The ascent from the warm start, then from each restart (the warm start
// plus each offset, and each restart point); the highest maximum wins, the warm start's unless
// another is higher by more than rounding (so that equal maxima reached twice do not flip). The
// winner's chord factorisation is kept for the next call. Where the winner
// changes along a flow, u* jumps: the flow's right-hand side is discontinuous
// there. The shooting therefore follows one branch with maximise_local and
// locates the switches as events (shooting_function.cpp), with the jump of
// the sensitivities at each.
void Hamiltonian::maximise_smooth(const double* z, const double* lambda, double* u,
                                  HamiltonianData& d) const {
  const int restarts = restart_count();
  if (restarts == 0) return ascend_smooth(z, lambda, u, d);
  const Eigen::VectorXd start = Eigen::Map<const Eigen::VectorXd>(u, nu_);
  Eigen::VectorXd v, best;
  double best_H = -std::numeric_limits<double>::infinity();
  Eigen::LLT<Eigen::MatrixXd> best_llt;
  std::vector<char> best_active;
  int best_newton = 0, best_chord = 0;
  std::string warm_error;
  for (int j = 0; j <= restarts; ++j) {
    if (j == 0) {
      v = start;
    } else {
      restart_start(j - 1, start, v);
      d.chord_valid = false;  // the chords belong to the warm start's maximum
    }
    try {
      ascend_smooth(z, lambda, v.data(), d);
    } catch (const ControlMaximisationError& e) {
      if (j == 0) warm_error = e.what();
      continue;
    }
    const double H = value(z, lambda, v.data(), d);
    // Next to a fold the ascent can stop where H_uu, which its last step took
    // at the previous iterate, is numerically singular at the result (Problem
    // 7 near eps = 0.038: +3e-5 against -4e8); the flow's Jacobian would then
    // fail on it. Such a restart is no maximum to choose: the others compete.
    if (!strict_maximum(z, lambda, v.data(), d)) {
      if (j == 0) warm_error = "the maximum reached from the warm start fails Legendre-Clebsch";
      continue;
    }
    if (best.size() == 0 || H > best_H + 1e-9 * std::max(1.0, std::abs(best_H))) {
      best = v;
      best_H = H;
      best_llt = d.chord_llt;
      best_active = d.chord_active;
      best_newton = d.newton_iterations;
      best_chord = d.chord_iterations;
    }
  }
  if (best.size() == 0) throw ControlMaximisationError(warm_error);
  d.chord_llt = best_llt;
  d.chord_active = best_active;
  d.chord_valid = true;
  d.newton_iterations = best_newton;
  d.chord_iterations = best_chord;
  Eigen::Map<Eigen::VectorXd>(u, nu_) = best;
}

bool Hamiltonian::strict_maximum(const double* z, const double* lambda, const double* u,
                                 HamiltonianData& d) const {
  hessian(z, lambda, u, d);
  // The controls at a box bound (held there by u*, so du*/dY = 0 for them).
  const ProblemData& pd = ocp_->data();
  for (int i = 0; i < nu_; ++i) d.active[i] = u[i] <= pd.u_lower(i) || u[i] >= pd.u_upper(i);
  reduced_hessian(d);
  d.llt.compute(d.Huu);
  return d.llt.info() == Eigen::Success;
}

void Hamiltonian::ascend_smooth(const double* z, const double* lambda, double* u,
                                HamiltonianData& d) const {
  constexpr int max_iterations = 50;
  Eigen::VectorXd& v = d.u_trial;
  v = Eigen::Map<const Eigen::VectorXd>(u, nu_);
  project(v);
  double Hv = value(z, lambda, v.data(), d);
  if (!std::isfinite(Hv) && constraint_barrier_) {
    // A warm start on the boundary of the constraints (a direct solution's
    // active chance constraints: the log barrier is -inf there) moves towards
    // the problem's constant guess, which is strictly inside (no gains, the
    // mean command between the bounds), by the shortest step that makes every
    // barrier term finite; the Newton ascent then finds the barrier maximum.
    const Eigen::VectorXd start = v;
    const Eigen::VectorXd& inside = ocp_->data().u_guess;
    for (double t = 1e-6; !std::isfinite(Hv); t *= 4.0) {
      const double step = std::min(t, 1.0);
      v = start + step * (inside - start);
      project(v);
      Hv = value(z, lambda, v.data(), d);
      if (step == 1.0) break;
    }
    if (std::isfinite(Hv))
      Eigen::Map<Eigen::VectorXd>(u, nu_) = v;  // the Newton ascent below restarts from u
    else
      v = start;
  }
  if (!std::isfinite(Hv))
    throw ControlMaximisationError("H is not finite at the control warm start u = " +
                                   vector_text(v.data(), nu_));
  if (d.chord_valid && chord_steps(z, lambda, v, d)) {
    Eigen::Map<Eigen::VectorXd>(u, nu_) = v;
    return;
  }
  v = Eigen::Map<const Eigen::VectorXd>(u, nu_);
  project(v);
  double decrement_prev = std::numeric_limits<double>::infinity();
  bool shifted = false;
  d.chord_iterations = 0;
  for (int it = 1; it <= max_iterations; ++it) {
    control_hessian(z, lambda, v.data(), d);
    active_set(v, d);
    reduced_hessian(d);  // -H~_uu on the free controls, positive definite at a strict maximum
    for (int i = 0; i < nu_; ++i)
      if (d.active[i]) d.Hu(i) = 0.0;
    d.llt.compute(d.Huu);
    shifted = d.llt.info() != Eigen::Success;
    if (shifted) {
      double tau = 1e-8 * std::max(d.Huu.cwiseAbs().maxCoeff(), 1e-300);
      for (int k = 0; k < 40 && d.llt.info() != Eigen::Success; ++k, tau *= 10) {
        Eigen::MatrixXd M = d.Huu;
        M.diagonal().array() += tau;
        d.llt.compute(M);
      }
      if (d.llt.info() != Eigen::Success)
        throw ControlMaximisationError("H_uu is not finite at u = " + vector_text(v.data(), nu_));
    }
    d.step = d.llt.solve(d.Hu);
    const double decrement = d.Hu.dot(d.step);  // ~ 2 (max H~ - H~(u)) over the free controls
    if (!std::isfinite(decrement))
      throw ControlMaximisationError("dH/du is not finite at u = " + vector_text(v.data(), nu_));
    const double scale = std::max(1.0, std::abs(d.H));
    const double size = curvature_size(d.llt, v, d.active, d.Mu);
    const double floor = 1e-28 * scale;
    // Converged: the last full step leaves |du|_M ~ 1e-12 |u|_M, and quadratic
    // convergence puts the result at rounding. The second test accepts the
    // rounding floor of dH/du, where the decrement stops falling.
    if (!shifted && (decrement <= 1e-24 * size + floor ||
                     (decrement <= 1e-18 * size + floor && decrement > 0.25 * decrement_prev))) {
      // Where the ascent has run far out along such an asymptote, the curvature
      // of that direction is lost against the others (~1e-20 of the largest in
      // Problem 7 at a thrust command of 1e4, against ~1e-10 at its maxima).
      if (d.llt.rcond() < 1e-20)
        throw ControlMaximisationError(
            "H_uu is numerically singular at u = " + vector_text(v.data(), nu_) + " (" +
            describe_control_hessian(-d.Huu) +
            "): H approaches its supremum along a flat direction, without a strict maximum");
      d.lu = v + d.step;
      project(d.lu);
      // The last step must not have reached a new bound: then the active set
      // changes and the iteration goes on from there.
      if ((d.lu - (v + d.step)).cwiseAbs().maxCoeff() == 0.0) {
        v = d.lu;
        d.newton_iterations = it;
        d.chord_llt = d.llt;
        d.chord_active = d.active;
        d.chord_valid = true;
        Eigen::Map<Eigen::VectorXd>(u, nu_) = v;
        return;
      }
    }
    decrement_prev = decrement;
    // Near the maximum the predicted increase decrement / 2 falls below what H
    // values resolve (|H| eps): trust the quadratic model and take full steps.
    if (!shifted && decrement <= 1e-8 * scale) {
      v += d.step;
      project(v);
      continue;
    }
    double t = 1.0;
    bool accepted = false;
    for (int k = 0; k < 40; ++k, t *= 0.5) {
      d.lu = v + t * d.step;  // d.lu is free here: the next hessian() refills it
      project(d.lu);
      const double Ht = value(z, lambda, d.lu.data(), d);
      if (std::isfinite(Ht) && Ht >= Hv + 1e-4 * d.Hu.dot(d.lu - v)) {
        v = d.lu;
        Hv = Ht;
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
  }
  // Say why: at a saddle or minimum (dH/du ~ 0 but H_uu not negative definite),
  // or on an ascent that does not end (H unbounded above near the warm start).
  control_hessian(z, lambda, v.data(), d);
  active_set(v, d);
  reduced_hessian(d);
  const Eigen::MatrixXd Huu = -d.Huu;
  std::ostringstream msg;
  msg.precision(6);
  if (shifted)
    msg << "the Legendre-Clebsch condition fails (H_uu is not negative definite, "
        << describe_control_hessian(Huu) << ")";
  else
    msg << "the Newton ascent on dH/du = 0 did not converge in " << max_iterations << " iterations";
  msg << " at u = " << vector_text(v.data(), nu_) << ", |dH/du| = " << d.Hu.norm()
      << " (from the warm start u = " << vector_text(u, nu_) << ")";
  throw ControlMaximisationError(msg.str());
}

// Problem 5 (docs/methods.md): F is affine in u except for the mass flow -q |u|,
// and l does not depend on u, so for fixed (z, lambda)
//   H(u) = H0 + <w, u> - c |u|
// for some H0, w, c. They follow from H at four controls (e_i the unit vectors):
//   H(e0) - H(-e0) = 2 w0,  H(2 e0) - 2 H(e0) = -H0,  c = H0 + w0 - H(e0),
//   w_j = H(e_j) - H0 + c  (j >= 1),
// evaluated away from u = 0, where |u| has no derivative. (The identity is a
// test of record: tests/unit/test_indirect_hamiltonian.cpp.) With u = n d, |d| = 1,
// H~ = H0 + n <w, d> - c n + eps_b (log(n - a) + log(b - n)) is maximal at
// d = w / |w| and at the n where the switching function sigma = |w| - c
// balances the barrier: writing n = (a + b)/2 + x, h = (b - a)/2,
//   sigma - 2 eps_b x / (h^2 - x^2) = 0  <=>  sigma x^2 + 2 eps_b x - sigma h^2 = 0,
// whose root in (-h, h) is x = sigma h^2 / (eps_b + sqrt(eps_b^2 + sigma^2 h^2))
// (the form without cancellation, smooth through sigma = 0). The derivatives of
// u* come from the implicit function theorem like in the smooth case.
void Hamiltonian::maximise_norm_bounded(const double* z, const double* lambda, double* u,
                                        HamiltonianData& d) const {
  Eigen::VectorXd& e = d.u_trial;
  auto H_at = [&](int i, double scale) {
    e.setZero();
    e(i) = scale;
    return plain_value(z, lambda, e.data(), d);
  };
  const double Hp = H_at(0, 1.0), Hm = H_at(0, -1.0), H2 = H_at(0, 2.0);
  const double w0 = 0.5 * (Hp - Hm);
  const double H0 = 2.0 * Hp - H2;
  const double c = H0 + w0 - Hp;
  Eigen::VectorXd& w = d.step;
  w(0) = w0;
  for (int j = 1; j < nu_; ++j) w(j) = H_at(j, 1.0) - H0 + c;
  // Sign constraints u_i >= 0 (or <= 0): the unit direction maximising <w, d>
  // under them is w with the offending components set to 0, normalised (KKT
  // of max <w, d> s.t. |d| = 1, d_i >= 0), so u_i = 0 there: held at its bound.
  const ProblemData& pd = ocp_->data();
  for (int i = 0; i < nu_; ++i)
    if ((pd.u_lower(i) == 0.0 && w(i) < 0.0) || (pd.u_upper(i) == 0.0 && w(i) > 0.0)) w(i) = 0.0;
  const double wn = w.norm();
  if (!(wn > 0.0) || !std::isfinite(wn) || !std::isfinite(c))
    throw ControlMaximisationError(
        "the thrust direction w / |w| is undefined (|w| = " + std::to_string(wn) +
        ", a singular arc of the norm-bounded maximisation)");
  const double sigma = wn - c;
  const double a = max_.norm_min, b = max_.norm_max, eps = max_.eps_b;
  const double h = 0.5 * (b - a);
  const double x = sigma * h * h / (eps + std::sqrt(eps * eps + sigma * sigma * h * h));
  const double n = 0.5 * (a + b) + x;
  for (int i = 0; i < nu_; ++i) u[i] = n * w(i) / wn;
  d.newton_iterations = 0;
}

void Hamiltonian::flow(const double* Y, const double* u, double* dY, HamiltonianData& d) const {
  gradient(Y, Y + nz_, u, d);
  for (int i = 0; i < nz_; ++i) {
    dY[i] = d.F(i);
    dY[nz_ + i] = -d.Hz(i);
  }
}

void Hamiltonian::flow_jacobian(const double* Y, const double* u, double* dY, double* J,
                                double* du_dY, HamiltonianData& d) const {
  const int nz = nz_, nu = nu_, ny = 2 * nz_;
  const bool smooth = max_.kind == ControlMaximisation::Kind::smooth;
  const bool strict = strict_maximum(Y, Y + nz, u, d);
  for (int i = 0; i < nz; ++i) {
    dY[i] = d.F(i);
    dY[nz + i] = -d.Hz(i);
  }
  if (!strict)
    throw ControlMaximisationError(
        "the Legendre-Clebsch condition fails at the control (H_uu is not negative definite, " +
        describe_control_hessian(-d.Huu) + ") at u = " + vector_text(u, nu));
  if (smooth) {
    d.chord_llt = d.llt;
    d.chord_active = d.active;
    d.chord_valid = true;
  }
  // du*/dz = (-H~_uu)^{-1} H~_uz, du*/dlambda = (-H~_uu)^{-1} F_u^T on the free controls.
  d.Uz = d.W.bottomLeftCorner(nu, nz);
  d.Ul = d.Fu.transpose();
  for (int i = 0; i < nu; ++i)
    if (d.active[i]) {
      d.Uz.row(i).setZero();
      d.Ul.row(i).setZero();
    }
  d.llt.solveInPlace(d.Uz);
  d.llt.solveInPlace(d.Ul);
  Eigen::Map<Eigen::MatrixXd> Jm(J, ny, ny);
  Jm.topLeftCorner(nz, nz) = d.Fz;
  Jm.topLeftCorner(nz, nz).noalias() += d.Fu * d.Uz;
  Jm.topRightCorner(nz, nz).noalias() = d.Fu * d.Ul;
  Jm.bottomLeftCorner(nz, nz) = -d.W.topLeftCorner(nz, nz);
  Jm.bottomLeftCorner(nz, nz).noalias() -= d.W.topRightCorner(nz, nu) * d.Uz;
  Jm.bottomRightCorner(nz, nz) = -d.Fz.transpose();
  Jm.bottomRightCorner(nz, nz).noalias() -= d.W.topRightCorner(nz, nu) * d.Ul;
  if (du_dY != nullptr) {
    Eigen::Map<Eigen::MatrixXd> U(du_dY, nu, ny);
    U.leftCols(nz) = d.Uz;
    U.rightCols(nz) = d.Ul;
  }
}

}  // namespace statlin
