#include "solvers/newton.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <nlopt.hpp>
#include <sstream>
#include <utility>

#include "core/clock.hpp"
#include "core/errors.hpp"
#include "integrators/sundials_handles.hpp"

namespace statlin {

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

// Everything the KINSOL and NLopt callbacks share: the system, the scalings,
// the best point evaluated so far (the restart point after a failure) and the
// last Jacobian (KINSOL asks for it at the point whose residual it just had).
struct SolveState {
  NonlinearSystem* system = nullptr;
  int n = 0;
  Eigen::VectorXd typical, fscale;
  NewtonSummary* summary = nullptr;
  Clock::time_point start, deadline;

  Eigen::VectorXd x, F;
  Eigen::MatrixXd J;
  Eigen::VectorXd best_x, best_F;
  double best_norm = inf;
  Eigen::VectorXd jac_x, jac_F;
  Eigen::MatrixXd jac;
  bool jac_valid = false;
  bool jacobian_with_residual = false;  // NewtonOptions::jacobian_with_every_residual
  Eigen::MatrixXd spare_J;
  std::exception_ptr fatal;
  bool timed_out = false;
  StopFlag stop = nullptr;
  std::string kinsol_message;

  double scaled_norm(const Eigen::VectorXd& f) const {
    return fscale.size() == f.size() ? (fscale.cwiseProduct(f)).cwiseAbs().maxCoeff()
                                     : f.cwiseAbs().maxCoeff();
  }
  void note(const Eigen::VectorXd& at, const Eigen::VectorXd& f) {
    const double v = scaled_norm(f);
    if (v < best_norm) {
      best_norm = v;
      best_x = at;
      best_F = f;
    }
  }
  void failed(const std::string& why) {
    ++summary->recoverable_failures;
    summary->last_failure = why;
  }
  // Residual at x into F; false when it cannot be evaluated there.
  bool residual(const Eigen::VectorXd& at, Eigen::VectorXd& f) {
    if (jacobian_with_residual) return jacobian(at, f, spare_J);
    const auto t0 = Clock::now();
    ++summary->residual_evaluations;
    bool ok = true;
    try {
      system->residual(at, f);
      if (!f.allFinite()) throw SolverError("the residual is not finite");
    } catch (const SolverError& e) {
      failed(e.what());
      ok = false;
    }
    summary->evaluation_s += seconds_since(t0);
    if (ok) note(at, f);
    return ok;
  }
  bool jacobian(const Eigen::VectorXd& at, Eigen::VectorXd& f, Eigen::MatrixXd& j) {
    if (jac_valid && jac_x.size() == at.size() &&
        std::memcmp(jac_x.data(), at.data(), sizeof(double) * at.size()) == 0) {
      j = jac;
      f = jac_F;
      return true;
    }
    const auto t0 = Clock::now();
    ++summary->residual_evaluations;
    ++summary->jacobian_evaluations;
    bool ok = true;
    try {
      system->residual_and_jacobian(at, f, j);
      if (!f.allFinite() || !j.allFinite())
        throw SolverError("the residual or its Jacobian is not finite");
    } catch (const SolverError& e) {
      failed(e.what());
      ok = false;
    }
    summary->evaluation_s += seconds_since(t0);
    if (!ok) return false;
    note(at, f);
    jac_x = at;
    jac = j;
    jac_F = f;
    jac_valid = true;
    return true;
  }
};

template <class Body>
int guarded(SolveState& s, Body body) {
  if (stop_requested(s.stop)) {
    s.fatal = std::make_exception_ptr(Interrupted("the Newton solve was interrupted"));
    return -1;
  }
  if (Clock::now() > s.deadline) {
    s.timed_out = true;
    return -1;
  }
  try {
    return body();
  } catch (...) {
    s.fatal = std::current_exception();
    return -1;
  }
}

int kinsol_residual(N_Vector u, N_Vector f, void* user) {
  auto& s = *static_cast<SolveState*>(user);
  return guarded(s, [&] {
    s.x = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(u), s.n);
    if (!s.residual(s.x, s.F)) return 1;  // recoverable: KINSOL halves the step
    Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(f), s.n) = s.F;
    return 0;
  });
}

