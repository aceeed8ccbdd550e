// The continuation driver: paths checked against closed forms, against
// independent solves, and through the `continue` command's files.
//
// Here the in-process tests; the tests that run the statlin binary and the long tests are in
// tests/cli/test_continuation.cpp and tests/regression/test_continuation.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include "continuation/continuation.hpp"
#include "core/errors.hpp"
#include "io/csv.hpp"
#include "problems/registry.hpp"

namespace statlin::testing {
namespace {

// The double integrator x'' = u, min int (c + u^2/2) dt from (0, 0) to (1, 0)
// with tf free: tf = (18/c)^(1/4), u = 6/tf^2 - 12 t/tf^3, so in the maximum
// form lambda(0) = (12/tf^3, 6/tf^2).
OcpAt double_integrator_at() {
  return [](double c) {
    char v[64];
    std::snprintf(v, sizeof v, "time_weight=%.17g", c);
    return load_problem("double_integrator", {"tf_free=true", v}).ocp;
  };
}
double closed_form_tf(double c) {
  return std::pow(18.0 / c, 0.25);
}

PathPoint double_integrator_start(const OcpAt& at, double c) {
  IndirectGuess g;
  g.costate0 = Eigen::Vector2d(10.0, 5.0);
  g.tf = 1.5;
  return indirect_start(at, c, g, IndirectOptions{});
}

void expect_closed_form(const PathPoint& p) {
  const double tf = closed_form_tf(p.value);
  EXPECT_NEAR(p.solution.tf, tf, 1e-8 * tf) << "c = " << p.value;
  EXPECT_NEAR(p.solution.costate0(0), 12 / std::pow(tf, 3), 1e-7 * 12 / std::pow(tf, 3));
  EXPECT_NEAR(p.solution.costate0(1), 6 / std::pow(tf, 2), 1e-7 * 6 / std::pow(tf, 2));
}

TEST(Continuation, EveryPredictorFollowsTheClosedFormOfTheDoubleIntegrator) {
  const OcpAt at = double_integrator_at();
  for (const Predictor predictor : {Predictor::constant, Predictor::secant, Predictor::tangent}) {
    ContinuationOptions o;
    o.from = 1.0;
    o.to = 100.0;
    o.geometric = true;
    o.predictor = predictor;
    int points = 0;
    double last_value = 0.0;
    const auto r =
        continue_solution(at, double_integrator_start(at, 1.0), o, [&](const PathStep& s) {
          if (s.point == nullptr) return;
          expect_closed_form(*s.point);
          last_value = s.point->value;
          ++points;
        });
    EXPECT_TRUE(r.completed) << r.reason;
    EXPECT_GE(points, 3);
    EXPECT_EQ(last_value, 100.0);  // lands exactly on `to`
    EXPECT_TRUE(r.events.empty());
  }
}

TEST(Continuation, PseudoArclengthReachesTheSameEndAndSeesNoFold) {
  const OcpAt at = double_integrator_at();
  ContinuationOptions o;
  o.from = 1.0;
  o.to = 100.0;
  o.geometric = true;
  o.arclength = true;
  std::vector<double> det_signs, dtau;
  double last_value = 0.0;
  const auto r = continue_solution(at, double_integrator_start(at, 1.0), o, [&](const PathStep& s) {
    if (s.point == nullptr) return;
    expect_closed_form(*s.point);
    det_signs.push_back(s.point->det_sign);
    dtau.push_back(s.point->dtau_ds);
    last_value = s.point->value;
  });
  ASSERT_TRUE(r.completed) << r.reason;
  EXPECT_EQ(last_value, 100.0);
  EXPECT_TRUE(r.events.empty());
  // Along a branch without folds the parameter keeps increasing and the
  // augmented determinant keeps its sign (the last point is a natural landing).
  for (std::size_t i = 0; i + 1 < dtau.size(); ++i) {
    EXPECT_GT(dtau[i], 0.0);
    EXPECT_EQ(det_signs[i], det_signs[0]);
    EXPECT_NE(det_signs[i], 0.0);
  }
}

TEST(Continuation, TangentMatchesTheClosedFormDerivative) {
  const OcpAt at = double_integrator_at();
  const double c = 2.0;
  PathPoint p = double_integrator_start(at, c);
  double det_sign = 0.0;
  const Eigen::VectorXd dy = indirect_tangent(at, p, IndirectOptions{}, 1e-5, &det_sign);
  // Unknowns (lambda1(0), lambda2(0), tf); tf = (18/c)^(1/4).
  const double tf = closed_form_tf(c), dtf = -0.25 * tf / c;
  const Eigen::Vector3d exact(-36 / std::pow(tf, 4) * dtf, -12 / std::pow(tf, 3) * dtf, dtf);
  ASSERT_EQ(dy.size(), 3);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(dy(i), exact(i), 1e-6 * exact.cwiseAbs().maxCoeff());
  EXPECT_NE(det_sign, 0.0);
}

TEST(Continuation, AStepThatCannotBeCorrectedEndsThePathCleanly) {
  const OcpAt at = double_integrator_at();
  ContinuationOptions o;
  o.from = 1.0;
  o.to = 1e4;
  o.geometric = true;
  o.predictor = Predictor::constant;
  // One Newton iteration per correction and no room to shrink the step.
  o.indirect.newton.max_iterations = 1;
  o.indirect.refine_integration = false;
  o.first_step = o.min_step = o.max_step = std::log(1e4);
  int rejected = 0;
  const auto r = continue_solution(at, double_integrator_start(at, 1.0), o,
                                   [&](const PathStep& s) { rejected += !s.accepted; });
  EXPECT_FALSE(r.completed);
  EXPECT_NE(r.reason.find("minimum step"), std::string::npos) << r.reason;
  EXPECT_EQ(rejected, 1);
  EXPECT_EQ(r.accepted, 0);
}

TEST(Continuation, BadOptionsAreInputErrors) {
  const OcpAt at = double_integrator_at();
  const PathPoint p = double_integrator_start(at, 1.0);
  ContinuationOptions o;
  o.from = 0.0;
  o.to = 1.0;
  o.geometric = true;
  EXPECT_THROW(continue_solution(at, p, o), InputError);
  o.geometric = false;
  o.method = ContinuationMethod::direct;
  o.predictor = Predictor::tangent;
  EXPECT_THROW(continue_solution(at, p, o), InputError);
}

}  // namespace
}  // namespace statlin::testing
