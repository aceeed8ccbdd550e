#include "continuation/continuation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <sstream>

#include "core/clock.hpp"
#include "core/errors.hpp"
#include "shooting/shooting_function.hpp"
#include "solvers/newton.hpp"

namespace statlin {

namespace {

std::string number(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// tau as a function of theta and back.
struct StepVariable {
  bool geometric = false;
  double tau(double theta) const { return geometric ? std::log(theta) : theta; }
  double theta(double tau) const { return geometric ? std::exp(tau) : tau; }
};

double sign_of_determinant(const Eigen::MatrixXd& A) {
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(A);
  double s = lu.permutationP().determinant();
  const auto d = lu.matrixLU().diagonal();
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    if (d(i) == 0.0 || !std::isfinite(d(i))) return 0.0;
    s *= d(i) > 0 ? 1.0 : -1.0;
  }
  return s;
}

// The max-norm distance of y from the prediction, relative to the magnitudes
// of the last accepted point, floored at 1e-3 of its largest component: the
// unknowns near 0 (a small costate, a feedback gain) are judged on the scale
// of the others, not on their own.
double relative_distance(const Eigen::VectorXd& y, const Eigen::VectorXd& prediction,
                         const Eigen::VectorXd& reference) {
  if (y.size() != prediction.size() || y.size() != reference.size()) return 0.0;
  const double floor = std::max(1e-300, 1e-3 * reference.cwiseAbs().maxCoeff());
  return ((y - prediction).cwiseAbs().array() / reference.cwiseAbs().array().max(floor)).maxCoeff();
}

constexpr int kCorrectorIterations = 20;

IndirectOptions corrector_options(const IndirectOptions& options) {
  // Inside a path a correction that does not converge quickly is a step too
  // long: shorten it rather than search with the minimiser.
  // Problem 7's corrector converges in 1-3 iterations where the step is
  // right (Problem 5's eps_b path in up to 16); a step it could not correct
  // ran 50 iterations of about 10 s each.
  IndirectOptions o = options;
  o.newton.nlopt_fallback = false;
  o.newton.restarts = std::min(o.newton.restarts, 1);
  o.newton.max_iterations = std::min(o.newton.max_iterations, kCorrectorIterations);
  return o;
}

// A shooting function at theta with the point's control warm starts and magnitudes.
std::unique_ptr<ShootingFunction> shooting_at(std::shared_ptr<const Ocp> ocp,
                                              const PathPoint& point,
                                              const IndirectOptions& options) {
  auto sf = std::make_unique<ShootingFunction>(std::move(ocp), options.shooting);
  if (point.solution.u.size() > 0) sf->set_control_guess(point.solution.s, point.solution.u);
  sf->set_typical_magnitudes(point.unknowns);
  return sf;
}

// S_Y at the point and (S(theta_hi) - S(theta_lo)) / (theta_hi - theta_lo) at its unknowns.
struct ShootingDerivatives {
  Eigen::MatrixXd S_y;
  Eigen::VectorXd S_theta;
};
ShootingDerivatives shooting_derivatives(const OcpAt& ocp_at, const PathPoint& point,
                                         const IndirectOptions& options, double theta_lo,
                                         double theta_hi) {
  ShootingDerivatives d;
  Eigen::VectorXd S, S_lo, S_hi;
  shooting_at(point.ocp, point, options)->evaluate(point.unknowns, S, d.S_y);
  shooting_at(ocp_at(theta_lo), point, options)->evaluate(point.unknowns, S_lo);
  shooting_at(ocp_at(theta_hi), point, options)->evaluate(point.unknowns, S_hi);
  d.S_theta = (S_hi - S_lo) / (theta_hi - theta_lo);
  return d;
}

PathPoint indirect_point(std::shared_ptr<const Ocp> ocp, double theta, IndirectSolution is) {
  PathPoint p;
  p.value = theta;
  p.unknowns = is.unknowns;
  p.solution = as_direct_solution(is);
  p.indirect = std::move(is);
  p.ocp = std::move(ocp);
  return p;
}

PathPoint direct_point(std::shared_ptr<const Ocp> ocp, double theta, DirectSolution sol) {
  PathPoint p;
  p.value = theta;
  p.unknowns = sol.nlp.x;
  p.solution = std::move(sol);
  p.ocp = std::move(ocp);
  return p;
}

// The outcome of one correction.
struct Correction {
  bool converged = false;
  int iterations = 0;
  double residual = 0.0;
  std::string message;
  std::optional<PathPoint> point;
};

Correction correct_indirect(const OcpAt& ocp_at, double theta, const Eigen::VectorXd& prediction,
                            const PathPoint& last, const IndirectOptions& options) {
  Correction c;
  auto ocp = ocp_at(theta);
  IndirectGuess g;
  g.unknowns = prediction;
  g.s = last.solution.s;
  g.u = last.solution.u;
  IndirectSolution is = solve_indirect(ocp, g, corrector_options(options));
  c.converged = is.summary.converged && !is.extremal.s.empty();
  c.iterations = is.summary.iterations;
  c.residual = is.summary.residual;
  if (!c.converged)
    c.message = is.summary.termination +
                (is.summary.last_failure.empty() ? "" : " (" + is.summary.last_failure + ")");
  c.point = indirect_point(std::move(ocp), theta, std::move(is));
  return c;
}

Correction correct_direct(const OcpAt& ocp_at, double theta, const Eigen::VectorXd& prediction,
                          const PathPoint& last, const DirectOptions& options) {
  Correction c;
  auto ocp = ocp_at(theta);
  DirectOptions o = options;
  o.warm_start = last.solution.nlp;
  if (prediction.size() == last.solution.nlp.x.size()) o.warm_start->x = prediction;
  const InitialGuess g = initial_guess_from(last.solution);
  DirectSolution sol = solve_collocation(ocp, o, &g);
  c.converged = sol.summary.converged;
  c.iterations = sol.summary.iterations;
  c.residual = sol.summary.constraint_violation;
  if (!c.converged) c.message = "IPOPT: " + sol.summary.termination;
  c.point = direct_point(std::move(ocp), theta, std::move(sol));
  return c;
}

// The pseudo-arclength system on w = (Y, tau): S(Y; theta(tau)) = 0 and
// t . D (w - w_predicted) = 0, D the scaling of the tangent's coordinates.
class ArclengthSystem final : public NonlinearSystem {
 public:
  ArclengthSystem(const OcpAt& ocp_at, const PathPoint& from, const IndirectOptions& options,
                  StepVariable variable, Eigen::VectorXd scale, Eigen::VectorXd tangent,
                  Eigen::VectorXd predicted, double difference)
      : ocp_at_(ocp_at),
        from_(from),
        options_(options),
        variable_(variable),
        scale_(std::move(scale)),
        tangent_(std::move(tangent)),
        predicted_(std::move(predicted)),
        difference_(difference) {}

