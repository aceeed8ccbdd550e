// `statlin compare`: every method on one problem, side by side.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

namespace statlin {
namespace {

namespace st = statlin::testing;

TEST(CompareCommand, AllMethodsOnTheDoubleIntegratorAgreeWithTheClosedForm) {
  // Fixed tf = 1 from (0, 0) to (1, 0): cost 6 exactly (u = 6 - 12 t).
  const st::TempDir tmp;
  const std::string dir = tmp / "cmp";
  const auto r = st::run_statlin({"compare", "double_integrator", "--nodes", "41", "--out", dir},
                                 tmp);
  ASSERT_EQ(r.code, 0) << r.err;
  std::ifstream in(dir + "/compare.json");
  const auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j.at("methods").size(), 3u);
  for (const auto& m : j.at("methods")) {
    EXPECT_TRUE(m.at("converged").get<bool>()) << m.at("method");
    const double cost = m.at("cost").at("total");
    // Indirect: exact; collocation and piecewise-constant shooting: their
    // discretisation errors at 40 intervals (O(h^2), a few 1e-3).
    const double tol = m.at("method") == "indirect" ? 1e-8 : 2e-2;
    EXPECT_NEAR(cost, 6.0, tol * 6.0) << m.at("method");
    EXPECT_LT(m.at("mean_gap_direct").get<double>(), 2e-2) << m.at("method");
  }
  const auto lines = st::lines_of(st::read_text(dir + "/compare.csv"));
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0].rfind("method,converged,tf,cost", 0), 0u);
  EXPECT_EQ(lines[3].rfind("indirect,1,", 0), 0u);
  for (const char* m : {"direct", "multiple-shooting", "indirect"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + m + "/solution.json")) << m;
}

TEST(CompareCommand, AnUnknownMethodIsAnInputError) {
  const st::TempDir tmp;
  const auto r = st::run_statlin(
      {"compare", "double_integrator", "--methods", "direct", "magic", "--out", tmp / "x"}, tmp);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--methods: 'magic'"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(tmp / "x"));
}

}  // namespace
}  // namespace statlin
