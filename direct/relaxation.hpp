#pragma once
// Starting points for the relaxed problem (ocp/relaxed_ocp.hpp) from an
// original solution.
#include "direct/collocation.hpp"
#include "ocp/relaxed_ocp.hpp"

namespace statlin {

// The relaxed guess on `nodes` uniform nodes (controls held on the intervals)
// from an original guess, typically on a finer grid: on each interval the
// original's controls are split into two groups (seeded by the two farthest
// apart, in units of each control's spread over the whole guess); u_a and u_b
// are the groups' time-weighted means and alpha the fraction of the interval
// on u_a. An interval whose controls stay within `split` spreads of each other
// gets (u, u, 1/2). A chattering original thus gives the relaxed control it
// approximates, which a start from (u, u, 1/2) everywhere, a stationary point
// of the relaxed problem, never reaches.
InitialGuess relaxed_guess(const RelaxedOcp& relaxed, const InitialGuess& original, int nodes,
                           double split = 0.5);

}  // namespace statlin
