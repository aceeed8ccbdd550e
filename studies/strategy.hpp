#pragma once
// Solve strategies: how a direct solve gets from the problem's guess to its
// answer. The feedback problems have many local minima (docs/studies/
// p7-local-minima.md), and a collocation cold on the paper's grid stops in a
// poor one; the `global` strategy is the sequence that reaches the good
// ones, run by the library so that `statlin solve` alone (and the Python
// module, and `make paper`) gets them:
//
//   plain   one collocation on the options' mesh (`--nodes`);
//   refine  error-controlled mesh refinement (direct/mesh_refinement.hpp);
//   global  a coarse collocation, the paper grid from it, then rounds of the
//           relaxation escape and of the needle step while the cost falls.
//
// The escape round (direct/relaxation.hpp): the relaxed problem (two controls
// and a weight) on the coarse grid from the best fine solution, the
// classical coarse problem from its dominant control, the fine grid from
// that. A relaxed start that splits a chattering solution into its two
// branches leaves the weak minimum the fine grid sits in.
//
// The needle round (shooting/maximum_condition.hpp): a direct minimum is
// stationary node by node, but where another maximum of H is higher a needle
// variation lowers the cost; the maximiser of H replaces the control there
// and the fine grid is solved from it (`statlin pmp --improve`, then `solve
// --init`).
#include <optional>
#include <string>

#include "problems/registry.hpp"
#include "studies/solve.hpp"

namespace statlin {

enum class Strategy { plain, refine, global };

// "plain" | "refine" | "global"; nullopt otherwise.
std::optional<Strategy> strategy_from_name(const std::string& name);
std::string strategy_name(Strategy strategy);
inline constexpr const char* kStrategyNames = "plain, refine, global";

struct GlobalStrategyOptions {
  int coarse_nodes = 40;  // the coarse grid (no coarse solve when it is not below the fine one)
  // Escape rounds, each from the best fine solution so far, until one does not
  // lower the cost or lowers it by less than escape_min_gain relative: which
  // minimum one round reaches depends on rounding-level differences.
  int escape_rounds = 3;
  double escape_min_gain = 1e-4;
  // The relaxed problem bounds the feedback gains (config key gain_max, where
  // the problem has one) by this: with free gains the relaxed minima use gains
  // the classical ones never reach (their gains stay below 6e-3).
  double relaxed_gain_max = 0.05;
  // Needle rounds while the cost falls by more than 1e-7 relative (a return to
  // the same minimum differs by rounding only).
  int needle_rounds = 2;
  double needle_min_gain = 1.0;  // gain of H (its units) at which a node's control is replaced
  int needle_samples = 1000;     // admissible controls sampled per node (the check's)
  unsigned needle_seed = 1;
};

// The problem's strategy: its config key `strategy` where it has one, else plain.
// InputError naming the key when the value is not a strategy.
Strategy configured_strategy(const Config& config);

// options.method must be direct (InputError otherwise, as for every strategy but
// plain); options.refinement is used by `refine` and must be set for it. The
// returned solution carries the stages in Solution::strategy (also for plain and
// refine: one stage). Its converged() is the kept stage's; a stage that does not
// converge ends the strategy with the best solution so far, or, when the fine grid's
// first solve fails, with that solve.
Solution solve_with_strategy(const ProblemInstance& problem, Strategy strategy,
                             const SolveOptions& options, const SolveStart& start = {},
                             const GlobalStrategyOptions& global = {});

}  // namespace statlin
