#include "shooting/shooting_function.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <functional>
#include <limits>
#include <sstream>
#include <utility>

#include "core/errors.hpp"
#include "core/parallel_for.hpp"
#include "integrators/cvodes_setup.hpp"
#include "integrators/sundials_handles.hpp"

namespace statlin {

namespace {

std::string format_time(double t) {
  std::ostringstream s;
  s.precision(6);
  s << t;
  return s.str();
}

// What the CVODES callbacks of one arc see. The control u*(Y) is cached with
// the Y it belongs to (CVODES evaluates the right-hand side, its Jacobian and
// the sensitivity right-hand side at the same Y), and so is the flow Jacobian.
//
// Branch switching (`local`): where H~ has several local maxima in u, the
// right-hand side follows one of them (maximise_local, warm-started along the
// flow) and the other maxima are tracked beside it, one per restart offset.
// The event function g = H~(current) - max H~(others) falls through 0 where
// another maximum overtakes the current one: there CVODES stops, the flow
// switches to that maximum, and each sensitivity s = dY/dp jumps by
//   s+ = s- + (Y'_A - Y'_B) ds*/dp,  ds*/dp = -(dg/dY . s-) / (dg/dY . Y'_A),
// the classical jump of an ODE with a state-dependent switch; by the envelope
// theorem dg/dY = dH~/dY(u_A) - dH~/dY(u_B) with dH~/dY = (dH~/dz, F). The
// right-hand side is then smooth on every piece, and S, with its Jacobian, is
// the derivative of a piecewise smooth function.
struct FlowCallback {
  const Hamiltonian* h = nullptr;
  HamiltonianData* d = nullptr;
  int ny = 0;
  double tf = 1.0;
  int tf_sensitivity = -1;  // index of the tf sensitivity, or -1
  Eigen::VectorXd u;        // warm start, then u*(u_at)
  Eigen::VectorXd u_at, J_at, dY;
  bool u_valid = false, J_valid = false;
  Eigen::MatrixXd J;  // dY'/dY per unit time, at J_at
  std::optional<std::chrono::steady_clock::time_point> deadline;
  std::vector<std::string> names;  // of the flow's components: z, then the costate
  // The last recoverable failure inside a callback, and a fatal one.
  std::string failure;
  double failure_s = std::nan("");
  std::exception_ptr fatal;
  std::string cvodes_message;

  // Branch switching.
  bool local = false;
  struct Candidate {
    Eigen::VectorXd u;
    bool valid = false;  // u is a distinct maximum found at a nearby Y (a warm start)
    // The normalised time of the last ascent from the restart point.
    double searched_s = -std::numeric_limits<double>::infinity();
  };
  // A restart that found only the current maximum again is not repeated
  // before the flow has moved on by this much normalised time
  // (ShootingOptions::branch_search_interval).
  double search_interval = 0.0;
  // One per restart offset (started from the current control plus the
  // offset when it has none), and last the maximum left at the last switch
  // (warm only): it may overtake again, and need not be reachable by an offset.
  std::vector<Candidate> candidates;
  std::vector<HamiltonianData>* candidate_data;  // their scratch (and chord factorisations)
  int best_candidate = -1;                       // of the last gap()
  Eigen::VectorXd flow_current, flow_other;
  std::vector<double> switch_s;  // normalised times of the switches, this evaluation

  static bool same(const Eigen::VectorXd& a, const double* b) {
    return std::memcmp(a.data(), b, sizeof(double) * a.size()) == 0;
  }
  void control_at(const double* Y) {
    if (u_valid && same(u_at, Y)) return;
    u_valid = false;
    if (local) {
      // Where the branch followed ends (a fold: its maximum merges with a
      // saddle) before another overtakes it, which an extremal does not do
      // but a Newton iterate may, u* jumps to the highest maximum left, inside
      // CVODES' step as without events (the Jacobian is inexact there).
      try {
        h->maximise_local(Y, Y + ny / 2, u.data(), *d);
      } catch (const ControlMaximisationError&) {
        h->maximise(Y, Y + ny / 2, u.data(), *d);
      }
    } else {
      h->maximise(Y, Y + ny / 2, u.data(), *d);
    }
    u_at = Eigen::Map<const Eigen::VectorXd>(Y, ny);
    u_valid = true;
  }
  // At the start of an arc: the global maximum over the restarts, whose
  // branch the arc then follows; the other branches are searched afresh.
  // Nothing is kept from the arc this workspace integrated before (its chord
  // factorisations): every arc gives the same bits on any thread.
  void start_branch(const double* Y) {
    u_valid = J_valid = false;
    d->chord_valid = false;  // (a candidate's is reset before its first ascent)
    h->maximise(Y, Y + ny / 2, u.data(), *d);
    u_at = Eigen::Map<const Eigen::VectorXd>(Y, ny);
    u_valid = true;
    for (Candidate& c : candidates) forget(c);
  }
  static void forget(Candidate& c) {
    c.valid = false;
    c.searched_s = -std::numeric_limits<double>::infinity();
  }
  // g = H~(current) - max over the other maxima (a positive constant without
  // any). A candidate whose flow equals the current one (to 1e-7 relative per
  // component) is the current maximum again, e.g. its angle turned by 2 pi.
  double gap(double s, const double* Y) {
    control_at(Y);
    const int nz = ny / 2;
    h->flow(Y, u.data(), flow_current.data(), *d);  // leaves H~ in d->H
    const double H = d->H;
    const std::size_t restarts = candidates.size() - 1;
    best_candidate = -1;
    double best = -std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < candidates.size(); ++j) {
      Candidate& cj = candidates[j];
      HamiltonianData& dj = (*candidate_data)[j];
      const bool left_behind = j == restarts;
      auto distinct_from = [&](bool warm) {
        if (!warm) {
          if (left_behind) return false;
          // The ascent from the restart point costs ~12 Newton steps (Problem
          // 7): most of an evaluation of S when repeated at every step, though
          // it finds another maximum in ~2% of the attempts. Behind the last
          // search (root finding and output points inside the step whose end
          // was searched) the maxima tracked from there are the candidates.
          if (s < cj.searched_s + search_interval) return false;
          cj.searched_s = s;
          h->restart_start(static_cast<int>(j), u, cj.u);
          dj.chord_valid = false;
        }
        try {
          h->maximise_local(Y, Y + nz, cj.u.data(), dj);
        } catch (const ControlMaximisationError&) {
          return false;
        }
        h->flow(Y, cj.u.data(), flow_other.data(), dj);
        for (int i = 0; i < ny; ++i)
          if (std::abs(flow_other(i) - flow_current(i)) >
              1e-7 * (std::abs(flow_other(i)) + std::abs(flow_current(i))))
            return true;
        return false;
      };
      cj.valid = (cj.valid && distinct_from(true)) || distinct_from(false);
      if (!cj.valid) continue;
      const double Hj = dj.H;  // from the flow at cj.u in distinct_from
      if (std::isfinite(Hj) && Hj > best) {
        best = Hj;
        best_candidate = static_cast<int>(j);
      }
    }
    return best_candidate < 0 ? 1.0 + std::abs(H) : H - best;
  }

