#include "shooting/maximum_condition.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace statlin {

MaximumConditionCheck check_maximum_condition(const Hamiltonian& h, const Extremal& e,
                                              int samples_per_node, int max_nodes, unsigned seed) {
  MaximumConditionCheck r;
  const Ocp& ocp = h.ocp();
  const ProblemData& data = ocp.data();
  const int M = static_cast<int>(e.s.size()), nu = h.nu();
  if (M == 0) return r;
  const int stride = std::max(1, (M + max_nodes - 1) / max_nodes);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  HamiltonianData d(ocp);
  Eigen::VectorXd v(nu);
  const auto& mx = h.maximisation();
  for (int k = 0; k < M; k += stride) {
    const double* z = e.z.col(k).data();
    const double* lambda = e.costate.col(k).data();
    const Eigen::VectorXd ustar = e.u.col(k);
    const double best = h.value(z, lambda, ustar.data(), d);
    ++r.nodes;
    for (int q = 0; q < samples_per_node; ++q) {
      if (mx.kind == ControlMaximisation::Kind::norm_bounded) {
        const double n = mx.norm_min + (mx.norm_max - mx.norm_min) * unit(rng);
        double lo = -M_PI, hi = M_PI;
        if (data.u_lower.size() == 2 && data.u_lower(1) >= 0.0) lo = 0.0;  // u_z >= 0
        if (data.u_upper.size() == 2 && data.u_upper(1) <= 0.0) hi = 0.0;  // u_z <= 0
        const double a = lo + (hi - lo) * unit(rng);
        v << n * std::cos(a), n * std::sin(a);
        if (data.u_lower.size() == 2 && data.u_lower(0) >= 0.0) v(0) = std::abs(v(0));
      } else {
        for (int i = 0; i < nu; ++i) {
          const double l = data.u_lower(i), u = data.u_upper(i);
          v(i) = std::isfinite(l) && std::isfinite(u)
                     ? l + (u - l) * unit(rng)
                     : std::clamp(ustar(i) + 0.5 * std::max(std::abs(ustar(i)), 1e-3) * normal(rng),
                                  l, u);
        }
      }
      const double hv = h.value(z, lambda, v.data(), d);
      if (!std::isfinite(hv)) continue;  // outside the barrier's domain: not admissible for H~
      const double gap = hv - best;
      const double rel = gap / std::max(1.0, std::abs(best));
      if (rel > r.worst_relative_gap) {
        r.worst_relative_gap = rel;
        r.worst_t = e.s[k] * e.tf;
      }
      r.worst_gap = std::max(r.worst_gap, gap);
    }
  }
  r.samples_per_node = samples_per_node;
  return r;
}

}  // namespace statlin