int kinsol_jacobian(N_Vector u, N_Vector fu, SUNMatrix Jac, void* user, N_Vector, N_Vector) {
  auto& s = *static_cast<SolveState*>(user);
  return guarded(s, [&] {
    s.x = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(u), s.n);
    // KINSOL forms the Jacobian once per Newton iterate (msbset = 1).
    s.summary->residual_history.push_back(
        s.scaled_norm(Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(fu), s.n)));
    if (!s.jacobian(s.x, s.F, s.J)) return 1;
    Eigen::Map<Eigen::MatrixXd>(SM_DATA_D(Jac), s.n, s.n) = s.J;
    return 0;
  });
}

void check(int flag, const char* call) {
  if (flag < 0) throw SolverError(std::string("KINSOL set-up failed in ") + call);
}

std::string kinsol_flag_name(int flag) {
  return sundials::take_flag_name(KINGetReturnFlagName(flag), "KIN_" + std::to_string(flag));
}

// One KINSOL run from x (updated to KINSOL's last iterate). Returns KINSOL's flag.
int run_kinsol(SolveState& s, const NewtonOptions& options, double max_step, Eigen::VectorXd& x,
               long& iterations, double& last_step) {
  const int n = s.n;
  sundials::Context context;
  sundials::Vector u = sundials::make_vector(n, context);
  sundials::Vector u_scale = sundials::make_vector(n, context);
  sundials::Vector f_scale = sundials::make_vector(n, context);
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(u.get()), n) = x;
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(u_scale.get()), n) = s.typical.cwiseInverse();
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(f_scale.get()), n) = s.fscale;
  sundials::Matrix A(SUNDenseMatrix(n, n, context));
  sundials::LinearSolver LS(SUNLinSol_Dense(u.get(), A.get(), context));
  sundials::KinsolMemory kinsol(KINCreate(context));
  void* mem = kinsol.get();
  check(KINInit(mem, kinsol_residual, u.get()), "KINInit");
  check(KINSetUserData(mem, &s), "KINSetUserData");
  check(KINSetErrHandlerFn(mem, sundials::record_message, &s.kinsol_message), "KINSetErrHandlerFn");
  check(KINSetLinearSolver(mem, LS.get(), A.get()), "KINSetLinearSolver");
  check(KINSetJacFn(mem, kinsol_jacobian), "KINSetJacFn");
  check(KINSetMaxSetupCalls(mem, 1), "KINSetMaxSetupCalls");  // exact Newton
  check(KINSetNumMaxIters(mem, options.max_iterations), "KINSetNumMaxIters");
  check(KINSetFuncNormTol(mem, options.tolerance), "KINSetFuncNormTol");
  check(KINSetScaledStepTol(mem, options.step_tolerance), "KINSetScaledStepTol");
  check(KINSetMaxNewtonStep(mem, max_step), "KINSetMaxNewtonStep");
  s.kinsol_message.clear();
  const int flag = KINSol(mem, u.get(), options.line_search ? KIN_LINESEARCH : KIN_NONE,
                          u_scale.get(), f_scale.get());
  long nni = 0;
  KINGetNumNonlinSolvIters(mem, &nni);
  iterations = nni;
  realtype step = 0.0;
  KINGetStepLength(mem, &step);
  last_step = step;
  x = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(u.get()), n);
  return flag;
}

struct NloptData {
  SolveState* state;
  double f_fail;  // returned where the residual cannot be evaluated: worse than the start
};

// 1/2 |D F(T xi)|^2 in the scaled unknowns xi = x / T, gradient T J^T D^2 F.
double nlopt_objective(unsigned n, const double* xi, double* grad, void* data) {
  auto& d = *static_cast<NloptData*>(data);
  SolveState& s = *d.state;
  if (stop_requested(s.stop)) {
    s.fatal = std::make_exception_ptr(Interrupted("the Newton solve was interrupted"));
    throw nlopt::forced_stop();
  }
  if (Clock::now() > s.deadline) {
    s.timed_out = true;
    throw nlopt::forced_stop();
  }
  ++s.summary->nlopt_evaluations;
  const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(xi, n).cwiseProduct(s.typical);
  bool ok;
  try {
    ok = grad != nullptr ? s.jacobian(x, s.F, s.J) : s.residual(x, s.F);
  } catch (...) {
    s.fatal = std::current_exception();
    throw nlopt::forced_stop();
  }
  if (!ok) {
    if (grad != nullptr) std::fill(grad, grad + n, 0.0);
    return d.f_fail;
  }
  const Eigen::VectorXd r = s.fscale.cwiseProduct(s.F);
  if (grad != nullptr) {
    Eigen::Map<Eigen::VectorXd> g(grad, n);
    g.noalias() = s.J.transpose() * s.fscale.cwiseProduct(r);
    g = g.cwiseProduct(s.typical);
  }
  return 0.5 * r.squaredNorm();
}

}  // namespace