  void jacobian_at(const double* Y) {
    control_at(Y);
    if (J_valid && same(J_at, Y)) return;
    J_valid = false;
    try {
      h->flow_jacobian(Y, u.data(), dY.data(), J.data(), nullptr, *d);
    } catch (const ControlMaximisationError&) {
      if (!local) throw;
      // The chord steps of the local maximisation converged to a point
      // whose exact Hessian fails Legendre-Clebsch: the branch has passed
      // its fold. As above: the highest maximum left.
      u_valid = false;
      h->maximise(Y, Y + ny / 2, u.data(), *d);
      u_valid = true;
      h->flow_jacobian(Y, u.data(), dY.data(), J.data(), nullptr, *d);
    }
    J_at = u_at;
    J_valid = true;
  }
  // A failure CVODES may recover from by a smaller step (positive return).
  int recoverable(double s, const std::string& why) {
    failure = why;
    failure_s = s;
    return 1;
  }
};

template <class Body>
int guarded(FlowCallback& c, double s, Body body) {
  try {
    return body();
  } catch (const SolverError& e) {
    return c.recoverable(s, e.what());
  } catch (...) {
    c.fatal = std::current_exception();
    return -1;
  }
}

int flow_rhs(realtype s, N_Vector y, N_Vector ydot, void* user) {
  auto& c = *static_cast<FlowCallback*>(user);
  if (c.deadline && std::chrono::steady_clock::now() > *c.deadline) {
    // With the last recoverable failure: the integration may have crawled
    // against it (a right-hand side that is not finite beyond some time).
    c.fatal = std::make_exception_ptr(SolverError(
        "wall-time limit reached inside an integration (t = " + format_time(s * c.tf) + " s" +
        (c.failure.empty() ? std::string()
                           : "; at t = " + format_time(c.failure_s * c.tf) + " s: " + c.failure) +
        ")"));
    return -1;
  }
  return guarded(c, s, [&] {
    const double* Y = N_VGetArrayPointer(y);
    double* out = N_VGetArrayPointer(ydot);
    c.control_at(Y);
    c.h->flow(Y, c.u.data(), out, *c.d);
    int nonfinite = -1;
    for (int i = 0; i < c.ny; ++i) {
      out[i] *= c.tf;
      if (nonfinite < 0 && !std::isfinite(out[i])) nonfinite = i;
    }
    if (nonfinite < 0) return 0;
    const auto i = static_cast<std::size_t>(nonfinite);
    return c.recoverable(s, "the state-costate right-hand side is not finite: the derivative of " +
                                (i < c.names.size() ? c.names[i] : std::to_string(i)));
  });
}

int flow_jac(realtype s, N_Vector y, N_Vector, SUNMatrix Jac, void* user, N_Vector, N_Vector,
             N_Vector) {
  auto& c = *static_cast<FlowCallback*>(user);
  return guarded(c, s, [&] {
    c.jacobian_at(N_VGetArrayPointer(y));
    Eigen::Map<Eigen::MatrixXd>(SM_DATA_D(Jac), c.ny, c.ny) = c.tf * c.J;
    return c.J.allFinite() ? 0 : c.recoverable(s, "the flow Jacobian is not finite");
  });
}

// s_i' = tf J s_i, plus the flow (F, -dH~/dz) itself for the tf sensitivity.
int flow_sens_rhs(int Ns, realtype s, N_Vector y, N_Vector, N_Vector* yS, N_Vector* ySdot,
                  void* user, N_Vector, N_Vector) {
  auto& c = *static_cast<FlowCallback*>(user);
  return guarded(c, s, [&] {
    c.jacobian_at(N_VGetArrayPointer(y));
    const int n = c.ny;
    for (int i = 0; i < Ns; ++i) {
      const Eigen::Map<const Eigen::VectorXd> si(N_VGetArrayPointer(yS[i]), n);
      Eigen::Map<Eigen::VectorXd> out(N_VGetArrayPointer(ySdot[i]), n);
      out.noalias() = c.tf * (c.J * si);
      if (i == c.tf_sensitivity) out += c.dY;  // the flow at y, from jacobian_at
      if (!out.allFinite())
        return c.recoverable(s, "the sensitivity right-hand side is not finite");
    }
    return 0;
  });
}

int branch_gap(realtype s, N_Vector y, realtype* g, void* user) {
  auto& c = *static_cast<FlowCallback*>(user);
  return guarded(c, s, [&] {
    g[0] = c.gap(s, N_VGetArrayPointer(y));
    return std::isfinite(g[0]) ? 0 : c.recoverable(s, "the branch-switching gap is not finite");
  });
}

// The switch at an event (FlowCallback): Y is continuous, the sensitivities
// (columns of `sens`, ny x Ns) jump, and the flow continues on the new branch.
// Returns false, and changes nothing, where no other maximum is as high as the
// current one at the event (the current branch was replaced inside the step,
// where it ended at a fold: FlowCallback::control_at).
bool switch_branch(FlowCallback& c, double s, const double* Y, Eigen::MatrixXd& sens) {
  // gap() leaves the gradients of H~ at both maxima in c.d and in dB.
  const double g = c.gap(s, Y);
  if (c.best_candidate < 0 || g > 1e-8 * (1.0 + std::abs(c.d->H))) return false;
  HamiltonianData& dB = (*c.candidate_data)[c.best_candidate];
  const Eigen::VectorXd uB = c.candidates[c.best_candidate].u;
  Eigen::VectorXd gradA(c.ny), fA(c.ny), gradB(c.ny), fB(c.ny);
  gradA << c.d->Hz, c.d->F;
  fA << c.tf * c.d->F, -c.tf * c.d->Hz;
  gradB << dB.Hz, dB.F;
  fB << c.tf * dB.F, -c.tf * dB.Hz;
  const Eigen::VectorXd dg = gradA - gradB;
  const double rate = dg.dot(fA);  // dg/ds before the switch (< 0 at a crossing)
  if (!(std::abs(rate) > 1e-14 * dg.cwiseAbs().dot(fA.cwiseAbs())))
    throw SolverError("a branch switch at t = " + format_time(s * c.tf) +
                      " s where the two maxima of H touch without crossing");
  for (int i = 0; i < sens.cols(); ++i) sens.col(i) -= (fA - fB) * (dg.dot(sens.col(i)) / rate);
  // The new branch's chord state first: dB may be the slot reused below.
  const Eigen::LLT<Eigen::MatrixXd> llt_B = dB.chord_llt;
  const std::vector<char> active_B = dB.chord_active;
  const bool valid_B = dB.chord_valid;
  for (auto& cand : c.candidates) FlowCallback::forget(cand);
  FlowCallback::Candidate& left = c.candidates.back();
  HamiltonianData& d_left = c.candidate_data->back();
  left.u = c.u;
  left.valid = true;
  d_left.chord_llt = c.d->chord_llt;
  d_left.chord_active = c.d->chord_active;
  d_left.chord_valid = c.d->chord_valid;
  c.u = uB;
  c.d->chord_llt = llt_B;
  c.d->chord_active = active_B;
  c.d->chord_valid = valid_B;
  c.u_valid = c.J_valid = false;
  c.switch_s.push_back(s);
  return true;
}

}  // namespace

