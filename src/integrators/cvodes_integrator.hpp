#pragma once
// Integration of an OCP's dynamics under a control law with CVODES, in
// normalised time s = t / tf (so z' = tf F(z, u(s)) and tf is a parameter like
// any other), with dense output on a requested grid and forward sensitivities
// with respect to chosen initial values, control-law values and tf.
//
// The integrator is the "data" of the Crocoddyl split: it owns the CVODES
// workspace (one per thread) and is reused across calls; the Ocp is shared.
#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "integrators/control_law.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

enum class SensitivityRhs {
  automatic_differentiation,  // s' = tf (Fz s + Fu du/dp) + [p = tf] F, Fz and Fu by AD
  difference_quotient         // CVODES' own centred difference quotients
};

struct IntegratorOptions {
  bool bdf = true;  // BDF with a dense AD Jacobian; false: Adams (non-stiff)
  double rtol = 1e-8;
  double atol = 1e-8;           // scalar absolute tolerance...
  Eigen::VectorXd atol_vector;  // ...or one per component of z when non-empty
  long max_steps = 200000;      // per output interval
  bool sensitivity_error_control = true;
  SensitivityRhs sensitivity_rhs = SensitivityRhs::automatic_differentiation;
};

struct SensitivityRequest {
  std::vector<int> initial;         // components of z0
  std::vector<int> control_values;  // indices into ControlLaw::values (column-major)
  bool tf = false;
  int count() const {
    return static_cast<int>(initial.size() + control_values.size()) + (tf ? 1 : 0);
  }
};

struct Trajectory {
  double tf = 0.0;
  std::vector<double> s;                     // normalised output times
  Eigen::MatrixXd z;                         // nz x M
  Eigen::MatrixXd u;                         // nu x M, the control law at the output times
  std::vector<Eigen::MatrixXd> sensitivity;  // M entries, nz x Ns (initial, controls, tf order)
  long steps = 0;                            // CVODES internal steps
  std::vector<double> t() const;             // physical times s * tf
};

class CvodesIntegrator {
 public:
  CvodesIntegrator(std::shared_ptr<const Ocp> ocp, IntegratorOptions options = {});
  ~CvodesIntegrator();
  CvodesIntegrator(const CvodesIntegrator&) = delete;
  CvodesIntegrator& operator=(const CvodesIntegrator&) = delete;

  // Integrates from s = 0 to the last output time. `output_s` must be
  // non-decreasing within [0, 1]. Throws SolverError (with the physical time
  // and CVODES' reason) when the integration fails.
  Trajectory integrate(const Eigen::VectorXd& z0, double tf, const ControlLaw& law,
                       const std::vector<double>& output_s,
                       const SensitivityRequest& sensitivities = {});

  const IntegratorOptions& options() const { return options_; }

 private:
  struct Workspace;
  std::shared_ptr<const Ocp> ocp_;
  IntegratorOptions options_;
  std::unique_ptr<Workspace> work_;
};

// A uniform grid of `count` points on [0, 1].
std::vector<double> uniform_grid(int count);

}  // namespace statlin
