#pragma once
// The indirect method: the shooting function S solved by the Newton driver
// of solvers/newton.hpp (KINSOL, NLopt fallback), from a guess.
#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "ocp/ocp.hpp"
#include "shooting/shooting_function.hpp"
#include "solution/solution.hpp"
#include "solvers/newton.hpp"

namespace statlin {

// The shooting function as a NonlinearSystem.
class ShootingSystem final : public NonlinearSystem {
 public:
  explicit ShootingSystem(ShootingFunction& shooting) : shooting_(shooting) {}
  int size() const override { return shooting_.size(); }
  void residual(const Eigen::VectorXd& x, Eigen::VectorXd& F) override { shooting_.evaluate(x, F); }
  void residual_and_jacobian(const Eigen::VectorXd& x, Eigen::VectorXd& F,
                             Eigen::MatrixXd& J) override {
    shooting_.evaluate(x, F, J);
  }
  std::string equation_name(int i) const override { return shooting_.equation_names().at(i); }

 private:
  ShootingFunction& shooting_;
};

// ---- the indirect method ------------------------------------------------------

struct IndirectOptions {
  ShootingOptions shooting;
  NewtonOptions newton;
  int output_points_per_arc = 101;  // of the returned extremal, uniform
  // And where the samples' linear interpolation misses u* by more than this
  // (relative; ShootingFunction::extremal): the written plan flies as u* does.
  double output_control_tol = 1e-5;
  // When Newton stalls within 1000 x its tolerance, S is at the noise of the
  // integration: polish once more with rtol and atol divided by 100.
  bool refine_integration = true;
};

// Where a solve starts: lambda(0) and tf (NaN: the problem's tf), and
// optionally a trajectory (z, lambda, u on normalised times s) from which the
// interior nodes of multiple shooting and the control warm starts are taken.
struct IndirectGuess {
  // The shooting unknowns themselves (e.g. a continuation's prediction); when
  // their size matches the shooting function they are used as they are.
  Eigen::VectorXd unknowns;
  Eigen::VectorXd costate0;
  double tf = std::nan("");
  std::vector<double> s;
  Eigen::MatrixXd z, costate, u;
};

// From a direct solution's multipliers (costate0, the costate on its nodes), tf and controls.
IndirectGuess guess_from_direct(const DirectSolution& direct);

struct IndirectSolution {
  Eigen::VectorXd unknowns, residual;
  Eigen::VectorXd costate0;
  double tf = 0.0;
  Extremal extremal;  // empty when the final extremal could not be integrated
  CostSplit cost;     // by Simpson's rule on the extremal's samples
  std::vector<std::string> unknown_names, equation_names;
  NewtonSummary summary;
};

IndirectSolution solve_indirect(std::shared_ptr<const Ocp> ocp, const IndirectGuess& guess,
                                const IndirectOptions& options = {});

// The indirect solution in the shape the direct methods write (solution.json,
// trajectory.csv): the extremal's samples, without the repeated interior nodes
// of multiple shooting.
DirectSolution as_direct_solution(const IndirectSolution& solution);

}  // namespace statlin
