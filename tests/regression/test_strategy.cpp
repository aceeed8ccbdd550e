// The global strategy (studies/strategy.hpp) on a problem with several local
// minima: Problem 7 (eps = 0.02, held controls) on 40 nodes, whose cold
// collocation from the config's guess stops in a poor minimum.
#include <gtest/gtest.h>

#include "problems/registry.hpp"
#include "studies/solution_files.hpp"
#include "studies/solve_arguments.hpp"
#include "studies/strategy.hpp"

namespace statlin::testing {
namespace {

// Both are minima of the same 40-node NLP: the plain solve converges from
// the problem's guess, and started from the global strategy's answer the
// plain solve stays there (it is a minimum, not an artefact of the stages'
// other grids or of the relaxed problem). The global one is lower by more
// than 10% (measured: 83660.02 against 66899.40, 2026-12-22).
TEST(GlobalStrategy, FindsTheLowerOfTwoLocalMinimaOfProblemSeven) {
  const auto p = load_problem("powered_descent_saturated", {});
  SolveOptions o;
  o.direct.nodes = 40;
  o.direct.scheme = collocation_scheme(p.config, "");
  GlobalStrategyOptions g;
  g.coarse_nodes = 15;
  const Solution plain = solve_with_strategy(p, Strategy::plain, o);
  ASSERT_TRUE(plain.converged()) << plain.solution.summary.report();
  const Solution global = solve_with_strategy(p, Strategy::global, o, {}, g);
  ASSERT_TRUE(global.converged()) << global.solution.summary.report();
  ASSERT_TRUE(global.strategy.has_value());
  EXPECT_EQ(global.solution.s.size(), 40u);
  EXPECT_LT(global.solution.cost.total, 0.9 * plain.solution.cost.total)
      << "kept " << global.strategy->kept << " (" << global.strategy->ended << ")";

  SolveStart start;
  start.guess = start_as_read_back(*p.ocp, *p.ocp, global.solution);
  const Solution again = solve_with_strategy(p, Strategy::plain, o, start);
  ASSERT_TRUE(again.converged()) << again.solution.summary.report();
  EXPECT_NEAR(again.solution.cost.total, global.solution.cost.total,
              1e-6 * global.solution.cost.total);
  EXPECT_LE(again.solution.summary.iterations, 30);
}

// The user's one command for the indirect method on Problem 7 (eps = 0.02):
// no --init, no --arcs. It starts from the global strategy's 150-node
// solution (what `statlin solve` gives) with the config's 20 arcs, and
// converges to an extremal whose cost is within the discretisation error of
// that direct minimum (measured 75641.77 against 75652.36; 54 s, and 27 s for
// the direct solve beside it).
TEST(GlobalStrategy, TheIndirectMethodConvergesOnProblemSevenWithoutAStart) {
  auto p = load_problem("powered_descent_saturated", {});
  const Solution direct = solve_with_arguments(p, SolveArguments{});
  ASSERT_TRUE(direct.converged()) << direct.solution.summary.report();
  SolveArguments a;
  a.method = "indirect";
  const Solution s = solve_with_arguments(p, a);
  ASSERT_TRUE(s.converged()) << s.solution.summary.report();
  ASSERT_TRUE(s.indirect.has_value());
  EXPECT_LE(s.indirect->summary.scaled_residual, 1e-10);
  EXPECT_EQ(s.arcs, 20);
  EXPECT_NE(s.initialisation.find("global strategy, 150 nodes"), std::string::npos)
      << s.initialisation;
  // The extremal and the direct minimum it started from (the same
  // deterministic strategy) agree within the 150-node grid's discretisation
  // error of the cost.
  EXPECT_NEAR(s.solution.cost.total, direct.solution.cost.total, 1e-3 * direct.solution.cost.total);
}

}  // namespace
}  // namespace statlin::testing
