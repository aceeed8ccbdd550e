// The sweep's library entry point (studies/sweep.hpp): its arguments, the
// point order, and its points shared by the members of a group (threads of
// this process standing for MPI ranks) against one process.
#include <gtest/gtest.h>

#include <exception>
#include <functional>
#include <set>
#include <thread>
#include <vector>

#include "core/errors.hpp"
#include "problems/registry.hpp"
#include "studies/solve_arguments.hpp"
#include "studies/sweep.hpp"
#include "support/cli_run.hpp"
#include "support/in_process_group.hpp"

namespace statlin::testing {
namespace {

TEST(Sweep, GridAndAlongArgumentsParseOrSayWhy) {
  const SweepAxis a = parse_grid_axis("tf=1,2.5,3");
  EXPECT_EQ(a.key, "tf");
  EXPECT_EQ(a.values, (std::vector<std::string>{"1", "2.5", "3"}));
  for (const char* bad : {"tf", "tf=", "=1,2", "tf=1,,2", "tf=1,"})
    EXPECT_THROW(parse_grid_axis(bad), InputError) << bad;
  SweepOptions o;
  parse_along("time_weight:0:0.5", o);
  EXPECT_EQ(o.along_key, "time_weight");
  EXPECT_EQ(o.along_from, 0.0);
  EXPECT_EQ(o.along_to, 0.5);
  for (const char* bad : {"time_weight", "time_weight:0", ":0:1", "k:a:1", "k:0:1x", "k:0:inf"})
    EXPECT_THROW(parse_along(bad, o), InputError) << bad;
}

SweepOptions two_by_two(const std::string& out) {
  SweepOptions o;
  o.config = "double_integrator";
  o.grid = {parse_grid_axis("tf=1,2"), parse_grid_axis("time_weight=0,0.5")};
  o.solve.nodes = 15;
  o.out = out;
  return o;
}

// Each row is the point's own solve (the last axis varies fastest).
TEST(Sweep, RowsAreThePointsSolvedAloneInTheDocumentedOrder) {
  TempDir dir;
  const SweepSummary s = run_sweep(two_by_two(dir.path().string()));
  ASSERT_EQ(s.rows.size(), 4u);
  const std::vector<std::vector<std::string>> order{
      {"1", "0"}, {"1", "0.5"}, {"2", "0"}, {"2", "0.5"}};
  for (std::size_t k = 0; k < 4; ++k) {
    const SweepRow& r = s.rows[k];
    EXPECT_EQ(r.index, static_cast<long>(k));
    EXPECT_EQ(r.values, order[k]);
    EXPECT_EQ(r.status, "converged");
    ProblemInstance p =
        load_problem("double_integrator", {"tf=" + order[k][0], "time_weight=" + order[k][1]});
    SolveArguments arguments;
    arguments.nodes = 15;
    const Solution alone = solve_with_arguments(p, arguments);
    EXPECT_EQ(r.cost, alone.solution.cost.total) << k;
    EXPECT_EQ(r.tf, alone.solution.tf) << k;
  }
}

// Two members share the points (each run once, by one of them) and end with
// the rows of one process, but for the wall times and the ranks.
TEST(Sweep, TwoMembersRunEachPointOnceAndGiveTheRowsOfOne) {
  TempDir one, two;
  const SweepSummary alone = run_sweep(two_by_two(one.path().string()));
  InProcessGroup group(2);
  std::vector<SweepSummary> summaries(2);
  std::vector<std::exception_ptr> errors(2);
  std::vector<std::thread> members;
  for (int r = 0; r < 2; ++r)
    members.emplace_back([&, r] {
      SweepOptions o = two_by_two(two.path().string());
      o.group = group.member(r);
      try {
        summaries[r] = run_sweep(o);
      } catch (...) {
        errors[r] = std::current_exception();
      }
    });
  for (auto& m : members) m.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  EXPECT_EQ(summaries[0].computed + summaries[1].computed, 4);
  for (const SweepSummary& s : summaries) {
    ASSERT_EQ(s.rows.size(), 4u);
    std::set<long> seen;
    for (std::size_t k = 0; k < 4; ++k) {
      SweepRow a = alone.rows[k], b = s.rows[k];
      seen.insert(b.index);
      a.wall_s = b.wall_s = 0;
      a.rank = b.rank = 0;
      EXPECT_EQ(to_json(a).dump(), to_json(b).dump()) << k;
    }
    EXPECT_EQ(seen.size(), 4u);
  }
  EXPECT_TRUE(std::filesystem::exists(two.path() / "sweep.csv"));
}

TEST(Sweep, BadArgumentsAreInputErrorsBeforeAnythingIsWritten) {
  TempDir dir;
  const std::string out = (dir.path() / "s").string();
  const auto refused = [&](const std::function<void(SweepOptions&)>& change) {
    SweepOptions o = two_by_two(out);
    change(o);
    EXPECT_THROW(run_sweep(o), InputError);
    EXPECT_FALSE(std::filesystem::exists(out));
  };
  refused([](SweepOptions& o) { o.grid.clear(); });
  refused([](SweepOptions& o) { o.grid.push_back(parse_grid_axis("no_such_key=1")); });
  refused([](SweepOptions& o) { o.grid.push_back(parse_grid_axis("tf=3")); });  // twice
  refused([](SweepOptions& o) { o.grid[0] = parse_grid_axis("tf=1,abc"); });
  refused([](SweepOptions& o) { parse_along("tf:1:2", o); });  // not continuable
  refused([](SweepOptions& o) { o.solve.method = "nope"; });
  refused([](SweepOptions& o) { o.mc_samples = -1; });
}

}  // namespace
}  // namespace statlin::testing
