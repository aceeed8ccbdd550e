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

// A classical control that realises a relaxed solution (held controls) by
// chattering: each interval cut into `pieces` equal blocks, each block on u_a
// for the fraction alpha of its length and on u_b for the rest. A law on the
// original's controls (solver form), piecewise constant.
ControlLaw chattering_law(const RelaxedOcp& relaxed, const DirectSolution& solution, int pieces);

// The original problem integrated by CVODES under the chattering law: the
// independent check of a relaxed optimum, since this is a control the
// original problem admits. Its cost by Simpson's rule on every piece of
// constant control; target_miss is the largest |m_i(tf) - target_i|.
struct ChatteringCheck {
  int pieces = 0, switches = 0;
  // Intervals whose two controls differ (by more than 1e-6 relative) with
  // both weighted (0.01 < alpha < 0.99): where the relaxed law really mixes.
  int mixed_intervals = 0;
  CostSplit cost;
  Eigen::VectorXd final_mean;
  double target_miss = 0.0;
};
ChatteringCheck check_chattering(const RelaxedOcp& relaxed, const DirectSolution& solution,
                                 int pieces);

}  // namespace statlin
