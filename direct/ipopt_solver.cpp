// IPOPT behind the NlpProblem interface. IPOPT owns the TNLP through its own
// reference-counted SmartPtr, so the adapter holds only a reference to ours.
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpIpoptCalculatedQuantities.hpp>
#include <coin/IpIpoptData.hpp>
#include <coin/IpTNLP.hpp>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <sstream>

#include "core/clock.hpp"
#include "core/errors.hpp"
#include "direct/nlp.hpp"

namespace statlin {

namespace {

using Ipopt::Index;
using Ipopt::Number;

class Adapter final : public Ipopt::TNLP {
 public:
  Adapter(NlpProblem& p, NlpResult& out, double& eval_s, const NlpPoint* warm, StopFlag stop,
          double max_wall_s)
      : p_(p), out_(out), eval_s_(eval_s), warm_(warm), stop_(stop), max_wall_s_(max_wall_s) {}

  // Set when the intermediate callback stopped IPOPT at the wall-time limit.
  bool wall_limit_reached() const { return wall_limit_reached_; }
  // Where the last evaluation that was not finite was (empty: none).
  const std::string& nonfinite() const { return nonfinite_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = p_.num_variables();
    m = p_.num_constraints();
    nnz_jac = static_cast<Index>(p_.jacobian_rows().size());
    nnz_h = static_cast<Index>(p_.hessian_rows().size());
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l, Number* g_u) override {
    p_.bounds(x_l, x_u, g_l, g_u);
    return true;
  }
  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    if (init_x) {
      if (warm_ != nullptr)
        std::copy(warm_->x.data(), warm_->x.data() + n, x);
      else
        p_.initial_point(x);
    }
    // IPOPT asks for multipliers only under warm_start_init_point, set with warm_.
    if ((init_z || init_lambda) && warm_ == nullptr) return false;
    if (init_z) {
      std::copy(warm_->z_lower.data(), warm_->z_lower.data() + n, z_L);
      std::copy(warm_->z_upper.data(), warm_->z_upper.data() + n, z_U);
    }
    if (init_lambda) std::copy(warm_->lambda.data(), warm_->lambda.data() + m, lambda);
    return true;
  }
  bool get_scaling_parameters(Number& obj_scaling, bool& use_x, Index n, Number* x_scaling,
                              bool& use_g, Index m, Number* g_scaling) override {
    double obj = 1.0;
    std::vector<double> xs, gs;
    p_.typical_magnitudes(obj, xs, gs);
    obj_scaling = 1.0 / obj;
    use_x = static_cast<Index>(xs.size()) == n;
    use_g = static_cast<Index>(gs.size()) == m;
    for (Index i = 0; use_x && i < n; ++i) x_scaling[i] = 1.0 / xs[i];
    for (Index i = 0; use_g && i < m; ++i) g_scaling[i] = 1.0 / gs[i];
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& f) override {
    Timer t(eval_s_);
    f = p_.objective(x);
    return noted(std::isfinite(f), x);
  }
  bool eval_grad_f(Index n, const Number* x, bool, Number* grad) override {
    Timer t(eval_s_);
    p_.objective_gradient(x, grad);
    return noted(finite(grad, n), x);
  }
  bool eval_g(Index, const Number* x, bool, Index m, Number* g) override {
    Timer t(eval_s_);
    p_.constraints(x, g);
    return noted(finite(g, m), x);
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele, Index* iRow, Index* jCol,
                  Number* values) override {
    Timer t(eval_s_);
    if (values == nullptr) {
      for (Index k = 0; k < nele; ++k) {
        iRow[k] = p_.jacobian_rows()[k];
        jCol[k] = p_.jacobian_cols()[k];
      }
      return true;
    }
    p_.jacobian_values(x, values);
    return finite(values, nele);
  }
  bool eval_h(Index, const Number* x, bool, Number sigma, Index, const Number* lambda, bool,
              Index nele, Index* iRow, Index* jCol, Number* values) override {
    Timer t(eval_s_);
    if (values == nullptr) {
      for (Index k = 0; k < nele; ++k) {
        iRow[k] = p_.hessian_rows()[k];
        jCol[k] = p_.hessian_cols()[k];
      }
      return true;
    }
    p_.hessian_values(x, sigma, lambda, values);
    return finite(values, nele);
  }
  // false: IPOPT returns User_Requested_Stop, turned into Interrupted below,
  // or into Maximum_WallTime_Exceeded. The wall time is checked here, after
  // every iteration, because IPOPT 3.11 has only max_cpu_time: CPU time runs
  // slower than the wall on a loaded machine and faster with threads.
  bool intermediate_callback(Ipopt::AlgorithmMode, Index, Number, Number, Number, Number, Number,
                             Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    if (stop_requested(stop_)) return false;
    if (seconds_since(start_) > max_wall_s_) {
      wall_limit_reached_ = true;
      return false;
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number* g, const Number* lambda,
                         Number obj, const Ipopt::IpoptData* ip_data,
                         Ipopt::IpoptCalculatedQuantities* ip_cq) override {
    out_.x = Eigen::Map<const Eigen::VectorXd>(x, n);
    out_.z_lower = Eigen::Map<const Eigen::VectorXd>(z_L, n);
    out_.z_upper = Eigen::Map<const Eigen::VectorXd>(z_U, n);
    out_.g = Eigen::Map<const Eigen::VectorXd>(g, m);
    out_.lambda = Eigen::Map<const Eigen::VectorXd>(lambda, m);
    out_.summary.objective = obj;
    if (ip_data != nullptr) out_.summary.iterations = ip_data->iter_count();
    if (ip_cq != nullptr) {
      out_.summary.constraint_violation =
          ip_cq->unscaled_curr_nlp_constraint_violation(Ipopt::NORM_MAX);
      out_.summary.dual_infeasibility = ip_cq->unscaled_curr_dual_infeasibility(Ipopt::NORM_MAX);
    }
  }

 private:
  struct Timer {
    explicit Timer(double& acc) : acc_(acc), start_(Clock::now()) {}
    ~Timer() { acc_ += std::chrono::duration<double>(Clock::now() - start_).count(); }
    double& acc_;
    Clock::time_point start_;
  };
  static bool finite(const Number* v, Index n) {
    for (Index i = 0; i < n; ++i)
      if (!std::isfinite(v[i])) return false;
    return true;
  }
  NlpProblem& p_;
  NlpResult& out_;
  double& eval_s_;
  const NlpPoint* warm_;
  StopFlag stop_;
  // An evaluation's outcome, recording where the model is not finite when it is not.
  bool noted(bool finite_values, const Number* x) {
    if (!finite_values) {
      std::string where = p_.describe_nonfinite(x);
      if (!where.empty()) nonfinite_ = std::move(where);
    }
    return finite_values;
  }

  double max_wall_s_;
  std::string nonfinite_;
  Clock::time_point start_ = Clock::now();
  bool wall_limit_reached_ = false;
};

std::string status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    default:
      return "IPOPT_error_" + std::to_string(static_cast<int>(s));
  }
}

}  // namespace