struct ShootingFunction::Workspace {
  explicit Workspace(const Ocp& ocp) : data(ocp) {}
  sundials::Context context;
  HamiltonianData data;
  std::vector<HamiltonianData> candidate_data;  // branch switching: one per restart offset
  FlowCallback callback;
};

namespace {

// One arc [s0, s1] of the flow from Y0 with sensitivities S0 (ny x Ns, may be
// empty); `at_output(s, Y)` is called at each of `outputs` (increasing, in
// (s0, s1]), then Y and S hold the values at s1.
struct ArcRequest {
  int arc = 0;
  double s0 = 0.0, s1 = 1.0;
  std::vector<double> outputs;
  std::function<void(double, const double*)> at_output;
};

}  // namespace

ShootingFunction::ShootingFunction(std::shared_ptr<const Ocp> ocp, ShootingOptions options)
    : ocp_(std::move(ocp)),
      options_(std::move(options)),
      hamiltonian_(ocp_, options_.maximisation.value_or(ocp_->data().control_maximisation)) {
  const ProblemData& d = ocp_->data();
  nz_ = ocp_->nz();
  nu_ = ocp_->nu();
  K_ = options_.arcs;
  if (K_ < 1) throw InputError("--arcs must be at least 1");
  if (!(options_.rtol > 0.0) || !(options_.atol > 0.0))
    throw InputError("shooting tolerances must be positive");
  free_tf_ = d.tf.free;
  tf_fixed_ = d.tf.value;
  n_ = nz_ + 2 * nz_ * (K_ - 1) + (free_tf_ ? 1 : 0);
  z0_ = ocp_->initial_state();
  target_fixed_.assign(nz_, false);
  target_value_ = Eigen::VectorXd::Zero(nz_);
  for (const auto& t : d.target) {
    if (t.index < 0 || t.index >= nz_) throw InputError("target component out of range");
    target_fixed_[t.index] = true;
    target_value_(t.index) = t.value;
  }
  u_start_ = d.u_guess.replicate(1, K_);
  typical_y_.resize(2 * nz_);
  for (int i = 0; i < nz_; ++i) {
    typical_y_(i) = std::max({1.0, std::abs(z0_(i)), std::abs(target_value_(i))});
    typical_y_(nz_ + i) = 1.0;
  }
  typical_x_ = Eigen::VectorXd::Ones(n_);
  if (free_tf_) typical_x_(n_ - 1) = std::max(1.0, d.tf.value);

  const std::vector<std::string> cols = ocp_->state_column_names();
  for (int i = 0; i < nz_; ++i) unknown_names_.push_back("lambda_" + cols[i] + "(0)");
  for (int k = 1; k < K_; ++k) {
    const std::string at = " at node " + std::to_string(k);
    for (int i = 0; i < nz_; ++i) unknown_names_.push_back(cols[i] + at);
    for (int i = 0; i < nz_; ++i) unknown_names_.push_back("lambda_" + cols[i] + at);
  }
  if (free_tf_) unknown_names_.push_back("tf");
  for (int k = 1; k < K_; ++k) {
    const std::string at = " at node " + std::to_string(k);
    for (int i = 0; i < nz_; ++i) equation_names_.push_back("continuity of " + cols[i] + at);
    for (int i = 0; i < nz_; ++i) equation_names_.push_back("continuity of lambda_" + cols[i] + at);
  }
  for (int i = 0; i < nz_; ++i)
    equation_names_.push_back(target_fixed_[i] ? cols[i] + "(tf) = target"
                                               : "lambda_" + cols[i] + "(tf) = -dPhi/d" + cols[i]);
  if (free_tf_) equation_names_.push_back("H(tf) = 0");

  if (!(options_.branch_search_interval >= 0.0))
    throw InputError("the branch search interval must not be negative");
  if (options_.max_switches_per_arc < 0)
    throw InputError("the largest number of switches per arc must not be negative");
  if (options_.threads < 1) throw InputError("--threads must be at least 1");
  const int workspaces = std::min(options_.threads, K_);
  for (int t = 0; t < workspaces; ++t) work_.push_back(make_workspace());
}

