#include "integrators/cvodes_setup.hpp"

#include "core/errors.hpp"

namespace statlin::sundials {

namespace {

Vector vector_of(const Eigen::VectorXd& values, SUNContext ctx) {
  const int n = static_cast<int>(values.size());
  Vector v = make_vector(n, ctx);
  Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(v.get()), n) = values;
  return v;
}

VectorArray vector_array_of(const Eigen::MatrixXd& columns, N_Vector like) {
  const int n = static_cast<int>(columns.rows());
  VectorArray a(static_cast<int>(columns.cols()), like);
  for (int i = 0; i < a.size(); ++i)
    Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(a[i]), n) = columns.col(i);
  return a;
}

}  // namespace

void check_cvodes(int flag, const char* call) {
  if (flag < 0) throw SolverError(std::string("CVODES set-up failed in ") + call);
}

std::string cvodes_flag_name(int flag) {
  return take_flag_name(CVodeGetReturnFlagName(flag), "CV_" + std::to_string(flag));
}

Cvodes::Cvodes(SUNContext ctx, const CvodesCallbacks& callbacks, const CvodesSettings& settings,
               double t0, const Eigen::VectorXd& y0, const Eigen::MatrixXd& S0)
    : ny_(static_cast<int>(y0.size())),
      y_(vector_of(y0, ctx)),
      yS_(vector_array_of(S0, y_.get())),
      A_(SUNDenseMatrix(ny_, ny_, ctx)),
      linear_solver_(SUNLinSol_Dense(y_.get(), A_.get(), ctx)),
      cvode_(CVodeCreate(settings.bdf ? CV_BDF : CV_ADAMS, ctx)) {
  void* mem = cvode_.get();
  check_cvodes(CVodeInit(mem, callbacks.rhs, t0, y_.get()), "CVodeInit");
  check_cvodes(CVodeSetUserData(mem, callbacks.user_data), "CVodeSetUserData");
  check_cvodes(CVodeSetErrHandlerFn(mem, record_message, callbacks.message),
               "CVodeSetErrHandlerFn");
  if (settings.atol_vector.size() > 0) {
    atol_ = vector_of(settings.atol_vector, ctx);
    check_cvodes(CVodeSVtolerances(mem, settings.rtol, atol_.get()), "CVodeSVtolerances");
  } else {
    check_cvodes(CVodeSStolerances(mem, settings.rtol, settings.atol), "CVodeSStolerances");
  }
  check_cvodes(CVodeSetLinearSolver(mem, linear_solver_.get(), A_.get()), "CVodeSetLinearSolver");
  check_cvodes(CVodeSetJacFn(mem, callbacks.jacobian), "CVodeSetJacFn");
  check_cvodes(CVodeSetMaxNumSteps(mem, settings.max_steps), "CVodeSetMaxNumSteps");
  const int Ns = yS_.size();
  if (Ns == 0) return;
  check_cvodes(CVodeSensInit(mem, Ns, CV_STAGGERED, callbacks.sensitivity_rhs, yS_.get()),
               "CVodeSensInit");
  check_cvodes(CVodeSetSensParams(mem, settings.p, settings.pbar, settings.plist),
               "CVodeSetSensParams");
  if (settings.sensitivity_atol.cols() > 0) {
    sensitivity_atol_ = vector_array_of(settings.sensitivity_atol, y_.get());
    check_cvodes(CVodeSensSVtolerances(mem, settings.sensitivity_rtol, sensitivity_atol_.get()),
                 "CVodeSensSVtolerances");
  } else {
    check_cvodes(CVodeSensEEtolerances(mem), "CVodeSensEEtolerances");
  }
  check_cvodes(CVodeSetSensErrCon(mem, settings.sensitivity_error_control ? SUNTRUE : SUNFALSE),
               "CVodeSetSensErrCon");
}

void Cvodes::get_sensitivities() {
  if (sensitivities() == 0) return;
  realtype reached;
  check_cvodes(CVodeGetSens(cvode_.get(), &reached, yS_.get()), "CVodeGetSens");
}

void Cvodes::restart(double t) {
  long steps = 0;
  CVodeGetNumSteps(cvode_.get(), &steps);
  steps_before_restart_ += steps;
  check_cvodes(CVodeReInit(cvode_.get(), t, y_.get()), "CVodeReInit");
  if (sensitivities() > 0)
    check_cvodes(CVodeSensReInit(cvode_.get(), CV_STAGGERED, yS_.get()), "CVodeSensReInit");
}

long Cvodes::steps() const {
  long steps = 0;
  CVodeGetNumSteps(cvode_.get(), &steps);
  return steps_before_restart_ + steps;
}

}  // namespace statlin::sundials
