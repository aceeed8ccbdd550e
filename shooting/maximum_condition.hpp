#pragma once
// Pontryagin's maximum condition checked a posteriori on an extremal: at each
// sample, H~ at the computed control against H~ at sampled admissible
// controls. A maximiser gives gap = max_samples H~(v) - H~(u*) <= 0.
#include <cmath>
#include <string>
#include <vector>

#include "shooting/hamiltonian.hpp"
#include "shooting/shooting_function.hpp"

namespace statlin {

struct MaximumConditionCheck {
  double worst_gap = -1e300;  // max over nodes and samples of H~(v) - H~(u*); <= 0 at a maximum
  double worst_relative_gap = -1e300;  // the same over max(1, |H~(u*)|)
  double worst_t = 0.0;                // physical time of the worst gap
  int nodes = 0, samples_per_node = 0;
};

// Admissible controls: for a norm-bounded thrust, norm uniform on [umin, umax]
// and direction uniform on the half-plane the sign constraints allow; for a
// smooth maximisation, uniform in the box where both bounds are finite and
// u*_i + N(0, (max(|u*_i|, 1e-3)/2)^2) where they are not. Seeded: the same
// extremal gives the same report.
MaximumConditionCheck check_maximum_condition(const Hamiltonian& h, const Extremal& e,
                                              int samples_per_node = 1000, int max_nodes = 60,
                                              unsigned seed = 1);

// Pontryagin's necessary conditions at every sample of a trajectory with a
// costate that was not computed by the indirect method — typically a direct
// solution with its multiplier estimates: is it near an extremal, and where
// not? H is the problem's Hamiltonian without the indirect method's barriers
// (lambda . F - l), so that controls on the bounds have finite values.
struct PontryaginNode {
  double t = 0.0;
  double H = 0.0;        // lambda . F - l at (z, lambda, u)
  double H_scale = 0.0;  // sum_i |lambda_i F_i|: the size of the terms H balances
  // Smooth maximisation only (NaN otherwise): |dH/du| over the controls that
  // are not held at a box bound by an outward gradient, and the largest
  // eigenvalue of H_uu on them (Legendre-Clebsch: <= 0).
  double dH_du = std::nan("");
  double lc_max_eigenvalue = std::nan("");
  // The problem's own maximisation started at u: the increase of H it finds
  // and how far it moves u (inf-norm); NaN with `ascent_error` when it fails.
  double ascent_gain = std::nan(""), ascent_step = std::nan("");
  std::string ascent_error;
  // Where it succeeds, the maximiser it reached (the solver's form of u).
  Eigen::VectorXd ascent_u;
  // max H(v) - H(u) over sampled admissible controls v (those that satisfy
  // the path constraints at z, for problems that have them).
  double sampled_gap = -1e300;
};

struct PontryaginCheck {
  std::vector<PontryaginNode> nodes;
  // Free final time and an autonomous problem: H = 0 on an extremal; in
  // general H is constant. Spread = (max H - min H) / max H_scale.
  double H_min = 0.0, H_max = 0.0, H_scale = 0.0, H_spread = 0.0;
  double worst_dH_du = std::nan("");  // max dH_du (NaN where it is not evaluated)
  int lc_violations = 0;              // nodes with lc_max_eigenvalue > 1e-9 |H_uu|
  int ascent_failures = 0;            // nodes where the maximisation from u fails
  double worst_sampled_gap = -1e300, worst_sampled_gap_t = 0.0;
  // Nodes where a sample beats what the ascent gained (a failed ascent gains
  // 0) by more than 1e-9 H_scale: there neither the node's control nor the
  // maximum the ascent reaches is the global maximiser.
  int nodes_beaten_by_sample = 0;
  double worst_ascent_gain = 0.0, worst_ascent_gain_t = 0.0;
  int samples_per_node = 0;
};

// The needle step (`statlin pmp --improve`, the global strategy): u (solver
// form, one column per node of `check`) with the control of each node where
// the maximisation gained more than min_gain replaced by the maximiser it
// reached. The replaced nodes' indices are returned.
std::vector<int> replace_by_maximisers(const PontryaginCheck& check, double min_gain,
                                       Eigen::MatrixXd& u);

// `e` carries the trajectory (z, costate and u in the solver's form on the
// normalised times s, and tf); e.arc and e.hamiltonian are not used.
PontryaginCheck check_pontryagin(const Hamiltonian& h, const Extremal& e,
                                 int samples_per_node = 1000, unsigned seed = 1);

}  // namespace statlin
