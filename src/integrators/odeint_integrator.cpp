#include "integrators/odeint_integrator.hpp"

#include <boost/numeric/odeint.hpp>

#include "core/errors.hpp"

namespace statlin {

Trajectory integrate_odeint(const Ocp& ocp, const Eigen::VectorXd& z0, double tf,
                            const ControlLaw& law, const std::vector<double>& output_s,
                            const OdeintOptions& options) {
  namespace odeint = boost::numeric::odeint;
  using State = std::vector<double>;
  law.validate();
  if (output_s.empty()) throw InputError("no output times");
  for (std::size_t i = 0; i < output_s.size(); ++i)
    if (output_s[i] < 0.0 || output_s[i] > 1.0 + 1e-12 || (i > 0 && output_s[i] < output_s[i - 1]))
      throw InputError("output times must be non-decreasing within [0, tf]");
  const int n = ocp.nz();
  const std::vector<double> params(law.values.data(), law.values.data() + law.values.size());
  std::vector<double> u(ocp.nu());
  int interval = 0;
  auto system = [&](const State& z, State& dz, double s) {
    law.evaluate(s, interval, params.data(), u.data());
    ocp.rhs(z.data(), u.data(), dz.data());
    for (auto& d : dz) d *= tf;
  };

  Trajectory out;
  out.tf = tf;
  out.s = output_s;
  const int M = static_cast<int>(output_s.size());
  out.z.resize(n, M);
  out.u.resize(ocp.nu(), M);
  State z(z0.data(), z0.data() + n);
  double s_now = 0.0;
  int next = 0;
  const int K = law.num_intervals();
  // One dense-output run per control interval, so that no step straddles a jump.
  for (int k = 0; k < K && next < M; ++k) {
    interval = k;
    const double s_end = k == K - 1 ? std::max(1.0, output_s.back()) : law.knots[k + 1];
    std::vector<double> times{s_now};
    std::vector<int> which{-1};
    while (next < M && (output_s[next] <= s_end || k == K - 1)) {
      if (output_s[next] <= s_now) {
        // An output at the start of the run (s = 0): the current state itself.
        // Odeint's dense output cannot interpolate before its first step (its
        // buffers are still empty: integrate_times crashed here).
        out.z.col(next) = Eigen::Map<const Eigen::VectorXd>(z.data(), n);
        law.evaluate(output_s[next], law.interval_of(output_s[next]), params.data(),
                     out.u.col(next).data());
        ++next;
        continue;
      }
      times.push_back(output_s[next]);
      which.push_back(next++);
    }
    if (next < M) {
      times.push_back(s_end);
      which.push_back(-1);
    }
    auto stepper =
        odeint::make_dense_output(options.atol, options.rtol, odeint::runge_kutta_dopri5<State>());
    std::size_t idx = 0;
    odeint::integrate_times(stepper, system, z, times.begin(), times.end(), 1e-3 * (s_end - s_now),
                            [&](const State& x, double) {
                              const int i = which[idx++];
                              if (i >= 0) {
                                out.z.col(i) = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
                                law.evaluate(output_s[i], law.interval_of(output_s[i]),
                                             params.data(), out.u.col(i).data());
                              }
                            });
    s_now = times.back();
    for (double v : z)
      if (!std::isfinite(v)) throw SolverError("odeint: the state is not finite");
  }
  return out;
}

}  // namespace statlin