std::unique_ptr<ShootingFunction::Workspace> ShootingFunction::make_workspace() const {
  auto w = std::make_unique<Workspace>(*ocp_);
  FlowCallback& c = w->callback;
  c.h = &hamiltonian_;
  c.d = &w->data;
  c.ny = 2 * nz_;
  c.names = ocp_->state_column_names();
  for (int i = 0; i < nz_; ++i) c.names.push_back("the costate of " + c.names[i]);
  c.u.resize(nu_);
  c.dY.resize(2 * nz_);
  c.J.resize(2 * nz_, 2 * nz_);
  c.local = options_.branch_switching && hamiltonian_.has_restarts();
  c.search_interval = options_.branch_search_interval;
  if (c.local) {
    const int restarts = hamiltonian_.restart_count();
    for (int j = 0; j <= restarts; ++j) w->candidate_data.emplace_back(*ocp_);
    c.candidates.resize(restarts + 1);
    c.candidate_data = &w->candidate_data;
    c.flow_current.resize(2 * nz_);
    c.flow_other.resize(2 * nz_);
  }
  return w;
}

// Arc k depends only on the unknowns and its own control warm start, so the
// arcs run on the workspaces' threads and give the same bits on any number.
void ShootingFunction::for_each_arc(const std::function<void(int, Workspace&)>& body) {
  parallel_for(K_, static_cast<int>(work_.size()), [&](int k, int t) { body(k, *work_[t]); });
}

ShootingFunction::~ShootingFunction() = default;

std::vector<double> Extremal::t() const {
  std::vector<double> out(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) out[i] = s[i] * tf;
  return out;
}

double ShootingFunction::tf(const Eigen::VectorXd& x) const {
  return free_tf_ ? x(n_ - 1) : tf_fixed_;
}

void ShootingFunction::check_size(const Eigen::VectorXd& x) const {
  if (x.size() != n_)
    throw InputError("shooting unknowns: expected " + std::to_string(n_) + " values, got " +
                     std::to_string(x.size()));
}

void ShootingFunction::set_control_guess(const Eigen::VectorXd& u) {
  if (u.size() != nu_) throw InputError("control guess has the wrong size");
  u_start_ = u.replicate(1, K_);
}

void ShootingFunction::set_control_guess(const std::vector<double>& s, const Eigen::MatrixXd& u) {
  if (u.rows() != nu_ || static_cast<int>(s.size()) != u.cols() || s.empty())
    throw InputError("control guess has the wrong shape");
  for (int k = 0; k < K_; ++k) {
    const double sk = node_s(k);
    std::size_t j = 0;
    while (j + 2 < s.size() && s[j + 1] < sk) ++j;
    if (s.size() == 1) {
      u_start_.col(k) = u.col(0);
    } else {
      const double w = std::clamp((sk - s[j]) / (s[j + 1] - s[j]), 0.0, 1.0);
      u_start_.col(k) = (1 - w) * u.col(j) + w * u.col(j + 1);
    }
  }
}

void ShootingFunction::set_typical_magnitudes(const Eigen::VectorXd& x) {
  check_size(x);
  typical_x_ = x.cwiseAbs().cwiseMax(1.0);
  for (int i = 0; i < nz_; ++i) {
    typical_y_(i) = std::max({1.0, std::abs(z0_(i)), std::abs(target_value_(i))});
    typical_y_(nz_ + i) = std::max(1.0, std::abs(x(i)));
  }
  for (int k = 1; k < K_; ++k)
    for (int i = 0; i < 2 * nz_; ++i)
      typical_y_(i) = std::max(typical_y_(i), std::abs(x(node_index(k) + i)));
}

