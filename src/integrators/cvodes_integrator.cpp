#include "integrators/cvodes_integrator.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.hpp"
#include "integrators/cvodes_setup.hpp"
#include "integrators/sundials_handles.hpp"

namespace statlin {

namespace {

// What the CVODES callbacks see. `p` holds the control-law values, then tf,
// then one inert slot per initial-value sensitivity: CVODES' difference
// quotients perturb p[plist[i]], and perturbing an inert slot yields exactly
// the Jacobian-times-sensitivity term that an initial-value sensitivity needs.
struct CallbackData {
  const Ocp* ocp = nullptr;
  const ControlLaw* law = nullptr;
  std::vector<double> p;
  int n_values = 0;
  int interval = 0;
  // Sensitivity i is: initial (index into z0), control value (index into p), or tf.
  enum class Kind { initial, control, tf };
  std::vector<Kind> kind;
  std::vector<int> index;
  // Scratch, allocated once per integration.
  std::vector<double> u, F, Fz, Fu;
  std::string cvodes_message;
  double nonfinite_at = std::nan("");
  int nonfinite_component = -1;  // the first component of z' that was not finite there

  double tf() const { return p[n_values]; }
};

int rhs(realtype s, N_Vector y, N_Vector ydot, void* user) {
  auto& d = *static_cast<CallbackData*>(user);
  d.law->evaluate(s, d.interval, d.p.data(), d.u.data());
  double* out = N_VGetArrayPointer(ydot);
  d.ocp->rhs(N_VGetArrayPointer(y), d.u.data(), out);
  const double tf = d.tf();
  const int n = d.ocp->nz();
  int nonfinite = -1;
  for (int i = 0; i < n; ++i) {
    out[i] *= tf;
    if (nonfinite < 0 && !std::isfinite(out[i])) nonfinite = i;
  }
  if (nonfinite >= 0) {
    d.nonfinite_at = s;
    d.nonfinite_component = nonfinite;
    return 1;  // recoverable: CVODES retries with a smaller step
  }
  return 0;
}

int jacobian(realtype s, N_Vector y, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector,
             N_Vector) {
  auto& d = *static_cast<CallbackData*>(user);
  d.law->evaluate(s, d.interval, d.p.data(), d.u.data());
  d.ocp->rhs_derivatives(N_VGetArrayPointer(y), d.u.data(), d.F.data(), d.Fz.data(), d.Fu.data());
  const int n = d.ocp->nz();
  double* Jd = SM_DATA_D(J);
  const double tf = d.tf();
  for (int i = 0; i < n * n; ++i) {
    Jd[i] = tf * d.Fz[i];
    if (!std::isfinite(Jd[i])) return 1;
  }
  return 0;
}

int sensitivity_rhs(int Ns, realtype s, N_Vector y, N_Vector, N_Vector* yS, N_Vector* ySdot,
                    void* user, N_Vector, N_Vector) {
  auto& d = *static_cast<CallbackData*>(user);
  const int n = d.ocp->nz();
  const int nu = d.ocp->nu();
  d.law->evaluate(s, d.interval, d.p.data(), d.u.data());
  d.ocp->rhs_derivatives(N_VGetArrayPointer(y), d.u.data(), d.F.data(), d.Fz.data(), d.Fu.data());
  const double tf = d.tf();
  double wk, wn;
  d.law->weights(s, d.interval, wk, wn);
  const Eigen::Map<const Eigen::MatrixXd> Fz(d.Fz.data(), n, n);
  const Eigen::Map<const Eigen::MatrixXd> Fu(d.Fu.data(), n, nu);
  for (int i = 0; i < Ns; ++i) {
    const Eigen::Map<const Eigen::VectorXd> si(N_VGetArrayPointer(yS[i]), n);
    Eigen::Map<Eigen::VectorXd> out(N_VGetArrayPointer(ySdot[i]), n);
    out.noalias() = tf * (Fz * si);
    if (d.kind[i] == CallbackData::Kind::control) {
      const int column = d.index[i] / nu;
      const int component = d.index[i] % nu;
      const double w = column == d.interval ? wk : (column == d.interval + 1 ? wn : 0.0);
      if (w != 0.0) out += (tf * w) * Fu.col(component);
    } else if (d.kind[i] == CallbackData::Kind::tf) {
      out += Eigen::Map<const Eigen::VectorXd>(d.F.data(), n);
    }
    if (!out.allFinite()) return 1;
  }
  return 0;
}

}  // namespace

struct CvodesIntegrator::Workspace {
  sundials::Context context;
};

CvodesIntegrator::CvodesIntegrator(std::shared_ptr<const Ocp> ocp, IntegratorOptions options)
    : ocp_(std::move(ocp)), options_(std::move(options)), work_(std::make_unique<Workspace>()) {}

CvodesIntegrator::~CvodesIntegrator() = default;

std::vector<double> Trajectory::t() const {
  std::vector<double> out(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) out[i] = s[i] * tf;
  return out;
}

Trajectory CvodesIntegrator::integrate(const Eigen::VectorXd& z0, double tf, const ControlLaw& law,
                                       const std::vector<double>& output_s,
                                       const SensitivityRequest& request) {
  const Ocp& ocp = *ocp_;
  const int n = ocp.nz();
  law.validate();
  if (law.nu() != ocp.nu())
    throw InputError("control law has " + std::to_string(law.nu()) + " components, the problem " +
                     std::to_string(ocp.nu()));
  if (z0.size() != n) throw InputError("initial state has the wrong size");
  if (!(tf > 0.0) || !std::isfinite(tf)) throw InputError("final time must be positive");
  if (output_s.empty()) throw InputError("no output times");
  for (std::size_t i = 0; i < output_s.size(); ++i) {
    if (output_s[i] < 0.0 || output_s[i] > 1.0 + 1e-12)
      throw InputError("output times must lie in [0, tf]");
    if (i > 0 && output_s[i] < output_s[i - 1])
      throw InputError("output times must be non-decreasing");
  }

  CallbackData data;
  data.ocp = &ocp;
  data.law = &law;
  data.n_values = law.num_parameters();
  data.p.assign(law.values.data(), law.values.data() + data.n_values);
  data.p.push_back(tf);
  const int Ns = request.count();
  std::vector<double> pbar;
  std::vector<int> plist;
  for (int j : request.initial) {
    if (j < 0 || j >= n) throw InputError("initial-value sensitivity index out of range");
    data.kind.push_back(CallbackData::Kind::initial);
    data.index.push_back(j);
    plist.push_back(static_cast<int>(data.p.size()));
    data.p.push_back(0.0);  // inert slot
    pbar.push_back(std::max(1.0, std::abs(z0(j))));
  }
  for (int j : request.control_values) {
    if (j < 0 || j >= data.n_values) throw InputError("control sensitivity index out of range");
    data.kind.push_back(CallbackData::Kind::control);
    data.index.push_back(j);
    plist.push_back(j);
    pbar.push_back(std::max(1e-2, std::abs(data.p[j])));
  }
  if (request.tf) {
    data.kind.push_back(CallbackData::Kind::tf);
    data.index.push_back(data.n_values);
    plist.push_back(data.n_values);
    pbar.push_back(tf);
  }
  data.u.resize(ocp.nu());
  data.F.resize(n);
  data.Fz.resize(static_cast<std::size_t>(n) * n);
  data.Fu.resize(static_cast<std::size_t>(n) * ocp.nu());

  if (options_.atol_vector.size() > 0 && options_.atol_vector.size() != n)
    throw InputError("atol_vector has the wrong size");
  Eigen::MatrixXd S0 = Eigen::MatrixXd::Zero(n, Ns);
  for (int i = 0; i < Ns; ++i)
    if (data.kind[i] == CallbackData::Kind::initial) S0(data.index[i], i) = 1.0;
  sundials::CvodesCallbacks callbacks;
  callbacks.rhs = rhs;
  callbacks.jacobian = jacobian;
  if (options_.sensitivity_rhs == SensitivityRhs::automatic_differentiation)
    callbacks.sensitivity_rhs = sensitivity_rhs;
  callbacks.user_data = &data;
  callbacks.message = &data.cvodes_message;
  sundials::CvodesSettings settings;
  settings.bdf = options_.bdf;
  settings.rtol = options_.rtol;
  settings.atol = options_.atol;
  settings.atol_vector = options_.atol_vector;
  settings.max_steps = options_.max_steps;
  settings.p = data.p.data();
  settings.pbar = pbar.data();
  settings.plist = plist.data();
  settings.sensitivity_error_control = options_.sensitivity_error_control;
  sundials::Cvodes cvodes(work_->context, callbacks, settings, 0.0, z0, S0);
  void* mem = cvodes.mem();
  N_Vector y = cvodes.y();

  Trajectory out;
  out.tf = tf;
  out.s = output_s;
  const int M = static_cast<int>(output_s.size());
  out.z.resize(n, M);
  out.u.resize(ocp.nu(), M);
  out.sensitivity.assign(Ns > 0 ? M : 0, Eigen::MatrixXd(n, Ns));

  double s_now = 0.0;
  auto record = [&](int i) {
    out.z.col(i) = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y), n);
    const int k = law.interval_of(output_s[i]);
    law.evaluate(output_s[i], k, data.p.data(), out.u.col(i).data());
    for (int j = 0; j < Ns; ++j)
      out.sensitivity[i].col(j) =
          Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(cvodes.yS(j)), n);
  };
  auto advance = [&](double target) {
    if (target <= s_now) return;
    // An output time within rounding of a knot just restarted at (a fine
    // control grid meets a uniform output grid): CVODES refuses a step that
    // short (CV_TOO_CLOSE), and the state cannot move over it anyway.
    if (target - s_now <= 64 * std::numeric_limits<double>::epsilon() * std::max(1.0, target)) {
      s_now = target;
      return;
    }
    realtype reached = s_now;
    const int flag = CVode(mem, target, y, &reached, CV_NORMAL);
    if (flag < 0) {
      std::ostringstream msg;
      msg << "CVODES failed at t = " << reached * tf << " s: " << sundials::cvodes_flag_name(flag);
      if (std::isfinite(data.nonfinite_at))
        msg << " (the right-hand side is not finite at t = " << data.nonfinite_at * tf
            << " s: the derivative of "
            << ocp.state_column_names().at(static_cast<std::size_t>(data.nonfinite_component))
            << ")";
      else if (!data.cvodes_message.empty())
        msg << " (CVODES, in normalised time s = t/tf: " << data.cvodes_message << ")";
      throw SolverError(msg.str());
    }
    // A non-finite right-hand side that CVODES recovered from is not the cause of a later failure.
    data.nonfinite_at = std::nan("");
    cvodes.get_sensitivities();
    s_now = target;
  };
  const double s_last = output_s.back();
  const int K = law.num_intervals();
  int next = 0;
  for (int k = 0; k < K && next < M; ++k) {
    data.interval = k;
    const double s_end = k == K - 1 ? std::max(1.0, s_last) : law.knots[k + 1];
    sundials::check_cvodes(CVodeSetStopTime(mem, s_end), "CVodeSetStopTime");
    while (next < M && (output_s[next] <= s_end || k == K - 1)) {
      advance(output_s[next]);
      record(next);
      ++next;
    }
    if (next >= M) break;
    advance(s_end);
    // The right-hand side jumps (piecewise-constant controls) or kinks at a
    // knot: restart the multistep history there instead of stepping across.
    cvodes.restart(s_end);
  }
  out.steps = cvodes.steps();
  return out;
}

std::vector<double> uniform_grid(int count) {
  std::vector<double> s(count);
  for (int i = 0; i < count; ++i) s[i] = count == 1 ? 1.0 : static_cast<double>(i) / (count - 1);
  return s;
}

}  // namespace statlin
