#pragma once
// The one CVODES set-up of statlin, shared by the SL integrator
// (cvodes_integrator.cpp) and the shooting flow (shooting/shooting_function.cpp):
// the state and sensitivity vectors, the dense matrix and linear solver, the
// method, the tolerances, the step limit, the forward sensitivities (staggered
// corrector) and the error handler, created in the order SUNDIALS requires and
// freed in reverse by the owners of sundials_handles.hpp. Each driver keeps its
// own callbacks, stepping loop and failure messages.
#include <cvodes/cvodes.h>

#include <Eigen/Dense>
#include <string>

#include "integrators/sundials_handles.hpp"

namespace statlin::sundials {

// The callbacks of one problem; `user_data` is what they receive.
struct CvodesCallbacks {
  CVRhsFn rhs = nullptr;
  CVLsJacFn jacobian = nullptr;  // the dense Jacobian of rhs in y
  // nullptr: CVODES' own difference quotients, which perturb the parameters
  // CvodesSettings::p (then p, pbar and plist must be given).
  CVSensRhsFn sensitivity_rhs = nullptr;
  void* user_data = nullptr;
  // Receives CVODES' last error message (module/function: text); may be null.
  std::string* message = nullptr;
};

struct CvodesSettings {
  bool bdf = true;  // BDF with the dense Jacobian; false: Adams (non-stiff)
  double rtol = 1e-8;
  double atol = 1e-8;           // scalar absolute tolerance...
  Eigen::VectorXd atol_vector;  // ...or one per component of y when non-empty (size ny)
  long max_steps = 500;         // per call of CVode
  // Forward sensitivities, used when the initial sensitivities have columns.
  // CVodeSetSensParams: p is kept by CVODES (it must outlive the Cvodes
  // object), pbar and plist are copied; null where CVODES allows it.
  double* p = nullptr;
  double* pbar = nullptr;
  int* plist = nullptr;
  // Tolerances of the sensitivities: empty, CVODES' estimate from the state's
  // (CVodeSensEEtolerances); otherwise sensitivity_rtol and column i as the
  // absolute tolerance of sensitivity i (ny x Ns).
  double sensitivity_rtol = 0.0;
  Eigen::MatrixXd sensitivity_atol;
  bool sensitivity_error_control = true;  // sensitivities in the local error test
};

// A CVODES instance set up from y0 (and the sensitivities S0, ny x Ns, no
// columns for none) at t0. Throws SolverError when a set-up call fails.
class Cvodes {
 public:
  Cvodes(SUNContext ctx, const CvodesCallbacks& callbacks, const CvodesSettings& settings,
         double t0, const Eigen::VectorXd& y0, const Eigen::MatrixXd& S0);
  Cvodes(const Cvodes&) = delete;
  Cvodes& operator=(const Cvodes&) = delete;

  void* mem() const { return cvode_.get(); }
  N_Vector y() const { return y_.get(); }
  N_Vector* yS() const { return yS_.get(); }
  N_Vector yS(int i) const { return yS_[i]; }
  int ny() const { return ny_; }
  int sensitivities() const { return yS_.size(); }

  // The sensitivities at the last step reached into yS (no-op without them).
  void get_sensitivities();
  // CVodeReInit (and CVodeSensReInit) at t from the current y and yS, keeping
  // the count of internal steps, which CVodeReInit sets to 0.
  void restart(double t);
  // Internal steps since construction, over all restarts.
  long steps() const;

 private:
  int ny_;
  Vector y_;
  VectorArray yS_;
  Vector atol_;
  VectorArray sensitivity_atol_;
  Matrix A_;
  LinearSolver linear_solver_;
  CvodeMemory cvode_;
  long steps_before_restart_ = 0;
};

// Throws SolverError naming the CVODES call when flag < 0.
void check_cvodes(int flag, const char* call);

// CVODES' name of a return flag (CV_TOO_MUCH_WORK, ...).
std::string cvodes_flag_name(int flag);

}  // namespace statlin::sundials