namespace {
// "name=value" with the type IPOPT registered for name.
void set_extra_option(Ipopt::IpoptApplication& app, const std::string& entry) {
  const auto eq = entry.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("IPOPT option '" + entry + "' must be name=value");
  const std::string name = entry.substr(0, eq), value = entry.substr(eq + 1);
  const Ipopt::SmartPtr<const Ipopt::RegisteredOption> reg = app.RegOptions()->GetOption(name);
  if (!Ipopt::IsValid(reg)) throw InputError("IPOPT has no option '" + name + "'");
  auto opt = app.Options();
  std::size_t used = 0;
  bool ok = false;
  try {
    switch (reg->Type()) {
      case Ipopt::OT_Integer:
        ok = opt->SetIntegerValue(name, std::stoi(value, &used)) && used == value.size();
        break;
      case Ipopt::OT_Number:
        ok = opt->SetNumericValue(name, std::stod(value, &used)) && used == value.size();
        break;
      default:
        ok = opt->SetStringValue(name, value);
    }
  } catch (const std::exception&) {
    ok = false;
  }
  if (!ok) throw InputError("IPOPT option '" + name + "' does not take the value '" + value + "'");
}

// SCOTCH 7 orders on several threads by default, and the orderings then
// differ from run to run (the same Problem 5 solve took 73, 74 or 75
// iterations); on one thread they are repeatable bit for bit. SCOTCH reads
// this variable when MUMPS calls it, so it is set before the first solve,
// once (setenv is not safe against concurrent getenv).
void make_scotch_repeatable() {
  [[maybe_unused]] static const int once = setenv("SCOTCH_PTHREAD_NUMBER", "1", 1);
}

// MUMPS, IPOPT's only linear solver here, is not thread-safe, and IPOPT 3.11
// (Debian 12) does not serialise it: concurrent solves in one process corrupt
// each other. So one IPOPT solve runs at a time; a caller that solves from
// several threads (the Python module, a user's program) waits here. The
// function evaluations of one solve still run in parallel (options.threads).
std::mutex& ipopt_mutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

NlpResult solve_with_ipopt(NlpProblem& problem, const IpoptOptions& options) {
  const std::lock_guard<std::mutex> one_solve_at_a_time(ipopt_mutex());
  make_scotch_repeatable();
  NlpResult result;
  double eval_s = 0.0;
  const NlpPoint* warm = nullptr;
  if (const auto& w = options.warm_start;
      w && w->x.size() == problem.num_variables() && w->z_lower.size() == w->x.size() &&
      w->z_upper.size() == w->x.size() && w->lambda.size() == problem.num_constraints())
    warm = &*w;
  auto* adapter = new Adapter(problem, result, eval_s, warm, options.stop, options.max_wall_s);
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp = adapter;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  auto opt = app->Options();
  opt->SetIntegerValue("print_level", options.print_level);
  opt->SetStringValue("sb", "yes");  // no banner
  opt->SetNumericValue("tol", options.tol);
  opt->SetNumericValue("constr_viol_tol", options.constr_viol_tol);
  opt->SetIntegerValue("max_iter", options.max_iter);
  opt->SetNumericValue("max_cpu_time", 1e20);  // the wall time instead: intermediate_callback
  opt->SetStringValue("hessian_approximation", options.exact_hessian ? "exact" : "limited-memory");
  opt->SetIntegerValue("limited_memory_max_history", options.lbfgs_history);
  opt->SetStringValue("nlp_scaling_method",
                      options.user_scaling ? "user-scaling" : "gradient-based");
  opt->SetStringValue("mu_strategy", "adaptive");
  opt->SetIntegerValue("mumps_pivot_order", options.mumps_pivot_order);
  opt->SetIntegerValue("mumps_mem_percent", options.mumps_mem_percent);
  opt->SetNumericValue("bound_relax_factor", options.bound_relax_factor);
  if (warm != nullptr) {
    // Near a solution: keep the iterate where it is and start with a small
    // barrier parameter, or IPOPT walks away from the start it was given.
    opt->SetStringValue("warm_start_init_point", "yes");
    opt->SetNumericValue("warm_start_bound_push", 1e-9);
    opt->SetNumericValue("warm_start_bound_frac", 1e-9);
    opt->SetNumericValue("warm_start_slack_bound_push", 1e-9);
    opt->SetNumericValue("warm_start_slack_bound_frac", 1e-9);
    opt->SetNumericValue("warm_start_mult_bound_push", 1e-9);
    opt->SetStringValue("mu_strategy", "monotone");
    opt->SetNumericValue("mu_init", 1e-6);
  }
  for (const std::string& entry : options.extra) set_extra_option(*app, entry);
  const auto start = Clock::now();
  // "": no ipopt.opt from the working directory, which would silently override
  // the options above and make results depend on where statlin runs.
  if (app->Initialize("") != Ipopt::Solve_Succeeded)
    throw SolverError("IPOPT failed to initialise");
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(tnlp);
  if (status == Ipopt::User_Requested_Stop && stop_requested(options.stop))
    throw Interrupted("IPOPT interrupted");
  result.summary.wall_s = std::chrono::duration<double>(Clock::now() - start).count();
  result.summary.function_eval_s = eval_s;
  result.summary.termination = status == Ipopt::User_Requested_Stop && adapter->wall_limit_reached()
                                   ? "Maximum_WallTime_Exceeded"
                                   : status_name(status);
  result.summary.converged = status == Ipopt::Solve_Succeeded;
  result.summary.nonfinite = adapter->nonfinite();
  if (status == Ipopt::Invalid_Option && !options.extra.empty()) {
    // An option IPOPT took but cannot run with (linear_solver=ma27 without HSL).
    std::string given;
    for (const std::string& entry : options.extra) given += (given.empty() ? "" : ", ") + entry;
    throw InputError("IPOPT cannot run with the option(s) " + given + " (Invalid_Option)");
  }
  if (result.x.size() == 0) {
    // IPOPT stopped before its first iterate (finalize_solution never ran): the
    // start, with zero multipliers, sized as the callers expect.
    result.x.resize(problem.num_variables());
    problem.initial_point(result.x.data());
  }
  const auto n = static_cast<Eigen::Index>(problem.num_variables());
  const auto m = static_cast<Eigen::Index>(problem.num_constraints());
  if (result.z_lower.size() != n) result.z_lower = Eigen::VectorXd::Zero(n);
  if (result.z_upper.size() != n) result.z_upper = Eigen::VectorXd::Zero(n);
  if (result.lambda.size() != m) result.lambda = Eigen::VectorXd::Zero(m);
  if (result.g.size() != m) result.g = Eigen::VectorXd::Zero(m);
  return result;
}

}  // namespace statlin
