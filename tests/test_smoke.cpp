#include <gtest/gtest.h>

#include "registry.hpp"

TEST(Smoke, RegistryBuildsEveryProblem) {
  for (const auto& e : statlin::problem_registry()) {
    auto p = statlin::load_problem(e.name, {});
    EXPECT_GT(p.ocp->nz(), 0);
  }
}
