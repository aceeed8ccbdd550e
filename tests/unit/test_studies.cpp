// The library entry points (studies/): one dispatch for every method, the
// comparison, and path.csv's rows. Each is checked against the method it
// dispatches to, called directly, and against the double integrator's closed
// form (fixed tf = 1 from (0, 0) to (1, 0): u = 6 - 12 t, cost 6).
#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

#include "core/errors.hpp"
#include "io/csv.hpp"
#include "problems/registry.hpp"
#include "studies/compare.hpp"
#include "studies/continue_path.hpp"
#include "studies/solve.hpp"

namespace statlin::testing {
namespace {

TEST(Solve, MethodNamesRoundTrip) {
  for (const Method m :
       {Method::direct, Method::indirect, Method::multiple_shooting, Method::single_shooting}) {
    const auto back = method_from_name(method_name(m));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, m);
  }
  EXPECT_FALSE(method_from_name("collocation").has_value());
}

TEST(Solve, DispatchGivesTheMethodsOwnResultBitForBit) {
  const auto ocp = load_problem("double_integrator", {}).ocp;
  SolveOptions o;
  o.direct.nodes = 21;
  const Solution direct = solve(ocp, o);
  const DirectSolution reference = solve_collocation(ocp, o.direct);
  ASSERT_TRUE(direct.converged());
  EXPECT_EQ(direct.solution.cost.total, reference.cost.total);
  EXPECT_EQ(direct.solution.z, reference.z);
  EXPECT_NEAR(direct.solution.cost.total, 6.0, 1e-2 * 6.0);

  o.method = Method::multiple_shooting;
  SolveStart start;
  start.guess = initial_guess_from(reference);
  const Solution ms = solve(ocp, o, start);
  MultipleShootingOptions mso;
  mso.intervals = o.direct.nodes - 1;
  mso.ipopt = o.direct.ipopt;
  const DirectSolution ms_reference = solve_multiple_shooting(ocp, mso, &*start.guess);
  ASSERT_TRUE(ms.converged());
  EXPECT_EQ(ms.solution.cost.total, ms_reference.cost.total);
  EXPECT_EQ(ms.solution.u, ms_reference.u);
}

// IPOPT with MUMPS is not thread-safe: solve_with_ipopt serialises the
// solves, so solves from several threads give the serial solve's bits (and
// do not crash).
TEST(Solve, ConcurrentSolvesGiveTheSerialBits) {
  const auto ocp = load_problem("linear_oscillator", {}).ocp;
  SolveOptions o;
  o.direct.nodes = 31;
  const Solution serial = solve(ocp, o);
  ASSERT_TRUE(serial.converged());
  std::vector<Solution> concurrent(4);
  std::vector<std::thread> threads;
  for (Solution& s : concurrent) threads.emplace_back([&] { s = solve(ocp, o); });
  for (std::thread& t : threads) t.join();
  for (const Solution& s : concurrent) {
    ASSERT_TRUE(s.converged());
    EXPECT_EQ(s.solution.z, serial.solution.z);
    EXPECT_EQ(s.solution.u, serial.solution.u);
    EXPECT_EQ(s.solution.cost.total, serial.solution.cost.total);
  }
}

TEST(Solve, IndirectStartsFromACollocationWithoutAStart) {
  const auto ocp = load_problem("double_integrator", {}).ocp;
  SolveOptions o;
  o.method = Method::indirect;
  o.direct.nodes = 21;
  const Solution s = solve(ocp, o);
  ASSERT_TRUE(s.converged()) << s.solution.summary.termination;
  ASSERT_TRUE(s.indirect.has_value());
  EXPECT_EQ(s.initialisation, "collocation, 21 nodes");
  EXPECT_NEAR(s.solution.cost.total, 6.0, 1e-8);
  ASSERT_EQ(s.indirect->costate0.size(), 2);
  EXPECT_NEAR(s.indirect->costate0(0), 12.0, 1e-6);  // the closed form's lambda(0)
  EXPECT_NEAR(s.indirect->costate0(1), 6.0, 1e-6);
}

TEST(Solve, ExclusiveOptionsAreInputErrors) {
  const auto ocp = load_problem("double_integrator", {}).ocp;
  SolveOptions fd;
  fd.difference_hessian = true;  // with the direct method
  EXPECT_THROW(solve(ocp, fd), InputError);
  SolveOptions relaxed;
  relaxed.method = Method::indirect;
  relaxed.relaxed = true;
  EXPECT_THROW(solve(ocp, relaxed), InputError);
  SolveOptions coarse;
  coarse.direct.nodes = 2;
  EXPECT_THROW(solve(ocp, coarse), InputError);
}

TEST(Compare, RowsAreTheMethodsRunFromTheCollocation) {
  const auto ocp = load_problem("double_integrator", {}).ocp;
  CompareOptions o;
  o.nodes = 21;
  o.intervals = 10;
  const CompareSummary c = compare(ocp, o);
  ASSERT_EQ(c.rows.size(), 3u);
  EXPECT_TRUE(c.all_converged());
  EXPECT_EQ(c.rows[0].method, Method::direct);
  EXPECT_EQ(c.rows[1].method, Method::multiple_shooting);
  EXPECT_EQ(c.rows[2].method, Method::indirect);
  EXPECT_EQ(c.rows[2].solution.initialisation, "direct (compare)");
  EXPECT_EQ(mean_gap(*ocp, c.rows[0].solution.solution, c.rows[0].solution.solution), 0.0);
  EXPECT_LT(mean_gap(*ocp, c.rows[2].solution.solution, c.rows[0].solution.solution), 2e-2);
  CompareOptions bad = o;
  bad.methods = {Method::single_shooting};
  EXPECT_THROW(compare(ocp, bad), InputError);
}

TEST(PathRow, WritesAndReadsBackEveryColumn) {
  const auto ocp = load_problem("double_integrator", {}).ocp;
  PathRow row;
  row.step = 3;
  row.value = 0.25;
  row.accepted = 1;
  row.std.assign(static_cast<std::size_t>(ocp->nx()), 0.0);
  for (int i = 0; i < ocp->nx(); ++i) row.std[static_cast<std::size_t>(i)] = 1.0 / (i + 3);
  row.iterations = 4;
  row.residual = 1e-12;
  row.det_sign = -1;
  row.mc_max_rel_err_cov = 0.125;
  row.next_step_size = 0.375;
  const auto header = PathRow::header(*ocp);
  ASSERT_EQ(header.size(), row.values().size());
  CsvTable table;
  table.header = header;
  table.rows = {row.values()};
  const PathRow back = PathRow::parse(table, 0, *ocp, "path.csv");
  const auto a = row.values(), b = back.values();
  for (std::size_t i = 0; i < a.size(); ++i)
    EXPECT_TRUE(a[i] == b[i] || (std::isnan(a[i]) && std::isnan(b[i]))) << header[i];
  // A path.csv written before next_step_size still reads (the column NaN).
  CsvTable older = table;
  older.header.pop_back();
  older.rows[0].pop_back();
  const PathRow old_row = PathRow::parse(older, 0, *ocp, "path.csv");
  EXPECT_EQ(old_row.mc_max_rel_err_cov, 0.125);
  EXPECT_TRUE(std::isnan(old_row.next_step_size));
  table.header[1] = "theta";
  EXPECT_THROW(PathRow::parse(table, 0, *ocp, "path.csv"), InputError);
}

}  // namespace
}  // namespace statlin::testing
