#pragma once
// What a problem's model is: the one place that lists every member statlin
// reads, required or optional, and the default of each optional hook.
//
// A model is a value type, built from its config, whose functions to
// differentiate are templates written once for any scalar T (double, or a
// nested ad::Jet for the derivatives of the SL system, its Hamiltonian and the
// shooting Jacobian):
//
// Required
//   static constexpr int nx, nu;         state and control dimensions (>= 1)
//   static constexpr bool stochastic;    false: a plain OCP on x, no moments
//   static constexpr int nw_max;         stochastic models: the columns of G (>= 1)
//   const ProblemData& data() const;     dimensions' names, m0, P0, Q, Qf, target,
//                                        bounds, tf (model/problem_data.hpp)
//   template <class T> void f(const T* x, const T* u, T* dx) const;
//                                        the drift of the SDE, x' = f(x, u)
//   template <class T> void G(const T* x, const T* u, T* g) const;
//                                        stochastic models: the dispersion, dx = f dt + G dW,
//                                        g ROW-MAJOR nx x nw_max: g[i * nw_max + w] = G_iw
//   explicit Model(const Config&);       for the registry (problems/registry.hpp)
//
// Optional, with their defaults
//   static constexpr int nc = 0;         path constraints c(m, P, u) >= 0
//   template <class T> void path_constraints(const T* m, const T* P, const T* u, T* c) const;
//                                        required when nc > 0 (P is the full nx x nx covariance,
//                                        row-major; zero for a deterministic model)
//   template <class T> T running_cost(const T* x, const T* u) const;   L(m, u); default 0
//   template <class T> T regularization(const T* u) const;             R(u); default 0
//   template <class T> T terminal_cost(const T* x) const;              psi(m); default 0
//   template <class T> void G(...) const;  deterministic models: default zero
//   static constexpr int nw_max = 1;     deterministic models
//   template <class T> void f_about(const T* x, const T* xref, const T* u, T* dx) const;
//                                        the law linearised about xref = m, held constant
//                                        when A = D_x f is formed (a feedback on x - m);
//                                        default f(x, u, dx)
//   void sde_drift(const double* x, const double* u, double* dx) const;
//                                        the drift Monte Carlo integrates, for the exported
//                                        control (e.g. with an exact saturation); default f
//   static constexpr bool sde_lanes = true;
//                                        f and G (and sde_drift, then a template) instantiate
//                                        with T = lanes::Pack (core/lanes.hpp: element-wise, with
//                                        sqrt, log, sin, cos, min, max): Monte Carlo evaluates
//                                        them for lanes::kWidth samples at once; default false
//                                        (the double functions, one lane after the other)
//   double control_norm(const double* m, const double* u) const;
//                                        the control norm reported at the mean; default |u|_2
//   double applied_control_norm(const double* x, const double* u) const;
//                                        the norm the true SDE applies at x; default control_norm
//   void export_control(const double* m, const double* u, double* out) const;
//   void import_control(const double* m, const double* u, double* out) const;
//                                        the solver's control to the one files carry, and back
//                                        (both or neither); default the identity
//   static constexpr const char* exported_form_setting;
//                                        a `--set` assignment under which the solver's control
//                                        is the exported one (e.g. "feedback_form=absolute"),
//                                        for integrating a control read from a file; default none
//   AccessibilitySampling accessibility_sampling() const;
//                                        where `statlin accessibility` samples controls and
//                                        points; default default_sampling(data()) with the
//                                        path constraints at m0 as the admissibility filter
//
// The cost, as the library assembles it (moments/moment_system.hpp):
//   l(z, u) = L(m, u) + tr(Q P) + R(u),   Phi(z) = psi(m) + tr(Qf P(tf)),
// so a model never writes the covariance terms: they come from data().Q and
// data().Qf. L and R are separate because solution.json reports them
// separately (the cost split) and because R is what the indirect method's
// maximisation of H is strictly concave in.
//
// The noise: data().nw, when set, is the number of leading columns of G that
// Monte Carlo draws Brownian increments for (the others must be zero: checked
// at (m0, u_guess) when the OCP is built); unset, it is nw_max for a stochastic
// model and 0 for a deterministic one. The SL always uses every column.
//
// An optional hook that is declared with another signature is an error (a
// static_assert below), not a silent fall-back to the default.
#include <cmath>
#include <type_traits>
#include <utility>

