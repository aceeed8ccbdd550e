#include "shooting/maximum_condition.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <random>

namespace statlin {

namespace {
// Admissible controls near u* (see check_maximum_condition), from one seeded stream.
class ControlSampler {
 public:
  ControlSampler(const Hamiltonian& h, unsigned seed) : h_(h), rng_(seed) {}
  void draw(const Eigen::VectorXd& ustar, Eigen::VectorXd& v) {
    const ProblemData& data = h_.ocp().data();
    const auto& mx = h_.maximisation();
    const int nu = h_.nu();
    v.resize(nu);
    if (mx.kind == ControlMaximisation::Kind::norm_bounded) {
      const double n = mx.norm_min + (mx.norm_max - mx.norm_min) * unit_(rng_);
      double lo = -M_PI, hi = M_PI;
      if (data.u_lower.size() == 2 && data.u_lower(1) >= 0.0) lo = 0.0;  // u_z >= 0
      if (data.u_upper.size() == 2 && data.u_upper(1) <= 0.0) hi = 0.0;  // u_z <= 0
      const double a = lo + (hi - lo) * unit_(rng_);
      v << n * std::cos(a), n * std::sin(a);
      if (data.u_lower.size() == 2 && data.u_lower(0) >= 0.0) v(0) = std::abs(v(0));
      return;
    }
    for (int i = 0; i < nu; ++i) {
      const double l = data.u_lower(i), u = data.u_upper(i);
      v(i) = std::isfinite(l) && std::isfinite(u)
                 ? l + (u - l) * unit_(rng_)
                 : std::clamp(ustar(i) + 0.5 * std::max(std::abs(ustar(i)), 1e-3) * normal_(rng_),
                              l, u);
    }
  }

 private:
  const Hamiltonian& h_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};
  std::normal_distribution<double> normal_{0.0, 1.0};
};
}  // namespace

MaximumConditionCheck check_maximum_condition(const Hamiltonian& h, const Extremal& e,
                                              int samples_per_node, int max_nodes, unsigned seed) {
  MaximumConditionCheck r;
  const Ocp& ocp = h.ocp();
  const int M = static_cast<int>(e.s.size());
  if (M == 0) return r;
  const int stride = std::max(1, (M + max_nodes - 1) / max_nodes);
  ControlSampler sampler(h, seed);
  HamiltonianData d(ocp);
  Eigen::VectorXd v;
  for (int k = 0; k < M; k += stride) {
    const double* z = e.z.col(k).data();
    const double* lambda = e.costate.col(k).data();
    const Eigen::VectorXd ustar = e.u.col(k);
    const double best = h.value(z, lambda, ustar.data(), d);
    ++r.nodes;
    for (int q = 0; q < samples_per_node; ++q) {
      sampler.draw(ustar, v);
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

PontryaginCheck check_pontryagin(const Hamiltonian& h, const Extremal& e, int samples_per_node,
                                 unsigned seed) {
  PontryaginCheck r;
  r.samples_per_node = samples_per_node;
  const Ocp& ocp = h.ocp();
  const int M = static_cast<int>(e.s.size()), nu = h.nu(), nc = ocp.nc();
  const bool smooth = h.maximisation().kind == ControlMaximisation::Kind::smooth;
  ControlSampler sampler(h, seed);
  HamiltonianData d(ocp);
  Eigen::VectorXd v, c(std::max(nc, 1));
  std::vector<int> free;
  for (int k = 0; k < M; ++k) {
    PontryaginNode n;
    n.t = e.s[k] * e.tf;
    const double* z = e.z.col(k).data();
    const double* lambda = e.costate.col(k).data();
    const Eigen::VectorXd u = e.u.col(k);
    n.H = h.value_without_barrier(z, lambda, u.data(), d);
    n.H_scale =
        (Eigen::Map<const Eigen::VectorXd>(lambda, h.nz()).cwiseProduct(d.Fvalue)).cwiseAbs().sum();
    // With path constraints the stationarity is that of H + rho . c, whose
    // multipliers rho the file does not carry: only the sampled gap then.
    if (smooth && nc == 0) {
      h.hessian(z, lambda, u.data(), d);
      h.active_set(u, d);
      free.clear();
      for (int i = 0; i < nu; ++i)
        if (!d.active[i]) free.push_back(i);
      double g2 = 0.0;
      Eigen::MatrixXd Huu(free.size(), free.size());
      for (std::size_t a = 0; a < free.size(); ++a) {
        g2 += d.Hu(free[a]) * d.Hu(free[a]);
        for (std::size_t b = 0; b < free.size(); ++b)
          Huu(a, b) = d.W(h.nz() + free[a], h.nz() + free[b]);
      }
      n.dH_du = std::sqrt(g2);
      r.worst_dH_du = std::isnan(r.worst_dH_du) ? n.dH_du : std::max(r.worst_dH_du, n.dH_du);
      if (!free.empty()) {
        const Eigen::VectorXd ev =
            Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Huu).eigenvalues();
        n.lc_max_eigenvalue = ev.maxCoeff();
        if (n.lc_max_eigenvalue > 1e-9 * ev.cwiseAbs().maxCoeff()) ++r.lc_violations;
      }
    }
    Eigen::VectorXd ustar = u;
    try {
      h.maximise(z, lambda, ustar.data(), d);
      n.ascent_gain = h.value_without_barrier(z, lambda, ustar.data(), d) - n.H;
      n.ascent_step = (ustar - u).cwiseAbs().maxCoeff();
      n.ascent_u = ustar;
      if (n.ascent_gain > r.worst_ascent_gain) {
        r.worst_ascent_gain = n.ascent_gain;
        r.worst_ascent_gain_t = n.t;
      }
    } catch (const ControlMaximisationError& err) {
      n.ascent_error = err.what();
      ++r.ascent_failures;
    }
    for (int q = 0; q < samples_per_node; ++q) {
      sampler.draw(u, v);
      if (nc > 0) {
        ocp.path_constraints(z, v.data(), c.data());
        if ((c.head(nc).array() < 0.0).any()) continue;
      }
      const double hv = h.value_without_barrier(z, lambda, v.data(), d);
      if (std::isfinite(hv)) n.sampled_gap = std::max(n.sampled_gap, hv - n.H);
    }
    const double gained = std::isnan(n.ascent_gain) ? 0.0 : std::max(n.ascent_gain, 0.0);
    if (n.sampled_gap > gained + 1e-9 * n.H_scale) ++r.nodes_beaten_by_sample;
    if (n.sampled_gap > r.worst_sampled_gap) {
      r.worst_sampled_gap = n.sampled_gap;
      r.worst_sampled_gap_t = n.t;
    }
    r.H_scale = std::max(r.H_scale, n.H_scale);
    r.H_min = k == 0 ? n.H : std::min(r.H_min, n.H);
    r.H_max = k == 0 ? n.H : std::max(r.H_max, n.H);
    r.nodes.push_back(std::move(n));
  }
  r.H_spread = r.H_scale > 0.0 ? (r.H_max - r.H_min) / r.H_scale : 0.0;
  return r;
}

std::vector<int> replace_by_maximisers(const PontryaginCheck& check, double min_gain,
                                       Eigen::MatrixXd& u) {
  std::vector<int> replaced;
  for (std::size_t k = 0; k < check.nodes.size(); ++k) {
    const PontryaginNode& n = check.nodes[k];
    if (!(n.ascent_gain > min_gain) || n.ascent_u.size() != u.rows()) continue;
    u.col(static_cast<Eigen::Index>(k)) = n.ascent_u;
    replaced.push_back(static_cast<int>(k));
  }
  return replaced;
}

}  // namespace statlin
