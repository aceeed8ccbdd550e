#pragma once
// An independent reference integrator: Boost.Odeint's dense-output
// Dormand–Prince 5(4) on the same normalised-time system as CvodesIntegrator
// (states only). Used to cross-check CVODES, not in production paths.
#include <Eigen/Dense>
#include <memory>
#include <vector>

#include "integrators/control_law.hpp"
#include "integrators/cvodes_integrator.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

struct OdeintOptions {
  double rtol = 1e-10;
  double atol = 1e-10;
};

Trajectory integrate_odeint(const Ocp& ocp, const Eigen::VectorXd& z0, double tf,
                            const ControlLaw& law, const std::vector<double>& output_s,
                            const OdeintOptions& options = {});

}  // namespace statlin