  int size() const override { return static_cast<int>(predicted_.size()); }

  void residual(const Eigen::VectorXd& w, Eigen::VectorXd& F) override {
    const int n = size() - 1;
    Eigen::VectorXd S;
    shooting(w(n)).evaluate(w.head(n), S);
    F.resize(n + 1);
    F.head(n) = S;
    F(n) = tangent_.dot(((w - predicted_).array() / scale_.array()).matrix());
  }

  void residual_and_jacobian(const Eigen::VectorXd& w, Eigen::VectorXd& F,
                             Eigen::MatrixXd& J) override {
    const int n = size() - 1;
    const double tau = w(n);
    Eigen::VectorXd S, S_lo, S_hi;
    Eigen::MatrixXd S_y;
    shooting(tau).evaluate(w.head(n), S, S_y);
    const double h = difference_ * std::max(1.0, std::abs(tau));
    shooting(tau - h).evaluate(w.head(n), S_lo);
    shooting(tau + h).evaluate(w.head(n), S_hi);
    F.resize(n + 1);
    F.head(n) = S;
    F(n) = tangent_.dot(((w - predicted_).array() / scale_.array()).matrix());
    J.resize(n + 1, n + 1);
    J.topLeftCorner(n, n) = S_y;
    J.col(n).head(n) = (S_hi - S_lo) / (2 * h);
    J.row(n) = (tangent_.array() / scale_.array()).matrix().transpose();
  }

