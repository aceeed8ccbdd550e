// `statlin compare`: every method on one problem, side by side.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {

namespace st = statlin::testing;

TEST(CompareCommand, AllMethodsOnTheDoubleIntegratorAgreeWithTheClosedForm) {
  // Fixed tf = 1 from (0, 0) to (1, 0): cost 6 exactly (u = 6 - 12 t).
  const st::TempDir tmp;
  const std::string dir = tmp / "cmp";
  const auto r =
      st::run_statlin({"compare", "double_integrator", "--nodes", "41", "--out", dir}, tmp);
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

TEST(CompareCommand, ThreadsGiveTheSameNumbers) {
  // Every method's threads split work whose results are assembled in order.
  const st::TempDir tmp;
  auto run = [&](const char* threads) {
    const std::string dir = tmp / (std::string("cmp") + threads);
    const auto r = st::run_statlin({"compare", "double_integrator", "--nodes", "21", "--intervals",
                                    "8", "--arcs", "4", "--threads", threads, "--out", dir},
                                   tmp);
    EXPECT_EQ(r.code, 0) << r.err;
    std::ifstream in(dir + "/compare.json");
    return nlohmann::json::parse(in);
  };
  const auto one = run("1"), two = run("2");
  EXPECT_EQ(two.at("threads").get<int>(), 2);
  ASSERT_EQ(one.at("methods").size(), 3u);
  ASSERT_EQ(two.at("methods").size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto &a = one.at("methods")[i], &b = two.at("methods")[i];
    EXPECT_TRUE(b.at("converged").get<bool>()) << b.at("method");
    EXPECT_EQ(a.at("cost").at("total").get<double>(), b.at("cost").at("total").get<double>())
        << a.at("method");
    EXPECT_EQ(a.at("tf").get<double>(), b.at("tf").get<double>()) << a.at("method");
    EXPECT_EQ(a.at("iterations").get<int>(), b.at("iterations").get<int>()) << a.at("method");
  }
  const auto bad = st::run_statlin(
      {"compare", "double_integrator", "--threads", "0", "--out", tmp / "bad"}, tmp);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--threads"), std::string::npos) << bad.err;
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
}  // namespace statlin::testing