namespace {

// Integrates one arc with CVODES, set up as every statlin integration is
// (integrators/cvodes_setup.hpp), plus the branch-switching event.
long integrate_arc(const ShootingOptions& options, SUNContext ctx, FlowCallback& cb,
                   const Eigen::VectorXd& typical_y, Eigen::VectorXd& Y, Eigen::MatrixXd& S,
                   std::vector<double> pbar, const ArcRequest& request) {
  const int ny = static_cast<int>(Y.size());
  const int Ns = static_cast<int>(S.cols());
  sundials::CvodesCallbacks callbacks;
  callbacks.rhs = flow_rhs;
  callbacks.jacobian = flow_jac;
  callbacks.sensitivity_rhs = flow_sens_rhs;
  callbacks.user_data = &cb;
  callbacks.message = &cb.cvodes_message;
  sundials::CvodesSettings settings;
  settings.bdf = options.bdf;
  settings.rtol = options.rtol;
  settings.atol_vector = options.atol * typical_y;
  settings.max_steps = options.max_steps;
  settings.pbar = pbar.data();
  if (Ns > 0) {
    // abstol of sensitivity i: sensitivity_rtol times the state's typical
    // magnitudes over the unknown's (CVODES' own EE rule, at the looser tolerance).
    settings.sensitivity_rtol = options.sensitivity_rtol;
    settings.sensitivity_atol.resize(ny, Ns);
    for (int i = 0; i < Ns; ++i)
      settings.sensitivity_atol.col(i) = (options.sensitivity_rtol / pbar[i]) * typical_y;
  }
  sundials::Cvodes cvodes(ctx, callbacks, settings, request.s0, Y, S);
  void* mem = cvodes.mem();
  N_Vector y = cvodes.y();
  sundials::check_cvodes(CVodeSetStopTime(mem, request.s1), "CVodeSetStopTime");
  if (cb.local) {
    sundials::check_cvodes(CVodeRootInit(mem, 1, branch_gap), "CVodeRootInit");
    int falling = -1;  // only where another maximum overtakes the current one
    sundials::check_cvodes(CVodeSetRootDirection(mem, &falling), "CVodeSetRootDirection");
    sundials::check_cvodes(CVodeSetNoInactiveRootWarn(mem), "CVodeSetNoInactiveRootWarn");
  }
  cb.failure.clear();
  cb.failure_s = std::nan("");
  cb.cvodes_message.clear();
  cb.deadline = options.deadline;
  // Step by step to s1 (the stop time), the outputs interpolated inside each
  // step: the steps, and so the points where the event function (and its
  // search for other maxima) is evaluated, are those of an integration
  // without outputs, and the extremal has the switches of S.
  int switches = 0;
  Eigen::MatrixXd sens_at_switch;
  sundials::Vector y_out = sundials::make_vector(ny, ctx);
  std::size_t next_output = 0;
  auto emit_outputs_to = [&](double reached) {
    for (; next_output < request.outputs.size() && request.outputs[next_output] <= reached;
         ++next_output) {
      if (!request.at_output) continue;
      const double target = request.outputs[next_output];
      if (target == reached) {
        request.at_output(target, N_VGetArrayPointer(y));
      } else {
        sundials::check_cvodes(CVodeGetDky(mem, target, 0, y_out.get()), "CVodeGetDky");
        request.at_output(target, N_VGetArrayPointer(y_out.get()));
      }
    }
  };
  for (realtype reached = request.s0; reached < request.s1;) {
    const int flag = CVode(mem, request.s1, y, &reached, CV_ONE_STEP);
    if (cb.fatal) std::rethrow_exception(std::exchange(cb.fatal, nullptr));
    if (flag < 0) {
      std::ostringstream msg;
      msg << "CVODES failed on arc " << request.arc << " at t = " << format_time(reached * cb.tf)
          << " s: " << sundials::cvodes_flag_name(flag);
      if (!cb.failure.empty())
        msg << " (at t = " << format_time(cb.failure_s * cb.tf) << " s: " << cb.failure << ")";
      else if (!cb.cvodes_message.empty())
        msg << " (" << cb.cvodes_message << ")";
      throw SolverError(msg.str());
    }
    emit_outputs_to(reached);
    if (flag != CV_ROOT_RETURN) continue;
    if (++switches > options.max_switches_per_arc)
      throw SolverError("more than " + std::to_string(options.max_switches_per_arc) +
                        " switches between maxima of H on arc " + std::to_string(request.arc) +
                        " (by t = " + format_time(reached * cb.tf) + " s): chattering?");
    sens_at_switch.resize(ny, Ns);
    cvodes.get_sensitivities();
    for (int i = 0; i < Ns; ++i)
      sens_at_switch.col(i) =
          Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(cvodes.yS(i)), ny);
    try {
      // false: CVODES goes on from the event, as it would have.
      if (!switch_branch(cb, reached, N_VGetArrayPointer(y), sens_at_switch)) continue;
    } catch (const ControlMaximisationError& e) {
      throw SolverError("at a branch switch at t = " + format_time(reached * cb.tf) +
                        " s: " + e.what());
    }
    for (int i = 0; i < Ns; ++i)
      Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(cvodes.yS(i)), ny) = sens_at_switch.col(i);
    cvodes.restart(reached);
    sundials::check_cvodes(CVodeSetStopTime(mem, request.s1), "CVodeSetStopTime");
  }
  Y = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y), ny);
  cvodes.get_sensitivities();
  for (int i = 0; i < Ns; ++i)
    S.col(i) = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(cvodes.yS(i)), ny);
  return cvodes.steps();
}

}  // namespace

void ShootingFunction::evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& S) {
  evaluate_impl(x, S, nullptr);
}

void ShootingFunction::evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& S, Eigen::MatrixXd& J) {
  evaluate_impl(x, S, &J);
}