  std::string equation_name(int i) const override {
    return i == size() - 1 ? "arclength" : "shooting equation " + std::to_string(i);
  }

 private:
  ShootingFunction& shooting(double tau) {
    auto it = cache_.find(tau);
    if (it != cache_.end()) return *it->second;
    if (cache_.size() > 8) cache_.clear();
    auto sf = shooting_at(ocp_at_(variable_.theta(tau)), from_, options_);
    return *cache_.emplace(tau, std::move(sf)).first->second;
  }

  const OcpAt& ocp_at_;
  const PathPoint& from_;
  IndirectOptions options_;  // by value: callers pass corrector_options(...), a temporary
  StepVariable variable_;
  Eigen::VectorXd scale_, tangent_, predicted_;
  double difference_;
  std::map<double, std::unique_ptr<ShootingFunction>> cache_;
};

// The unit tangent of the path at a point in scaled coordinates (Y / scale_y,
// tau / scale_tau), oriented along `orientation` (the previous tangent), and
// the sign of the augmented Jacobian's determinant.
struct PathTangent {
  Eigen::VectorXd t;
  double det_sign = 0.0;
};
PathTangent path_tangent(const ShootingDerivatives& d, const Eigen::VectorXd& scale,
                         const Eigen::VectorXd& orientation) {
  const auto n = d.S_y.rows();
  Eigen::MatrixXd A(n + 1, n + 1);
  A.topLeftCorner(n, n) = d.S_y * scale.head(n).asDiagonal();
  A.col(n).head(n) = d.S_theta * scale(n);
  A.row(n) = orientation.transpose();
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n + 1);
  rhs(n) = 1.0;
  PathTangent pt;
  pt.t = A.colPivHouseholderQr().solve(rhs);
  pt.t.normalize();
  A.row(n) = pt.t.transpose();
  pt.det_sign = sign_of_determinant(A);
  return pt;
}

}  // namespace

PathPoint indirect_start(const OcpAt& ocp_at, double theta, const IndirectGuess& guess,
                         const IndirectOptions& options) {
  auto ocp = ocp_at(theta);
  IndirectSolution is = solve_indirect(ocp, guess, options);
  if (!is.summary.converged || is.extremal.s.empty())
    throw SolverError("the indirect solve at the start of the path (" + number(theta) +
                      ") did not converge: " + is.summary.termination);
  return indirect_point(std::move(ocp), theta, std::move(is));
}

PathPoint direct_start(const OcpAt& ocp_at, double theta, const InitialGuess* guess,
                       const DirectOptions& options) {
  auto ocp = ocp_at(theta);
  DirectSolution sol = solve_collocation(ocp, options, guess);
  if (!sol.summary.converged)
    throw SolverError("the direct solve at the start of the path (" + number(theta) +
                      ") did not converge: " + sol.summary.termination);
  return direct_point(std::move(ocp), theta, std::move(sol));
}

Eigen::VectorXd indirect_tangent(const OcpAt& ocp_at, const PathPoint& point,
                                 const IndirectOptions& options, double h, double* det_sign) {
  const ShootingDerivatives d =
      shooting_derivatives(ocp_at, point, options, point.value - h, point.value + h);
  if (det_sign != nullptr) *det_sign = sign_of_determinant(d.S_y);
  return -d.S_y.colPivHouseholderQr().solve(d.S_theta);
}

