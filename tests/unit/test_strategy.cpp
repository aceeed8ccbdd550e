// The solve strategies (studies/strategy.hpp) and the start a stage reads
// from its predecessor. The global strategy on problems with several local
// minima is in tests/regression/test_strategy.cpp.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "core/errors.hpp"
#include "io/solution_file.hpp"
#include "ocp/relaxed_ocp.hpp"
#include "problems/registry.hpp"
#include "studies/solution_files.hpp"
#include "studies/solve_arguments.hpp"
#include "studies/strategy.hpp"

namespace statlin::testing {
namespace {

TEST(Strategy, NamesRoundTrip) {
  for (const Strategy s : {Strategy::plain, Strategy::refine, Strategy::global}) {
    const auto back = strategy_from_name(strategy_name(s));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, s);
  }
  EXPECT_FALSE(strategy_from_name("globl").has_value());
}

TEST(Strategy, TheConfigKeyIsTheDefaultOfADirectSolveFromTheGuessOnItsOwnGrid) {
  const auto p7 = load_problem("powered_descent_saturated", {});
  const auto di = load_problem("double_integrator", {});
  EXPECT_EQ(configured_strategy(p7.config), Strategy::global);
  EXPECT_EQ(configured_strategy(di.config), Strategy::plain);  // no key
  SolveArguments a;
  EXPECT_EQ(solve_strategy(a, p7.config, Method::direct), Strategy::global);
  EXPECT_EQ(solve_strategy(a, di.config, Method::direct), Strategy::plain);
  // The indirect method without --init starts from the configured strategy's solution.
  EXPECT_EQ(solve_strategy(a, p7.config, Method::indirect), Strategy::global);
  EXPECT_EQ(solve_strategy(a, p7.config, Method::multiple_shooting), Strategy::plain);
  SolveArguments nodes = a;
  nodes.nodes = 40;  // a fixed mesh
  EXPECT_EQ(solve_strategy(nodes, p7.config, Method::direct), Strategy::plain);
  SolveArguments init = a;
  init.init = "solution.json";  // a given start
  EXPECT_EQ(solve_strategy(init, p7.config, Method::direct), Strategy::plain);
  EXPECT_EQ(solve_strategy(init, p7.config, Method::indirect), Strategy::plain);
  SolveArguments relaxed = a;
  relaxed.relaxed = true;
  EXPECT_EQ(solve_strategy(relaxed, p7.config, Method::direct), Strategy::plain);
  SolveArguments mesh = a;
  mesh.mesh_tol = 1e-6;
  EXPECT_EQ(solve_strategy(mesh, p7.config, Method::direct), Strategy::refine);
  SolveArguments asked = nodes;
  asked.strategy = "global";  // --strategy wins over --nodes
  EXPECT_EQ(solve_strategy(asked, di.config, Method::direct), Strategy::global);
}

TEST(Strategy, TheShootingArcsComeFromTheFlagElseTheConfig) {
  const auto p7 = load_problem("powered_descent_saturated", {});
  const auto di = load_problem("double_integrator", {});
  SolveArguments a;
  EXPECT_EQ(shooting_arcs(a, p7.config), p7.config.integer("arcs"));
  EXPECT_EQ(shooting_arcs(a, di.config), 1);
  a.arcs = 3;
  EXPECT_EQ(shooting_arcs(a, p7.config), 3);
}

TEST(Strategy, BadArgumentsAreInputErrorsNamingTheFlagOrKey) {
  const auto p7 = load_problem("powered_descent_saturated", {});
  const auto expect_error = [](const auto& f, const std::string& part) {
    try {
      f();
      ADD_FAILURE() << "no InputError (" << part << ")";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  SolveArguments a;
  a.strategy = "best";
  expect_error([&] { solve_strategy(a, p7.config, Method::direct); }, "--strategy 'best'");
  a.strategy = "global";
  a.mesh_tol = 1e-6;
  expect_error([&] { solve_strategy(a, p7.config, Method::direct); }, "--mesh-tol");
  SolveArguments shooting;
  shooting.strategy = "global";
  expect_error([&] { solve_strategy(shooting, p7.config, Method::multiple_shooting); },
               "--method direct");
  shooting.init = "solution.json";
  expect_error([&] { solve_strategy(shooting, p7.config, Method::indirect); }, "--method direct");
  SolveArguments arcs;
  arcs.arcs = -1;
  expect_error([&] { shooting_arcs(arcs, p7.config); }, "--arcs");
  SolveArguments coarse;
  coarse.coarse_nodes = 2;
  expect_error([&] { solve_strategy(coarse, p7.config, Method::direct); }, "--coarse-nodes");
  const auto bad = load_problem("powered_descent_saturated", {"strategy=best"});
  expect_error([&] { configured_strategy(bad.config); }, "strategy: 'best'");
  SolveOptions indirect;
  indirect.method = Method::indirect;
  expect_error([&] { solve_with_strategy(p7, Strategy::global, indirect); }, "--method direct");
  SolveOptions rel;
  rel.relaxed = true;
  expect_error([&] { solve_with_strategy(p7, Strategy::global, rel); }, "--relaxed");
}

// A stage starts from start_as_read_back of its predecessor: the same bits
// as writing its solution.json and reading it with `solve --init`'s reader,
// for Problem 7's deviation form (export and import are not inverse to the
// bit) and for a relaxed solution (its dominant control).
TEST(Strategy, AStageStartsFromWhatSolveInitReadsFromTheFile) {
  const auto p = load_problem("powered_descent_saturated", {});
  DirectOptions o;
  o.nodes = 12;
  o.scheme = Scheme::trapezoidal_hold;
  o.ipopt.max_iter = 3;  // any iterate will do
  const DirectSolution classical = solve_collocation(p.ocp, o);
  const auto relaxed = std::make_shared<const RelaxedOcp>(p.ocp);
  const InitialGuess rstart = relaxed_guess(*relaxed, initial_guess_from(classical), o.nodes);
  const DirectSolution r = solve_collocation(relaxed, o, &rstart);
  const auto dir = std::filesystem::temp_directory_path() / "statlin_test_read_back";
  std::filesystem::create_directories(dir);
  for (const auto& [writer, sol] :
       {std::pair<const Ocp*, const DirectSolution*>{p.ocp.get(), &classical},
        {relaxed.get(), &r}}) {
    const std::string path = (dir / "solution.json").string();
    std::ofstream(path) << solution_json(*writer, *sol, SolutionChecks{}, p.entry.name,
                                         nlohmann::json::object(), p.config.to_toml())
                               .dump(2);
    const InitialGuess from_file = start_guess(read_solution(path), p.entry.name, *p.ocp, path);
    const InitialGuess in_memory = start_as_read_back(*writer, *p.ocp, *sol);
    EXPECT_EQ(in_memory.s, from_file.s);
    EXPECT_EQ(in_memory.tf, from_file.tf);
    EXPECT_EQ(in_memory.z, from_file.z);
    ASSERT_EQ(in_memory.u.rows(), p.ocp->nu());
    EXPECT_EQ(in_memory.u, from_file.u);
    EXPECT_EQ(in_memory.control_interpolation, from_file.control_interpolation);
  }
  std::filesystem::remove_all(dir);
}

// Plain and refine are the solve they name, bit for bit, with one stage.
TEST(Strategy, PlainAndRefineAreTheSolvesTheyName) {
  const auto p = load_problem("double_integrator", {});
  SolveOptions o;
  o.direct.nodes = 11;
  const Solution plain = solve_with_strategy(p, Strategy::plain, o);
  const Solution reference = solve(p.ocp, o);
  EXPECT_EQ(plain.solution.z, reference.solution.z);
  ASSERT_TRUE(plain.strategy.has_value());
  ASSERT_EQ(plain.strategy->stages.size(), 1u);
  EXPECT_EQ(plain.strategy->kept, "plain");
  EXPECT_EQ(plain.strategy->stages[0].cost, reference.solution.cost.total);

  o.refinement = MeshRefinementOptions{};
  o.refinement->tolerance = 1e-5;
  const Solution refined = solve_with_strategy(p, Strategy::refine, o);
  const Solution refined_reference = solve(p.ocp, o);
  EXPECT_EQ(refined.solution.s, refined_reference.solution.s);
  EXPECT_EQ(refined.solution.z, refined_reference.solution.z);
  ASSERT_TRUE(refined.mesh.has_value());
  EXPECT_GT(refined.solution.s.size(), 11u);
}

// On a problem with one minimum the global strategy returns it: its stages
// are recorded, the kept one is the answer, and no stage is below it.
TEST(Strategy, GlobalKeepsItsLowestStage) {
  const auto p = load_problem("double_integrator", {});
  SolveOptions o;
  o.direct.nodes = 21;
  GlobalStrategyOptions g;
  g.coarse_nodes = 6;
  g.needle_samples = 50;
  const Solution s = solve_with_strategy(p, Strategy::global, o, {}, g);
  ASSERT_TRUE(s.converged());
  ASSERT_TRUE(s.strategy.has_value());
  const StrategySummary& st = *s.strategy;
  EXPECT_EQ(st.strategy, "global");
  ASSERT_GE(st.stages.size(), 2u);
  EXPECT_EQ(st.stages[0].name, "coarse");
  EXPECT_EQ(st.stages[0].nodes, 6);
  EXPECT_EQ(st.stages[1].name, "fine");
  EXPECT_EQ(st.stages[1].nodes, 21);
  bool found = false;
  for (const StrategyStage& stage : st.stages) {
    if (stage.name == st.kept) {
      found = true;
      EXPECT_EQ(stage.cost, s.solution.cost.total);
    }
    if (stage.nodes == 21 && stage.converged)
      EXPECT_GE(stage.cost, s.solution.cost.total) << stage.name;
  }
  EXPECT_TRUE(found) << st.kept;
  EXPECT_FALSE(st.ended.empty());
  EXPECT_NEAR(s.solution.cost.total, 6.0, 1e-2 * 6.0);  // the closed form
}

// `solve --method indirect` without --init under a strategy starts from that
// strategy's collocation on the config's grid, and says so.
TEST(Strategy, TheIndirectMethodStartsFromTheStrategysSolution) {
  auto p = load_problem("double_integrator", {});
  SolveArguments a;
  a.method = "indirect";
  a.strategy = "global";
  a.coarse_nodes = 6;
  const Solution s = solve_with_arguments(p, a);
  ASSERT_TRUE(s.converged()) << s.solution.summary.report();
  EXPECT_NE(s.initialisation.find("global strategy"), std::string::npos) << s.initialisation;
  EXPECT_NEAR(s.solution.cost.total, 6.0, 1e-6);  // the closed form, to the shooting's accuracy
}

// Multiple shooting without a start begins at the held collocation on its
// nodes: the same bits as started from that collocation by hand.
TEST(Strategy, MultipleShootingWithoutAStartBeginsAtTheHeldCollocation) {
  const auto ocp = load_problem("double_integrator", {}).ocp;
  SolveOptions o;
  o.method = Method::multiple_shooting;
  o.direct.nodes = 11;
  const Solution cold = solve(ocp, o);
  ASSERT_TRUE(cold.converged()) << cold.solution.summary.report();
  DirectOptions held = o.direct;
  held.scheme = Scheme::trapezoidal_hold;
  SolveStart start;
  start.guess = initial_guess_from(solve_collocation(ocp, held));
  const Solution by_hand = solve(ocp, o, start);
  EXPECT_EQ(cold.solution.u, by_hand.solution.u);
  EXPECT_EQ(cold.solution.tf, by_hand.solution.tf);
  EXPECT_NEAR(cold.solution.cost.total, 6.0, 1e-1);  // 10 held intervals
}

}  // namespace
}  // namespace statlin::testing