#include "ad/jet.hpp"
#include "core/lanes.hpp"
#include "model/problem_data.hpp"

namespace statlin {

namespace hook_detail {

using D = double;
using J = ad::Jet<double, 1>;  // any Jet: a template member accepts it, a double-only one does not

template <class...>
struct always_false : std::false_type {};

// ---- members that are constants ----------------------------------------------------------
template <class M, class = void>
struct has_nx : std::false_type {};
template <class M>
struct has_nx<M, std::enable_if_t<std::is_convertible_v<decltype(M::nx), int>>> : std::true_type {};
template <class M, class = void>
struct has_nu : std::false_type {};
template <class M>
struct has_nu<M, std::enable_if_t<std::is_convertible_v<decltype(M::nu), int>>> : std::true_type {};
template <class M, class = void>
struct has_nc : std::false_type {};
template <class M>
struct has_nc<M, std::enable_if_t<std::is_convertible_v<decltype(M::nc), int>>> : std::true_type {};
template <class M, class = void>
struct has_nw_max : std::false_type {};
template <class M>
struct has_nw_max<M, std::enable_if_t<std::is_convertible_v<decltype(M::nw_max), int>>>
    : std::true_type {};
template <class M, class = void>
struct has_stochastic : std::false_type {};
template <class M>
struct has_stochastic<M,
                      std::enable_if_t<std::is_same_v<std::decay_t<decltype(M::stochastic)>, bool>>>
    : std::true_type {};
template <class M, class = void>
struct has_exported_form_setting : std::false_type {};
template <class M>
struct has_exported_form_setting<
    M, std::enable_if_t<std::is_convertible_v<decltype(M::exported_form_setting), const char*>>>
    : std::true_type {};

template <class M, class = void>
struct has_sde_lanes : std::false_type {};
template <class M>
struct has_sde_lanes<M,
                     std::enable_if_t<std::is_same_v<std::decay_t<decltype(M::sde_lanes)>, bool>>>
    : std::true_type {};

template <class M, class = void>
struct has_data : std::false_type {};
template <class M>
struct has_data<M, std::enable_if_t<std::is_convertible_v<decltype(std::declval<const M&>().data()),
                                                          const ProblemData&>>> : std::true_type {};

// ---- a member function: whether the name is declared at all, and whether it
// can be called as statlin calls it (with T = double and T = a Jet for templates).
#define STATLIN_DETECT_NAME(name)                                                    \
  template <class M, class = void>                                                   \
  struct names_plain_##name : std::false_type {};                                    \
  template <class M>                                                                 \
  struct names_plain_##name<M, std::void_t<decltype(&M::name)>> : std::true_type {}; \
  template <class M, class = void>                                                   \
  struct names_template_##name : std::false_type {};                                 \
  template <class M>                                                                 \
  struct names_template_##name<M, std::void_t<decltype(&M::template name<double>)>>  \
      : std::true_type {};                                                           \
  template <class M>                                                                 \
  inline constexpr bool names_##name =                                               \
      names_plain_##name<M>::value || names_template_##name<M>::value;

STATLIN_DETECT_NAME(f)
STATLIN_DETECT_NAME(G)
STATLIN_DETECT_NAME(f_about)
STATLIN_DETECT_NAME(running_cost)
STATLIN_DETECT_NAME(regularization)
STATLIN_DETECT_NAME(terminal_cost)
STATLIN_DETECT_NAME(path_constraints)
STATLIN_DETECT_NAME(sde_drift)
STATLIN_DETECT_NAME(control_norm)
STATLIN_DETECT_NAME(applied_control_norm)
STATLIN_DETECT_NAME(export_control)
STATLIN_DETECT_NAME(import_control)
STATLIN_DETECT_NAME(accessibility_sampling)
#undef STATLIN_DETECT_NAME

// f(x, u, dx), G(x, u, g): void (const T*, const T*, T*).
template <class M, class T, class = void>
struct calls_f : std::false_type {};
template <class M, class T>
struct calls_f<M, T,
               std::void_t<decltype(std::declval<const M&>().f(
                   std::declval<const T*>(), std::declval<const T*>(), std::declval<T*>()))>>
    : std::true_type {};
template <class M, class T, class = void>
struct calls_G : std::false_type {};
template <class M, class T>
struct calls_G<M, T,
               std::void_t<decltype(std::declval<const M&>().G(
                   std::declval<const T*>(), std::declval<const T*>(), std::declval<T*>()))>>
    : std::true_type {};
template <class M, class T, class = void>
struct calls_f_about : std::false_type {};
template <class M, class T>
struct calls_f_about<M, T,
                     std::void_t<decltype(std::declval<const M&>().f_about(
                         std::declval<const T*>(), std::declval<const T*>(),
                         std::declval<const T*>(), std::declval<T*>()))>> : std::true_type {};
template <class M, class T, class = void>
struct calls_running_cost : std::false_type {};
template <class M, class T>
struct calls_running_cost<
    M, T,
    std::enable_if_t<std::is_convertible_v<decltype(std::declval<const M&>().running_cost(
                                               std::declval<const T*>(), std::declval<const T*>())),
                                           T>>> : std::true_type {};
template <class M, class T, class = void>
struct calls_regularization : std::false_type {};
template <class M, class T>
struct calls_regularization<
    M, T,
    std::enable_if_t<std::is_convertible_v<
        decltype(std::declval<const M&>().regularization(std::declval<const T*>())), T>>>
    : std::true_type {};
template <class M, class T, class = void>
struct calls_terminal_cost : std::false_type {};
template <class M, class T>
struct calls_terminal_cost<
    M, T,
    std::enable_if_t<std::is_convertible_v<
        decltype(std::declval<const M&>().terminal_cost(std::declval<const T*>())), T>>>
    : std::true_type {};
template <class M, class T, class = void>
struct calls_path_constraints : std::false_type {};
template <class M, class T>
struct calls_path_constraints<M, T,
                              std::void_t<decltype(std::declval<const M&>().path_constraints(
                                  std::declval<const T*>(), std::declval<const T*>(),
                                  std::declval<const T*>(), std::declval<T*>()))>>
    : std::true_type {};
// The double-only hooks.
template <class M, class = void>
struct calls_sde_drift : std::false_type {};
template <class M>
struct calls_sde_drift<
    M, std::void_t<decltype(std::declval<const M&>().sde_drift(
           std::declval<const D*>(), std::declval<const D*>(), std::declval<D*>()))>>
    : std::true_type {};
template <class M, class = void>
struct calls_control_norm : std::false_type {};
template <class M>
struct calls_control_norm<
    M,
    std::enable_if_t<std::is_convertible_v<decltype(std::declval<const M&>().control_norm(
                                               std::declval<const D*>(), std::declval<const D*>())),
                                           double>>> : std::true_type {};
template <class M, class = void>
struct calls_applied_control_norm : std::false_type {};
template <class M>
struct calls_applied_control_norm<
    M,
    std::enable_if_t<std::is_convertible_v<decltype(std::declval<const M&>().applied_control_norm(
                                               std::declval<const D*>(), std::declval<const D*>())),
                                           double>>> : std::true_type {};
template <class M, class = void>
struct calls_export_control : std::false_type {};
template <class M>
struct calls_export_control<
    M, std::void_t<decltype(std::declval<const M&>().export_control(
           std::declval<const D*>(), std::declval<const D*>(), std::declval<D*>()))>>
    : std::true_type {};
template <class M, class = void>
struct calls_import_control : std::false_type {};
template <class M>
struct calls_import_control<
    M, std::void_t<decltype(std::declval<const M&>().import_control(
           std::declval<const D*>(), std::declval<const D*>(), std::declval<D*>()))>>
    : std::true_type {};

template <class M>
constexpr bool stochastic_model() {
  if constexpr (has_stochastic<M>::value)
    return M::stochastic;
  else
    return false;
}

}  // namespace hook_detail

// ---- the constants, with their defaults -----------------------------------------------------

template <class M>
constexpr int model_nc() {
  if constexpr (hook_detail::has_nc<M>::value)
    return M::nc;
  else
    return 0;
}
template <class M>
constexpr int model_nw_max() {
  if constexpr (hook_detail::has_nw_max<M>::value)
    return M::nw_max;
  else
    return 1;
}

// ---- the requirements, in plain words --------------------------------------------------------

// True when M is a complete model. Each missing or mis-declared member fails
// a static_assert naming it (the first error the compiler prints); callers use
// the value to stop instantiating anything else for a broken model.
template <class M>
constexpr bool check_model() {
  using namespace hook_detail;
  static_assert(has_nx<M>::value,
                "statlin: a problem model needs `static constexpr int nx` (the state dimension)");
  static_assert(has_nu<M>::value,
                "statlin: a problem model needs `static constexpr int nu` (the control dimension)");
  static_assert(has_stochastic<M>::value,
                "statlin: a problem model needs `static constexpr bool stochastic` (false: a plain "
                "OCP on x, no moments)");
  static_assert(has_data<M>::value,
                "statlin: a problem model needs `const ProblemData& data() const`");
  static_assert(calls_f<M, D>::value && calls_f<M, J>::value,
                "statlin: a problem model needs `template <class T> void f(const T* x, const T* u, "
                "T* dx) const` (a template: it is evaluated with double and with ad::Jet)");
  constexpr bool stochastic = stochastic_model<M>();
  static_assert(!stochastic || has_nw_max<M>::value,
                "statlin: a stochastic problem model needs `static constexpr int nw_max` (the "
                "columns of G)");
  static_assert((!stochastic && !names_G<M>) || (calls_G<M, D>::value && calls_G<M, J>::value),
                "statlin: a stochastic problem model needs `template <class T> void G(const T* x, "
                "const T* u, T* g) const` (g row-major nx x nw_max)");
  constexpr bool dims_ok = has_nx<M>::value && has_nu<M>::value;
  if constexpr (dims_ok) {
    static_assert(M::nx >= 1 && M::nu >= 1, "statlin: a problem model needs nx >= 1 and nu >= 1");
  }
  static_assert(model_nw_max<M>() >= 1, "statlin: a problem model needs nw_max >= 1");
  static_assert(model_nc<M>() >= 0, "statlin: a problem model needs nc >= 0");
  static_assert(
      (model_nc<M>() == 0 && !names_path_constraints<M>) ||
          (calls_path_constraints<M, D>::value && calls_path_constraints<M, J>::value),
      "statlin: a problem model with nc > 0 needs `template <class T> void path_constraints(const "
      "T* m, const T* P, const T* u, T* c) const`");
  static_assert(!names_running_cost<M> ||
                    (calls_running_cost<M, D>::value && calls_running_cost<M, J>::value),
                "statlin: a model's running cost is `template <class T> T running_cost(const T* x, "
                "const T* u) const` (L(m, u); tr(Q P) is added by the library)");
  static_assert(!names_regularization<M> ||
                    (calls_regularization<M, D>::value && calls_regularization<M, J>::value),
                "statlin: a model's regularization is `template <class T> T regularization(const "
                "T* u) const` (R(u))");
  static_assert(!names_terminal_cost<M> ||
                    (calls_terminal_cost<M, D>::value && calls_terminal_cost<M, J>::value),
                "statlin: a model's terminal cost is `template <class T> T terminal_cost(const T* "
                "x) const` (psi(m); tr(Qf P) is added by the library)");
  static_assert(!names_f_about<M> || (calls_f_about<M, D>::value && calls_f_about<M, J>::value),
                "statlin: a model's f_about is `template <class T> void f_about(const T* x, const "
                "T* xref, const T* u, T* dx) const`");
  static_assert(!names_sde_drift<M> || calls_sde_drift<M>::value,
                "statlin: a model's sde_drift is `void sde_drift(const double* x, const double* u, "
                "double* dx) const` (a template of it with sde_lanes)");
  static_assert(!names_control_norm<M> || calls_control_norm<M>::value,
                "statlin: a model's control_norm is `double control_norm(const double* m, const "
                "double* u) const`");
  static_assert(!names_applied_control_norm<M> || calls_applied_control_norm<M>::value,
                "statlin: a model's applied_control_norm is `double applied_control_norm(const "
                "double* x, const double* u) const`");
  static_assert(!names_export_control<M> || calls_export_control<M>::value,
                "statlin: a model's export_control is `void export_control(const double* m, const "
                "double* u, double* out) const`");
  static_assert(!names_import_control<M> || calls_import_control<M>::value,
                "statlin: a model's import_control is `void import_control(const double* m, const "
                "double* u, double* out) const`");
  static_assert(names_export_control<M> == names_import_control<M>,
                "statlin: a problem model declares export_control and import_control together");
  return has_nx<M>::value && has_nu<M>::value && has_stochastic<M>::value && has_data<M>::value &&
         calls_f<M, D>::value && calls_f<M, J>::value &&
         (!stochastic || (has_nw_max<M>::value && calls_G<M, D>::value));
}

// ---- the optional hooks, with their defaults ----------------------------------------------------
namespace hook {

template <class M, class T>
T running_cost(const M& model, const T* x, const T* u) {
  if constexpr (hook_detail::names_running_cost<M>)
    return model.running_cost(x, u);
  else
    return T(0.0);
}
template <class M, class T>
T regularization(const M& model, const T* u) {
  if constexpr (hook_detail::names_regularization<M>)
    return model.regularization(u);
  else
    return T(0.0);
}
template <class M, class T>
T terminal_cost(const M& model, const T* x) {
  if constexpr (hook_detail::names_terminal_cost<M>)
    return model.terminal_cost(x);
  else
    return T(0.0);
}
// g row-major nx x nw_max.
template <class M, class T>
void dispersion(const M& model, const T* x, const T* u, T* g) {
  if constexpr (hook_detail::names_G<M>)
    model.G(x, u, g);
  else
    for (int i = 0; i < M::nx * model_nw_max<M>(); ++i) g[i] = T(0.0);
}
template <class M>
void sde_drift(const M& model, const double* x, const double* u, double* dx) {
  if constexpr (hook_detail::names_sde_drift<M>)
    model.sde_drift(x, u, dx);
  else
    model.f(x, u, dx);
}
// Whether the model's Monte Carlo functions take lanes::Pack (the sde_lanes flag).
template <class M>
constexpr bool sde_lanes() {
  if constexpr (hook_detail::has_sde_lanes<M>::value)
    return M::sde_lanes;
  else
    return false;
}
// sde_drift for lanes::kWidth samples; only for models with sde_lanes().
template <class M>
void sde_drift(const M& model, const lanes::Pack* x, const lanes::Pack* u, lanes::Pack* dx) {
  if constexpr (hook_detail::names_sde_drift<M>)
    model.sde_drift(x, u, dx);
  else
    model.f(x, u, dx);
}
template <class M>
double control_norm(const M& model, const double* m, const double* u) {
  if constexpr (hook_detail::names_control_norm<M>) {
    return model.control_norm(m, u);
  } else {
    double s = 0.0;
    for (int i = 0; i < M::nu; ++i) s += u[i] * u[i];
    return std::sqrt(s);
  }
}
template <class M>
double applied_control_norm(const M& model, const double* x, const double* u) {
  if constexpr (hook_detail::names_applied_control_norm<M>)
    return model.applied_control_norm(x, u);
  else
    return control_norm(model, x, u);
}
template <class M>
void export_control(const M& model, const double* m, const double* u, double* out) {
  if constexpr (hook_detail::names_export_control<M>)
    model.export_control(m, u, out);
  else
    for (int i = 0; i < M::nu; ++i) out[i] = u[i];
}
template <class M>
void import_control(const M& model, const double* m, const double* u, double* out) {
  if constexpr (hook_detail::names_import_control<M>)
    model.import_control(m, u, out);
  else
    for (int i = 0; i < M::nu; ++i) out[i] = u[i];
}
template <class M>
constexpr const char* exported_form_setting() {
  if constexpr (hook_detail::has_exported_form_setting<M>::value)
    return M::exported_form_setting;
  else
    return "";
}
template <class M>
inline constexpr bool has_f_about = hook_detail::names_f_about<M>;
template <class M>
inline constexpr bool has_accessibility_sampling = hook_detail::names_accessibility_sampling<M>;

}  // namespace hook
}  // namespace statlin