ContinuationResult continue_solution(const OcpAt& ocp_at, const PathPoint& start_point,
                                     const ContinuationOptions& o, const StepCallback& on_step,
                                     const PathPoint* previous_point, int first_step_index,
                                     double initial_step) {
  const auto t_start = Clock::now();
  const bool indirect = o.method == ContinuationMethod::indirect;
  if (o.geometric && !(o.from > 0 && o.to > 0))
    throw InputError("geometric steps need a positive --from and --to");
  if (o.arclength && !indirect) throw InputError("--arclength needs --method indirect");
  if (o.predictor == Predictor::tangent && !indirect)
    throw InputError("--predictor tangent needs --method indirect (it differentiates S)");
  const StepVariable var{o.geometric};
  const double tau_to = var.tau(o.to);
  const double span = std::abs(tau_to - var.tau(o.from));
  const double direction = tau_to >= var.tau(o.from) ? 1.0 : -1.0;
  const double max_step = o.max_step > 0 ? o.max_step : (o.arclength ? 1.0 : span);
  const double min_step = o.min_step > 0 ? o.min_step : 1e-6 * (o.arclength ? 1.0 : span);
  double h = initial_step > 0   ? initial_step
             : o.first_step > 0 ? o.first_step
                                : 0.1 * (o.arclength ? 1.0 : span);
  h = std::clamp(h, min_step, max_step);

  ContinuationResult result;
  PathPoint current = start_point;
  current.tau = var.tau(current.value);
  std::optional<PathPoint> previous;
  if (previous_point != nullptr) {
    previous = *previous_point;
    previous->tau = var.tau(previous->value);
  }
  int index = first_step_index;

  // Arclength coordinates: Y / scale_y, tau / span.
  Eigen::VectorXd scale;
  PathTangent tangent;
  auto arclength_scale = [&](const Eigen::VectorXd& y) {
    const auto n = y.size();
    Eigen::VectorXd s(n + 1);
    const double floor = std::max(1e-300, 1e-6 * y.cwiseAbs().maxCoeff());
    s.head(n) = y.cwiseAbs().cwiseMax(floor);
    s(n) = span > 0 ? span : 1.0;
    return s;
  };
  auto derivatives_at = [&](const PathPoint& p) {
    const double d = o.tangent_difference * std::max(1.0, std::abs(p.tau));
    ShootingDerivatives sd =
        shooting_derivatives(ocp_at, p, o.indirect, var.theta(p.tau - d), var.theta(p.tau + d));
    // In tau: dS/dtau = dS/dtheta dtheta/dtau.
    sd.S_theta *= (var.theta(p.tau + d) - var.theta(p.tau - d)) / (2 * d);
    return sd;
  };
  // Natural-parameter monitor of an accepted indirect point: the sign of
  // det S_Y and the tangent dY/dtau, from one evaluation of the derivatives
  // (the tangent predictor reuses it for every step tried from the point).
  auto natural_monitor = [&](PathPoint& p) {
    const ShootingDerivatives d = derivatives_at(p);
    p.det_sign = sign_of_determinant(d.S_y);
    p.dy_dtau = -d.S_y.colPivHouseholderQr().solve(d.S_theta);
  };
  auto refresh_tangent = [&](PathPoint& p, const Eigen::VectorXd& orientation) {
    tangent = path_tangent(derivatives_at(p), scale, orientation);
    p.det_sign = tangent.det_sign;
    p.dtau_ds = tangent.t(tangent.t.size() - 1);
    p.tangent = tangent.t;
    p.arclength_scale = scale;
  };
  if (o.arclength && current.tangent.size() == current.unknowns.size() + 1 &&
      current.arclength_scale.size() == current.tangent.size()) {
    scale = current.arclength_scale;
    tangent.t = current.tangent;
    tangent.det_sign = current.det_sign;
  } else if (o.arclength) {
    scale = arclength_scale(current.unknowns);
    Eigen::VectorXd orient = Eigen::VectorXd::Zero(current.unknowns.size() + 1);
    orient(orient.size() - 1) = direction;
    refresh_tangent(current, orient);
  } else if (indirect && current.dy_dtau.size() == current.unknowns.size()) {
    // restored with the point
  } else if (indirect) {
    try {
      natural_monitor(current);
    } catch (const SolverError&) {
      current.det_sign = 0.0;
      current.dy_dtau.resize(0);
    }
  }

  {
    PathStep s;
    s.step = index;
    s.value = current.value;
    s.accepted = s.converged = true;
    s.iterations = current.solution.summary.iterations;
    s.residual = current.solution.summary.constraint_violation;
    s.step_size = 0.0;
    s.next_step_size = h;
    s.wall_s = current.solution.summary.wall_s;
    s.message = "start";
    s.point = &current;
    if (on_step) on_step(s);
    s.point = nullptr;
    result.steps.push_back(s);
  }

  auto reached = [&](double tau) { return direction * (tau_to - tau) <= 1e-12 * (1 + span); };
  while (!reached(current.tau)) {
    if (stop_requested(o.stop)) throw Interrupted("the continuation was interrupted");
    if (index - first_step_index >= o.max_steps) {
      result.reason = "the step limit (" + std::to_string(o.max_steps) + ") was reached at " +
                      number(current.value);
      break;
    }
    if (seconds_since(t_start) > o.max_wall_s) {
      result.reason = "the wall-time limit was reached at " + number(current.value);
      break;
    }
    // The correctors get what is left of the path's budget, so that one long
    // step does not overrun it.
    const double left_s = o.max_wall_s - seconds_since(t_start);
    IndirectOptions indirect_options = o.indirect;
    indirect_options.newton.max_wall_s = std::min(indirect_options.newton.max_wall_s, left_s);
    DirectOptions direct_options = o.direct;
    direct_options.ipopt.max_wall_s = std::min(direct_options.ipopt.max_wall_s, left_s);
    ++index;
    const auto t_step = Clock::now();
    PathStep s;
    s.step = index;
    s.step_size = h;
    Correction c;
    Eigen::VectorXd prediction;
    double tau_new = 0.0;
    try {
      bool natural = !o.arclength;
      if (o.arclength) {
        // Predict along the tangent; land exactly on `to` when that passes it.
        const auto n = current.unknowns.size();
        Eigen::VectorXd w(n + 1);
        w << current.unknowns, current.tau;
        Eigen::VectorXd wp = w + h * (tangent.t.array() * scale.array()).matrix();
        if (!reached(wp(n))) {
          ArclengthSystem system(ocp_at, current, corrector_options(indirect_options), var, scale,
                                 tangent.t, wp, o.tangent_difference);
          NewtonOptions newton = corrector_options(indirect_options).newton;
          newton.unknown_scale = scale;
          const NewtonResult r = solve_nonlinear_system(system, wp, newton);
          prediction = wp.head(n);
          tau_new = r.x(n);
          s.value = var.theta(tau_new);
          if (!r.summary.converged) {
            c.iterations = r.summary.iterations;
            c.residual = r.summary.residual;
            c.message = "arclength corrector: " + r.summary.termination;
          } else {
            // The solution at the corrected parameter, with its extremal and cost.
            c = correct_indirect(ocp_at, s.value, r.x.head(n), current, indirect_options);
            c.iterations += r.summary.iterations;
          }
        } else {
          natural = true;
        }
      }
      if (natural) {
        tau_new = current.tau + direction * h;
        if (reached(tau_new)) tau_new = tau_to;
        s.value = tau_new == tau_to ? o.to : var.theta(tau_new);
        const double dtau = tau_new - current.tau;
        if (o.arclength) {
          const auto n = current.unknowns.size();
          const double dt = tangent.t(n) * scale(n);
          prediction = current.unknowns;
          if (std::abs(dt) > 0)
            prediction +=
                (dtau / dt) * (tangent.t.head(n).array() * scale.head(n).array()).matrix();
        } else if (o.predictor == Predictor::tangent && current.dy_dtau.size() > 0) {
          prediction = current.unknowns + dtau * current.dy_dtau;
        } else if (o.predictor == Predictor::secant && previous) {
          prediction = current.unknowns + (dtau / (current.tau - previous->tau)) *
                                              (current.unknowns - previous->unknowns);
        } else {
          prediction = current.unknowns;
        }
        c = indirect ? correct_indirect(ocp_at, s.value, prediction, current, indirect_options)
                     : correct_direct(ocp_at, s.value, prediction, current, direct_options);
      }
    } catch (const SolverError& e) {
      c.converged = false;
      c.message = e.what();
    }
    if (!c.converged && seconds_since(t_start) > o.max_wall_s) {
      // Cut short by the budget: not a failed step (no row, no shorter step),
      // so that a resumed path attempts it again as the path would have.
      --index;
      result.reason = "the wall-time limit was reached at " + number(current.value);
      break;
    }
    s.converged = c.converged;
    s.iterations = c.iterations;
    s.residual = c.residual;
    if (c.point)
      s.predictor_error = relative_distance(c.point->unknowns, prediction, current.unknowns);
    s.accepted = c.converged && s.predictor_error <= o.max_predictor_error;
    if (c.converged && !s.accepted)
      c.message = "the correction is " + number(s.predictor_error) +
                  " (relative) from its prediction (limit " + number(o.max_predictor_error) +
                  "): the step is too long for the predictor";
    s.message = c.message;
    if (s.accepted) {
      PathPoint next = std::move(*c.point);
      next.tau = var.tau(next.value);
      if (s.value == o.to) next.tau = tau_to;
      std::string event;
      try {
        if (o.arclength) {
          const Eigen::VectorXd before = tangent.t;
          const double det_before = current.det_sign, dtau_before = current.dtau_ds;
          refresh_tangent(next, before);
          if (dtau_before * next.dtau_ds < 0)
            event = "turning point (fold) between " + number(current.value) + " and " +
                    number(next.value);
          else if (det_before * next.det_sign < 0)
            event = "bifurcation: det of the augmented Jacobian changes sign between " +
                    number(current.value) + " and " + number(next.value);
        } else if (indirect) {
          natural_monitor(next);
          if (current.det_sign * next.det_sign < 0)
            event = "det S_Y changes sign between " + number(current.value) + " and " +
                    number(next.value) + ": a fold or bifurcation was crossed (try --arclength)";
        }
      } catch (const SolverError& e) {
        event = std::string("the tangent could not be computed: ") + e.what();
      }
      if (!event.empty()) {
        result.events.push_back(event);
        s.message = event;
      }
      // The next step before the callback, which records it for a resume.
      const int fast = o.fast_iterations > 0 ? o.fast_iterations : (indirect ? 4 : 15);
      if (c.iterations <= fast) h = std::min(max_step, h * o.growth);
      if (s.predictor_error > 0.5 * o.max_predictor_error) h = std::max(min_step, h * o.shrink);
      s.next_step_size = h;
      s.wall_s = seconds_since(t_step);
      s.point = &next;
      if (on_step) on_step(s);
      s.point = nullptr;
      ++result.accepted;
      previous = std::move(current);
      current = std::move(next);
    } else {
      const bool at_minimum = h <= min_step * (1 + 1e-12);
      if (!at_minimum) h = std::max(min_step, h * o.shrink);
      s.next_step_size = at_minimum ? 0.0 : h;
      s.wall_s = seconds_since(t_step);
      if (on_step) on_step(s);
      ++result.rejected;
      if (at_minimum) {
        result.steps.push_back(s);
        result.reason = "no correction at the minimum step " + number(min_step) + " from " +
                        number(current.value) + ": " + c.message;
        result.wall_s = seconds_since(t_start);
        return result;
      }
    }
    result.steps.push_back(s);
  }
  result.completed = reached(current.tau);
  if (result.completed) result.reason = "reached " + number(o.to);
  result.wall_s = seconds_since(t_start);
  return result;
}

}  // namespace statlin
