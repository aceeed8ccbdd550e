// exported_law: the law a Monte Carlo applies reproduces the solver's
// interpolation (in the deviation form of the feedback problems), not a
// linear interpolation of the exported values.
#include <gtest/gtest.h>

#include "io/solution_file.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// A stored solution of `problem` on a few nodes, with controls that vary, in the
// exported (absolute) form, as read_solution returns it.
StoredSolution stored_solution(const Ocp& solver, int N) {
  StoredSolution st;
  st.tf = 20.0;
  st.guess.z.resize(solver.nz(), N);
  Eigen::MatrixXd v(solver.nu(), N);
  const Eigen::VectorXd z0 = solver.initial_state();
  for (int k = 0; k < N; ++k) {
    const double s = static_cast<double>(k) / (N - 1);
    st.guess.s.push_back(s);
    st.guess.z.col(k) = z0 * (1.0 - 0.5 * s);
    for (int i = 0; i < solver.nu(); ++i) v(i, k) = 0.5 + 0.01 * (i + 1) * std::sin(3.0 * s + i);
  }
  st.guess.u = solver.export_controls(st.guess.z, v);
  st.law.interpolation = Interpolation::piecewise_linear;
  st.law.knots = st.guess.s;
  st.law.values = st.guess.u;
  return st;
}

TEST(ExportedLaw, IsTheStoredLawWhereTheFormsAgree) {
  const auto p = load_problem("powered_descent_open_loop", {});
  const StoredSolution st = stored_solution(*p.ocp, 6);
  const ControlLaw law = exported_law(*p.ocp, st);
  EXPECT_EQ(law.knots, st.law.knots);
  EXPECT_EQ(law.values, st.law.values);
}

TEST(ExportedLaw, InterpolatesTheFeedbackInTheSolversForm) {
  const auto p = load_problem("powered_descent_saturated", {});  // deviation form
  const Ocp& ocp = *p.ocp;
  const int N = 5, R = 8;
  const StoredSolution st = stored_solution(ocp, N);
  const ControlLaw law = exported_law(ocp, st, R);
  ASSERT_EQ(static_cast<int>(law.knots.size()), (N - 1) * R + 1);
  const Eigen::MatrixXd v = ocp.import_controls(st.guess.z, st.guess.u);
  double worst_node = 0.0, worst_mid = 0.0, linear_gap = 0.0;
  for (int k = 0; k + 1 < N; ++k)
    for (int j = 0; j < R; ++j) {
      const double w = static_cast<double>(j) / R;
      const int i = k * R + j;
      const Eigen::VectorXd z = (1 - w) * st.guess.z.col(k) + w * st.guess.z.col(k + 1);
      const Eigen::VectorXd vi = (1 - w) * v.col(k) + w * v.col(k + 1);
      const Eigen::VectorXd expected = ocp.export_controls(z, vi);
      const double gap = (law.values.col(i) - expected).cwiseAbs().maxCoeff();
      (j == 0 ? worst_node : worst_mid) = std::max(j == 0 ? worst_node : worst_mid, gap);
      const Eigen::VectorXd lin = (1 - w) * st.guess.u.col(k) + w * st.guess.u.col(k + 1);
      linear_gap = std::max(linear_gap, (lin - expected).cwiseAbs().maxCoeff());
    }
  EXPECT_LT(worst_node, 1e-12);
  EXPECT_LT(worst_mid, 1e-12);
  // The reason for all this: interpolating the exported values is not the same law.
  EXPECT_GT(linear_gap, 1e-3);
  EXPECT_LT((law.values.col(law.values.cols() - 1) - st.guess.u.col(N - 1)).cwiseAbs().maxCoeff(),
            1e-12);
}

}  // namespace
}  // namespace statlin::testing
