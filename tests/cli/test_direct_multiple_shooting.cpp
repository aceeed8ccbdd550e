// Direct multiple shooting (IPOPT, CVODES sensitivities) and single shooting
// (NLopt SLSQP) on one discretisation: piecewise-constant controls, exact flow.
//
// Here the tests that run the statlin binary; the long tests and the in-process tests are in
// tests/regression/test_direct_multiple_shooting.cpp and
// tests/unit/test_direct_multiple_shooting.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>

#include "core/derivative_check.hpp"
#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "problems/double_integrator.hpp"
#include "problems/registry.hpp"
#include "support/cli_run.hpp"

namespace statlin::testing {
namespace {

using testing::read_text;
using testing::run_statlin;
using testing::TempDir;

// `solve --fd-hessian`: multiple shooting only, and not with --lbfgs (exit 2,
// naming the flag); with multiple shooting it converges and says which Hessian.
TEST(MultipleShooting, CliDifferenceHessianFlag) {
  TempDir dir;
  const auto ok = run_statlin({"solve", "double_integrator", "--method", "multiple-shooting",
                               "--nodes", "11", "--fd-hessian", "--out", dir / "ms"},
                              dir);
  ASSERT_EQ(ok.code, 0) << ok.err;
  const auto sol = nlohmann::json::parse(read_text(dir / "ms/solution.json"));
  EXPECT_EQ(sol["converged"], true);
  EXPECT_NEAR(sol["cost"]["total"].get<double>(), 6.0 / (1 - 0.01), 1e-6);
  for (const std::vector<std::string>& extra :
       {std::vector<std::string>{"--method", "direct"},
        std::vector<std::string>{"--method", "multiple-shooting", "--lbfgs"}}) {
    std::vector<std::string> args = {"solve", "double_integrator", "--fd-hessian"};
    args.insert(args.end(), extra.begin(), extra.end());
    args.push_back("--out");
    args.push_back(dir / "bad");
    const auto bad = run_statlin(args, dir);
    EXPECT_EQ(bad.code, 2) << bad.err;
    EXPECT_NE(bad.err.find("--fd-hessian"), std::string::npos) << bad.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "bad/solution.json"));
  }
}

}  // namespace
}  // namespace statlin::testing