void ShootingFunction::evaluate_impl(const Eigen::VectorXd& x, Eigen::VectorXd& S,
                                     Eigen::MatrixXd* J) {
  check_size(x);
  if (!x.allFinite()) throw SolverError("the shooting unknowns are not finite");
  const double T = tf(x);
  if (!(T > 0.0)) throw SolverError("the final time must be positive, got tf = " + format_time(T));
  const int nz = nz_, ny = 2 * nz_;
  S.resize(n_);
  if (J != nullptr) J->setZero(n_, n_);
  Eigen::MatrixXd u_found = u_start_;
  std::vector<long> steps(K_, 0);
  std::vector<std::vector<double>> switches(K_);
  // Each arc writes its own rows of S and J, its column of u_found and its
  // entries of steps and switches.
  for_each_arc([&](int k, Workspace& w) {
    FlowCallback& cb = w.callback;
    cb.tf = T;
    cb.switch_s.clear();
    Eigen::VectorXd Y(ny);
    if (k == 0)
      Y << z0_, x.head(nz);
    else
      Y = x.segment(node_index(k), ny);
    // Columns of this arc's initial unknowns: lambda(0) for the first arc, Y_k after.
    const int first_col = k == 0 ? 0 : node_index(k);
    const int n_init = k == 0 ? nz : ny;
    Eigen::MatrixXd sens;
    std::vector<double> pbar;
    cb.tf_sensitivity = -1;
    if (J != nullptr) {
      const int Ns = n_init + (free_tf_ ? 1 : 0);
      sens = Eigen::MatrixXd::Zero(ny, Ns);
      for (int i = 0; i < n_init; ++i) {
        sens(ny - n_init + i, i) = 1.0;
        pbar.push_back(typical_x_(first_col + i));
      }
      if (free_tf_) {
        cb.tf_sensitivity = n_init;
        pbar.push_back(typical_x_(n_ - 1));
      }
    } else {
      sens.resize(ny, 0);
    }
    cb.u = u_start_.col(k);
    const double s0 = node_s(k), s1 = node_s(k + 1);
    try {
      cb.start_branch(Y.data());
    } catch (const ControlMaximisationError& e) {
      throw SolverError("no control maximiser at t = " + format_time(s0 * T) + " s (start of arc " +
                        std::to_string(k) + "): " + e.what());
    }
    u_found.col(k) = cb.u;
    ArcRequest request;
    request.arc = k;
    request.s0 = s0;
    request.s1 = s1;
    request.outputs = {s1};
    steps[k] = integrate_arc(options_, w.context, cb, typical_y_, Y, sens, pbar, request);
    switches[k] = cb.switch_s;

    if (k + 1 < K_) {
      // Continuity at node k+1: Y_{k+1}^- - Y_{k+1}.
      const int row = k * ny;
      const int next = node_index(k + 1);
      S.segment(row, ny) = Y - x.segment(next, ny);
      if (J != nullptr) {
        J->block(row, first_col, ny, n_init) = sens.leftCols(n_init);
        if (free_tf_) J->block(row, n_ - 1, ny, 1) = sens.col(n_init);
        J->block(row, next, ny, ny) -= Eigen::MatrixXd::Identity(ny, ny);
      }
      return;
    }

    // Terminal conditions at the end of the last arc.
    const int row = (K_ - 1) * ny;
    const Eigen::VectorXd zf = Y.head(nz), lf = Y.tail(nz);
    Eigen::VectorXd phi_z(nz);
    ocp_->terminal_cost_gradient(zf.data(), phi_z.data());
    Eigen::MatrixXd dT = Eigen::MatrixXd::Zero(nz + (free_tf_ ? 1 : 0), ny);
    Eigen::MatrixXd phi_zz;
    if (J != nullptr) {
      phi_zz.resize(nz, nz);
      ocp_->terminal_cost_hessian(zf.data(), phi_zz.data());
    }
    for (int i = 0; i < nz; ++i) {
      if (target_fixed_[i]) {
        S(row + i) = zf(i) - target_value_(i);
        dT(i, i) = 1.0;
      } else {
        S(row + i) = lf(i) + phi_z(i);
        dT(i, nz + i) = 1.0;
        if (J != nullptr) dT.row(i).head(nz) += phi_zz.row(i);
      }
    }
    if (free_tf_) {
      // H~(tf) = 0; dH~/du = 0 at u*, so dH~/dY = (dH~/dz, F).
      try {
        cb.control_at(Y.data());
      } catch (const ControlMaximisationError& e) {
        throw SolverError("no control maximiser at tf = " + format_time(T) + " s: " + e.what());
      }
      HamiltonianData& d = w.data;
      S(row + nz) = hamiltonian_.gradient(zf.data(), lf.data(), cb.u.data(), d);
      dT.row(nz).head(nz) = d.Hz.transpose();
      dT.row(nz).tail(nz) = d.F.transpose();
    }
    if (J != nullptr) {
      const int rows = static_cast<int>(dT.rows());
      J->block(row, first_col, rows, n_init).noalias() = dT * sens.leftCols(n_init);
      if (free_tf_) J->block(row, n_ - 1, rows, 1).noalias() = dT * sens.col(n_init);
    }
  });
  if (!S.allFinite()) throw SolverError("the shooting function is not finite");
  if (J != nullptr && !J->allFinite()) throw SolverError("the shooting Jacobian is not finite");
  u_start_ = u_found;
  last_steps_ = 0;
  last_switch_t_.clear();
  for (int k = 0; k < K_; ++k) {
    last_steps_ += steps[k];
    for (double s : switches[k]) last_switch_t_.push_back(s * T);
  }
}

void ShootingFunction::set_tolerances(double rtol, double atol) {
  if (!(rtol > 0.0) || !(atol > 0.0)) throw InputError("shooting tolerances must be positive");
  options_.rtol = rtol;
  options_.atol = atol;
}

Eigen::VectorXd ShootingFunction::unknowns(const Eigen::VectorXd& costate0, double tf) {
  if (costate0.size() != nz_) throw InputError("costate0 has the wrong size");
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n_);
  x.head(nz_) = costate0;
  if (free_tf_) x(n_ - 1) = tf;
  const double T = free_tf_ ? tf : tf_fixed_;
  if (K_ == 1) return x;
  if (!(T > 0.0)) throw InputError("the final time must be positive");
  // Each arc starts where the last ended: serial, on the first workspace.
  Workspace& w = *work_.front();
  FlowCallback& cb = w.callback;
  cb.tf = T;
  cb.tf_sensitivity = -1;
  Eigen::VectorXd Y(2 * nz_);
  Y << z0_, costate0;
  Eigen::MatrixXd none(2 * nz_, 0);
  for (int k = 0; k + 1 < K_; ++k) {
    cb.u = u_start_.col(k);
    try {
      cb.start_branch(Y.data());
    } catch (const ControlMaximisationError& e) {
      throw SolverError("no control maximiser at t = " + format_time(node_s(k) * T) +
                        " s: " + e.what());
    }
    ArcRequest request;
    request.arc = k;
    request.s0 = node_s(k);
    request.s1 = node_s(k + 1);
    request.outputs = {request.s1};
    integrate_arc(options_, w.context, cb, typical_y_, Y, none, {}, request);
    x.segment(node_index(k + 1), 2 * nz_) = Y;
    if (k + 2 < K_) u_start_.col(k + 1) = cb.u;
  }
  return x;
}