std::string NewtonSummary::report() const {
  std::ostringstream s;
  s.precision(4);
  s << solver << ": " << (converged ? "converged" : "NOT converged") << " (" << termination
    << ")\n";
  s << "  iterations " << iterations << " in " << kinsol_runs << " KINSOL run(s), residual evals "
    << residual_evaluations << ", Jacobians " << jacobian_evaluations << ", recoverable failures "
    << recoverable_failures;
  if (nlopt_evaluations > 0) s << ", NLopt evals " << nlopt_evaluations;
  s << "\n  residual " << residual << " (scaled " << scaled_residual << "), worst equation "
    << worst_equation_name << "\n  residual history:";
  for (double r : residual_history) s << " " << r;
  s << "\n  wall " << wall_s << " s (evaluations " << evaluation_s << " s)";
  if (!last_failure.empty()) s << "\n  last recoverable failure: " << last_failure;
  return s.str();
}

NewtonResult solve_nonlinear_system(NonlinearSystem& system, const Eigen::VectorXd& x0,
                                    const NewtonOptions& options) {
  NewtonResult result;
  NewtonSummary& summary = result.summary;
  const int n = system.size();
  if (x0.size() != n)
    throw InputError("initial guess: expected " + std::to_string(n) + " unknowns, got " +
                     std::to_string(x0.size()));
  SolveState s;
  s.system = &system;
  s.jacobian_with_residual = options.jacobian_with_every_residual;
  s.stop = options.stop;
  s.n = n;
  s.summary = &summary;
  s.start = Clock::now();
  s.deadline = s.start + std::chrono::duration_cast<Clock::duration>(
                             std::chrono::duration<double>(options.max_wall_s));
  s.typical = options.unknown_scale.size() > 0 ? options.unknown_scale.cwiseAbs()
                                               : Eigen::VectorXd(x0.cwiseAbs().cwiseMax(1.0));
  if (s.typical.size() != n || !(s.typical.minCoeff() > 0.0))
    throw InputError("unknown_scale must have one positive entry per unknown");

  auto finish = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& F, std::string why) {
    result.x = x;
    result.unknown_scale = s.typical;
    result.equation_scale = s.fscale;
    result.residual = F;
    summary.termination = std::move(why);
    if (F.size() == n) {
      summary.residual = F.cwiseAbs().maxCoeff();
      Eigen::Index worst = 0;
      summary.scaled_residual = s.fscale.cwiseProduct(F).cwiseAbs().maxCoeff(&worst);
      summary.worst_equation = static_cast<int>(worst);
      summary.worst_equation_name = system.equation_name(summary.worst_equation);
      summary.converged = summary.scaled_residual <= options.tolerance;
      if (summary.residual_history.empty() ||
          summary.residual_history.back() != summary.scaled_residual)
        summary.residual_history.push_back(summary.scaled_residual);
    }
    summary.wall_s = seconds_since(s.start);
    return result;
  };

  // The Jacobian at x0 fixes the equation scaling (and is KINSOL's first Jacobian).
  s.fscale = Eigen::VectorXd::Ones(n);
  Eigen::VectorXd F0;
  Eigen::MatrixXd J0;
  if (!s.jacobian(x0, F0, J0))
    return finish(x0, Eigen::VectorXd(),
                  "the residual cannot be evaluated at the initial guess: " + summary.last_failure);
  if (options.equation_scale.size() > 0) {
    if (options.equation_scale.size() != n || !(options.equation_scale.minCoeff() > 0.0))
      throw InputError("equation_scale must have one positive entry per equation");
    s.fscale = options.equation_scale;
  } else {
    const Eigen::MatrixXd Js = J0 * s.typical.asDiagonal();
    for (int i = 0; i < n; ++i) {
      const double r = Js.row(i).cwiseAbs().maxCoeff();
      s.fscale(i) = r > 0.0 && std::isfinite(r) ? 1.0 / r : 1.0 / std::max(1.0, std::abs(F0(i)));
    }
  }
  s.best_norm = inf;
  s.note(x0, F0);

  Eigen::VectorXd x = x0;
  // KINSOL's default, 1000 |x0|_scaled, is at least 1: a zero guess (a costate
  // of 0) would crawl towards the solution in unit steps.
  const double default_step =
      1000.0 * std::max(x0.cwiseQuotient(s.typical).norm(), std::sqrt(static_cast<double>(n)));
  double max_step = options.max_step > 0.0 ? options.max_step : default_step;
  std::string why;
  auto kinsol_runs = [&](int runs) {
    for (int run = 0; run < runs; ++run) {
      const double norm_before = s.best_norm;
      long iterations = 0;
      double last_step = 0.0;
      const int flag = run_kinsol(s, options, max_step, x, iterations, last_step);
      ++summary.kinsol_runs;
      summary.iterations += static_cast<int>(iterations);
      if (s.fatal) std::rethrow_exception(std::exchange(s.fatal, nullptr));
      why = "KINSOL: " + kinsol_flag_name(flag);
      if (s.timed_out) return;
      if (flag < 0 && !s.kinsol_message.empty()) why += " (" + s.kinsol_message + ")";
      if (s.best_norm <= options.tolerance) return;
      // Stalled: restart from the best point with a shorter maximum step, as
      // long as the previous run made progress.
      if (!(s.best_norm < 0.9 * norm_before) && run > 0) return;
      x = s.best_x;
      max_step = 0.1 * (last_step > 0.0 ? std::min(max_step, last_step) : max_step);
    }
  };

  kinsol_runs(1 + std::max(options.restarts, 0));
  if (s.timed_out) return finish(s.best_x, s.best_F, why + "; wall-time limit reached");
  if (s.best_norm <= options.tolerance) return finish(s.best_x, s.best_F, why);

  // A stall within 1000 x the tolerance is the noise floor of the residual,
  // not a basin problem: a minimiser cannot do better than Newton there.
  if (options.nlopt_fallback && s.best_norm > 1e3 * options.tolerance) {
    summary.solver = "KINSOL + NLopt " + options.nlopt_algorithm;
    NloptData data{&s, 0.5 * std::pow(s.best_norm, 2) * n * 10 + 1.0};
    std::string nlopt_why;
    try {
      nlopt::opt opt(options.nlopt_algorithm.c_str(), static_cast<unsigned>(n));
      opt.set_min_objective(nlopt_objective, &data);
      opt.set_maxeval(options.nlopt_max_evaluations);
      opt.set_stopval(0.5 * options.tolerance * options.tolerance);
      opt.set_ftol_rel(1e-15);
      opt.set_xtol_rel(1e-15);
      std::vector<double> xi(n);
      for (int i = 0; i < n; ++i) xi[i] = s.best_x(i) / s.typical(i);
      double f = 0.0;
      const nlopt::result r = opt.optimize(xi, f);
      nlopt_why = "NLopt result " + std::to_string(static_cast<int>(r));
    } catch (const std::exception& e) {
      if (s.fatal) std::rethrow_exception(std::exchange(s.fatal, nullptr));
      nlopt_why = std::string("NLopt stopped: ") + e.what();
    }
    if (s.timed_out) return finish(s.best_x, s.best_F, nlopt_why + "; wall-time limit reached");
    // Polish the minimiser's best point with Newton.
    x = s.best_x;
    max_step = options.max_step > 0.0 ? options.max_step : default_step;
    kinsol_runs(1 + std::max(options.restarts, 0));
    why = nlopt_why + ", then " + why;
    if (s.timed_out) why += "; wall-time limit reached";
  }
  return finish(s.best_x, s.best_F, why);
}

}  // namespace statlin
