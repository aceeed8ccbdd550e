#pragma once
// Pontryagin's maximum condition checked a posteriori on an extremal: at each
// sample, H~ at the computed control against H~ at sampled admissible
// controls. A maximiser gives gap = max_samples H~(v) - H~(u*) <= 0.
#include <string>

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

}  // namespace statlin