Eigen::VectorXd ShootingFunction::unknowns(const Eigen::VectorXd& costate0, double tf,
                                           const std::vector<double>& s, const Eigen::MatrixXd& z,
                                           const Eigen::MatrixXd& costate) const {
  if (costate0.size() != nz_) throw InputError("costate0 has the wrong size");
  if (z.rows() != nz_ || costate.rows() != nz_ || z.cols() != static_cast<int>(s.size()) ||
      costate.cols() != z.cols() || s.size() < 2)
    throw InputError("the trajectory guess has the wrong shape");
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n_);
  x.head(nz_) = costate0;
  if (free_tf_) x(n_ - 1) = tf;
  for (int k = 1; k < K_; ++k) {
    const double sk = node_s(k);
    std::size_t j = 0;
    while (j + 2 < s.size() && s[j + 1] < sk) ++j;
    const double w = std::clamp((sk - s[j]) / (s[j + 1] - s[j]), 0.0, 1.0);
    x.segment(node_index(k), nz_) = (1 - w) * z.col(j) + w * z.col(j + 1);
    x.segment(node_index(k) + nz_, nz_) = (1 - w) * costate.col(j) + w * costate.col(j + 1);
  }
  return x;
}

namespace {

// One arc's samples, in increasing s.
struct ArcSamples {
  std::vector<double> s;
  std::vector<char> added;  // not one of the uniform samples
  std::vector<Eigen::VectorXd> z, costate, u;
  std::vector<double> hamiltonian;
  std::vector<double> switch_s;
  // Sample k of `from` appended.
  void append(const ArcSamples& from, std::size_t k) {
    s.push_back(from.s[k]);
    added.push_back(from.added[k]);
    z.push_back(from.z[k]);
    costate.push_back(from.costate[k]);
    u.push_back(from.u[k]);
    hamiltonian.push_back(from.hamiltonian[k]);
  }
};

// u's periodic components (periods > 0) moved by whole periods to within half
// a period of ref's.
void unwrap_toward(Eigen::VectorXd& u, const Eigen::VectorXd& ref, const Eigen::VectorXd& periods) {
  for (Eigen::Index i = 0; i < periods.size(); ++i)
    if (periods(i) > 0) u(i) -= periods(i) * std::round((u(i) - ref(i)) / periods(i));
}

// Each sample's periodic controls onto the representative nearest the one
// before it (the first's toward `ref` when given).
void unwrap(ArcSamples& a, const Eigen::VectorXd& periods, const Eigen::VectorXd* ref = nullptr) {
  if (periods.size() == 0) return;
  for (std::size_t i = 0; i < a.u.size(); ++i)
    if (i > 0)
      unwrap_toward(a.u[i], a.u[i - 1], periods);
    else if (ref != nullptr)
      unwrap_toward(a.u[i], *ref, periods);
}

// The intervals of `a` where the linear interpolation of u is not u: the
// midpoints of their halves, to sample next, and in `missed` the samples of
// `mid` that showed it. An interval is probed when `mid` has its midpoint; it
// misses when u there differs from the mean of its ends by more than tol
// times the control's scale, and is halved while wider than 2 min_width.
std::vector<double> unresolved_midpoints(const ArcSamples& a, ArcSamples& mid,
                                         const Eigen::VectorXd& scale,
                                         const Eigen::VectorXd& periods, double tol,
                                         double min_width, ArcSamples& missed) {
  std::vector<double> next;
  missed = ArcSamples{};
  std::size_t m = 0;
  for (std::size_t i = 0; i + 1 < a.s.size(); ++i) {
    const double lo = a.s[i], hi = a.s[i + 1];
    while (m < mid.s.size() && mid.s[m] <= lo) ++m;
    if (m >= mid.s.size() || mid.s[m] >= hi) continue;  // not probed
    if (periods.size() != 0) unwrap_toward(mid.u[m], a.u[i], periods);
    const Eigen::VectorXd linear = 0.5 * (a.u[i] + a.u[i + 1]);
    const double miss = ((mid.u[m] - linear).cwiseAbs().cwiseQuotient(scale)).maxCoeff();
    if (!(miss > tol)) continue;
    missed.append(mid, m);
    if (hi - lo > 2 * min_width) {
      next.push_back(0.5 * (lo + mid.s[m]));
      next.push_back(0.5 * (mid.s[m] + hi));
    }
  }
  return next;
}

// a and b merged in increasing s (b's samples at times a has are dropped).
ArcSamples merged(const ArcSamples& a, const ArcSamples& b) {
  ArcSamples out;
  out.switch_s = a.switch_s;
  std::size_t i = 0, j = 0;
  while (i < a.s.size() || j < b.s.size()) {
    if (j >= b.s.size() || (i < a.s.size() && a.s[i] <= b.s[j])) {
      if (j < b.s.size() && b.s[j] == a.s[i]) ++j;
      out.append(a, i++);
    } else {
      out.append(b, j++);
    }
  }
  return out;
}

}  // namespace

Extremal ShootingFunction::extremal(const Eigen::VectorXd& x, int points_per_arc,
                                    double control_tol) {
  check_size(x);
  if (points_per_arc < 2) throw InputError("an extremal needs at least 2 points per arc");
  const double T = tf(x);
  if (!(T > 0.0)) throw SolverError("the final time must be positive");
  const int nz = nz_, ny = 2 * nz_, P = points_per_arc;
  std::vector<ArcSamples> arcs(static_cast<std::size_t>(K_));
  for_each_arc([&](int k, Workspace& w) {
    FlowCallback& cb = w.callback;
    cb.tf = T;
    cb.tf_sensitivity = -1;
    const double s0 = node_s(k), s1 = node_s(k + 1);
    Eigen::VectorXd Y0(ny);
    if (k == 0)
      Y0 << z0_, x.head(nz);
    else
      Y0 = x.segment(node_index(k), ny);
    // The arc integrated from its start, sampled at `outputs` (increasing,
    // inside (s0, s1]); with_start: s0 too. The steps, and so the switches,
    // are those of an integration without outputs (integrate_arc).
    // uniform_pass: the samples of the first integration, at the uniform points.
    auto sample = [&](const std::vector<double>& outputs, bool uniform_pass) {
      const bool with_start = uniform_pass;
      ArcSamples a;
      auto record = [&](double s, const double* Y) {
        try {
          cb.control_at(Y);
        } catch (const ControlMaximisationError& err) {
          throw SolverError("no control maximiser at t = " + format_time(s * T) +
                            " s: " + err.what());
        }
        a.s.push_back(s);
        a.added.push_back(uniform_pass ? 0 : 1);
        a.z.push_back(Eigen::Map<const Eigen::VectorXd>(Y, nz));
        a.costate.push_back(Eigen::Map<const Eigen::VectorXd>(Y + nz, nz));
        a.u.push_back(cb.u);
        a.hamiltonian.push_back(hamiltonian_.value(Y, Y + nz, cb.u.data(), w.data));
      };
      cb.switch_s.clear();
      cb.u = u_start_.col(k);
      Eigen::VectorXd Y = Y0;
      try {
        cb.start_branch(Y.data());
      } catch (const ControlMaximisationError& err) {
        throw SolverError("no control maximiser at t = " + format_time(s0 * T) +
                          " s: " + err.what());
      }
      if (with_start) record(s0, Y.data());
      Eigen::MatrixXd none(ny, 0);
      ArcRequest request;
      request.arc = k;
      request.s0 = s0;
      request.s1 = s1;
      request.outputs = outputs;
      request.at_output = [&](double s, const double* Yp) { record(s, Yp); };
      integrate_arc(options_, w.context, cb, typical_y_, Y, none, {}, request);
      a.switch_s = cb.switch_s;
      return a;
    };
    std::vector<double> uniform;
    for (int i = 1; i < P; ++i)
      uniform.push_back(i + 1 == P ? s1 : s0 + (s1 - s0) * static_cast<double>(i) / (P - 1));
    ArcSamples a = sample(uniform, true);
    const Eigen::VectorXd& periods = ocp_->data().control_periods;
    if (control_tol > 0.0) unwrap(a, periods);
    if (control_tol > 0.0) {
      const double min_width = 1e-7 * (s1 - s0);
      Eigen::VectorXd scale = Eigen::VectorXd::Constant(nu_, 1e-300);
      for (const Eigen::VectorXd& u : a.u) scale = scale.cwiseMax(u.cwiseAbs());
      // Both sides of each switch (steps end at switches: the sample at the
      // switch is on the branch before it, the one after on the next).
      std::vector<double> sides;
      for (double sw : a.switch_s)
        for (double p : {sw, sw + min_width})
          if (p > s0 && p < s1 && !std::binary_search(a.s.begin(), a.s.end(), p))
            sides.push_back(p);
      std::sort(sides.begin(), sides.end());
      sides.erase(std::unique(sides.begin(), sides.end()), sides.end());
      if (!sides.empty()) {
        a = merged(a, sample(sides, false));
        unwrap(a, periods);
      }
      // Then the midpoint of every interval, and of the halves of those that miss.
      std::vector<double> probe;
      for (std::size_t i = 0; i + 1 < a.s.size(); ++i)
        if (a.s[i + 1] - a.s[i] > 2 * min_width) probe.push_back(0.5 * (a.s[i] + a.s[i + 1]));
      for (int level = 0; level < 40 && !probe.empty(); ++level) {
        ArcSamples mid = sample(probe, false), missed;
        const std::vector<double> next =
            unresolved_midpoints(a, mid, scale, periods, control_tol, min_width, missed);
        a = merged(a, missed);  // the midpoints where interpolation was already right add nothing
        probe = next;
      }
    }
    arcs[static_cast<std::size_t>(k)] = std::move(a);
  });
  // One representative of the periodic controls along the whole extremal.
  if (control_tol > 0.0)
    for (int k = 1; k < K_; ++k) {
      const ArcSamples& before = arcs[static_cast<std::size_t>(k - 1)];
      if (!before.u.empty())
        unwrap(arcs[static_cast<std::size_t>(k)], ocp_->data().control_periods, &before.u.back());
    }
  Extremal e;
  e.tf = T;
  int M = 0;
  for (const ArcSamples& a : arcs) M += static_cast<int>(a.s.size());
  e.s.reserve(M);
  e.arc.reserve(M);
  e.z.resize(nz, M);
  e.costate.resize(nz, M);
  e.u.resize(nu_, M);
  e.hamiltonian.resize(M);
  e.added.reserve(M);
  int col = 0;
  for (int k = 0; k < K_; ++k) {
    const ArcSamples& a = arcs[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < a.s.size(); ++i, ++col) {
      e.s.push_back(a.s[i]);
      e.arc.push_back(k);
      e.added.push_back(a.added[i]);
      e.z.col(col) = a.z[i];
      e.costate.col(col) = a.costate[i];
      e.u.col(col) = a.u[i];
      e.hamiltonian(col) = a.hamiltonian[i];
    }
  }
  for (const ArcSamples& a : arcs)
    for (double s : a.switch_s) e.switch_t.push_back(s * T);
  return e;
}

}  // namespace statlin
