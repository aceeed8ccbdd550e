// dubins_obstacles OUT_DIR [--samples N] [--to SCALE] [--set key=value]...
//
// A problem that is not in statlin, brought to it from outside: the model
// (dubins_obstacles.hpp) and its defaults (dubins_obstacles.toml, embedded by
// CMake) registered with this program, then the whole chain of the library on
// it, each result checked by a criterion independent of the solver:
//   1. solve by collocation (studies `solve`)                 -> OUT_DIR/solve/
//      check: converged; the plan re-integrated by CVODES under its own
//      control law stays on the collocation's states (solution.json's
//      `reintegration`); the chance constraints hold at the nodes and both
//      are active (else the Monte Carlo's counts below would test nothing).
//   2. Monte Carlo of the written solution (studies `monte_carlo`) -> OUT_DIR/mc/
//      check: the final mean of theta (exact in the SL: its SDE is linear)
//      inside the Monte Carlo's 95% interval, and so the exact mean of (x, y),
//      the SL's corrected by its second-order bias (sl_mean_bias); at every
//      snapshot, the fraction of samples clear of each disc at least p minus
//      three binomial standard errors.
//   3. continuation in the noise level, sigma_scale -> SCALE (studies
//      `continue_path`, direct method)                          -> OUT_DIR/continue/
//      check: the path completes; every accepted step re-integrates; the cost
//      does not decrease with the noise (more noise only tightens the chance
//      constraints and widens P, so the optimal cost is non-decreasing).
// Figures go to stdout and OUT_DIR/summary.json.
//
// Exit codes: 0 every check passed; 1 a check failed or a solver failed
// (one line on stderr); 2 bad input (one line on stderr).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/errors.hpp"
#include "diagnostics/solution_checks.hpp"
#include "dubins_obstacles.hpp"
#include "dubins_obstacles_config.hpp"  // generated: kDefaultConfig, the TOML text
#include "problems/registry.hpp"
#include "studies/continue_path.hpp"
#include "studies/simulate.hpp"
#include "studies/solution_files.hpp"
#include "studies/solve.hpp"

STATLIN_REGISTER_PROBLEM_WITH_CONFIG(dubins::DubinsObstacles, "dubins_obstacles",
                                     "Dubins vehicle around two discs with chance constraints "
                                     "(example, out of tree)",
                                     dubins::kDefaultConfig);

namespace {

// A failed check: exit code 1.
struct CheckFailed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void require(bool ok, const std::string& what) {
  if (!ok) throw CheckFailed("check failed: " + what);
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

struct Arguments {
  std::filesystem::path out;
  long samples = 2000;
  double to = 2.0;
  std::vector<std::string> overrides;
};

Arguments parse(int argc, char** argv) {
  Arguments a;
  const std::string usage =
      "usage: dubins_obstacles OUT_DIR [--samples N] [--to SCALE] [--set key=value]...";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw statlin::InputError(arg + " needs a value (" + usage + ")");
      return argv[++i];
    };
    try {
      if (arg == "--samples") {
        a.samples = std::stol(value());
      } else if (arg == "--to") {
        a.to = std::stod(value());
      } else if (arg == "--set") {
        a.overrides.push_back(value());
      } else if (!arg.empty() && arg[0] == '-') {
        throw statlin::InputError("unknown option " + arg + " (" + usage + ")");
      } else if (a.out.empty()) {
        a.out = arg;
      } else {
        throw statlin::InputError("one OUT_DIR only (" + usage + ")");
      }
    } catch (const std::logic_error&) {  // std::stol / std::stod
      throw statlin::InputError(arg + ": not a number (" + usage + ")");
    }
  }
  if (a.out.empty()) throw statlin::InputError(usage);
  if (a.samples < 100) throw statlin::InputError("--samples must be at least 100");
  return a;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// For each disc, min over nodes of delta - k sigma_n (m): 0 where the chance
// constraint is active. From the solution's (clear, chance) pairs:
// k sigma_n = sqrt(delta^2 - c_chance).
std::vector<double> chance_margins(const statlin::DirectSolution& s) {
  std::vector<double> margin(2, std::numeric_limits<double>::infinity());
  for (int k = 0; k < s.path_constraints.cols(); ++k)
    for (int i = 0; i < 2; ++i) {
      const double delta = s.path_constraints(2 * i, k);
      const double ksigma =
          std::sqrt(std::max(delta * delta - s.path_constraints(2 * i + 1, k), 0.0));
      margin[i] = std::min(margin[i], delta - ksigma);
    }
  return margin;
}

std::vector<double> as_vector(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

// The bias of the SL's final mean for this model, m_SL(tf) - E[x(tf)], from the
// SL trajectory `sl` alone. The heading's SDE is linear (dtheta = omega dt +
// sigma dW with an open-loop omega), so theta(t) is Gaussian with exactly the
// SL's (m_theta, P_theta_theta), and E[cos theta] = cos(m_theta) exp(-P_theta_theta / 2)
// (sin likewise). The SL's mean integrates v cos(m_theta), the true one
// v cos(m_theta) exp(-P_theta_theta / 2): the difference is
//   v int (cos, sin)(m_theta) (1 - exp(-P_theta_theta / 2)) dt   (0 for theta),
// here by the trapezoid on the SL's output times.
Eigen::VectorXd sl_mean_bias(const statlin::Ocp& ocp, const statlin::Trajectory& sl, double v) {
  Eigen::VectorXd bias = Eigen::VectorXd::Zero(3);
  const std::vector<double> t = sl.t();
  const auto integrand = [&](int j) {
    const Eigen::VectorXd m = ocp.mean(sl.z.col(j).data());
    const double shrink = 1.0 - std::exp(-0.5 * ocp.covariance(sl.z.col(j).data())(2, 2));
    return Eigen::Vector2d(v * std::cos(m(2)) * shrink, v * std::sin(m(2)) * shrink);
  };
  for (std::size_t j = 1; j < t.size(); ++j)
    bias.head<2>() += 0.5 * (t[j] - t[j - 1]) *
                      (integrand(static_cast<int>(j)) + integrand(static_cast<int>(j) - 1));
  return bias;
}

int run(const Arguments& args) {
  std::filesystem::create_directories(args.out);
  // Rewritten after each stage, so that a failed check leaves the figures behind.
  nlohmann::json summary;
  const auto save = [&] {
    std::ofstream file(args.out / "summary.json");
    file << summary.dump(2) << "\n";
  };
  const statlin::ProblemInstance problem =
      statlin::load_problem("dubins_obstacles", args.overrides);
  const dubins::DubinsObstacles model(problem.config);
  const double p = model.chance_level();
  if (!(args.to > problem.config.number("sigma_scale")))
    throw statlin::InputError("--to must be above sigma_scale (" +
                              fmt(problem.config.number("sigma_scale")) +
                              "), where the continuation starts");

  // ---- 1. solve by collocation ------------------------------------------------------------
  statlin::SolveOptions options;
  options.direct.nodes = static_cast<int>(problem.config.integer("nodes"));
  auto clock = std::chrono::steady_clock::now();
  const statlin::Solution solution = statlin::solve(problem.ocp, options);
  const double solve_s = seconds_since(clock);
  const statlin::DirectSolution& s = solution.solution;
  const nlohmann::json written =
      statlin::write_solution_files(args.out / "solve", problem, solution);
  const double gap = written.at("reintegration").at("max_state_gap").is_number()
                         ? written["reintegration"]["max_state_gap"].get<double>()
                         : std::nan("");
  const std::vector<double> margins = chance_margins(s);
  std::cout << "solve: " << (solution.converged() ? "converged" : "NOT converged") << " ("
            << s.summary.termination << ", " << s.summary.iterations << " iterations, "
            << fmt(solve_s) << " s), tf " << fmt(s.tf) << " s, cost " << fmt(s.cost.total)
            << " (time " << fmt(s.cost.fuel) << ", terminal cov " << fmt(s.cost.terminal_cov)
            << ", regularization " << fmt(s.cost.regularization) << ")\n"
            << "re-integration: max state gap " << fmt(gap) << "; chance margins (m): disc A "
            << fmt(margins[0]) << ", disc B " << fmt(margins[1]) << "\n";
  summary["solve"] = {{"converged", solution.converged()},
                      {"termination", s.summary.termination},
                      {"iterations", s.summary.iterations},
                      {"wall_s", solve_s},
                      {"tf", s.tf},
                      {"cost", s.cost.total},
                      {"max_state_gap", gap},
                      {"chance_margin_a", margins[0]},
                      {"chance_margin_b", margins[1]}};
  save();
  require(solution.converged(), "the collocation did not converge (" + s.summary.termination + ")");
  // The trapezoid's error is O(h^2) (5e-3 on the default 41 nodes); a wrong
  // derivative or an unsatisfied defect shows as O(1).
  require(std::isfinite(gap) && gap < 1e-2,
          "the plan re-integrated by CVODES leaves the collocation's states (gap " + fmt(gap) +
              ", " + written["reintegration"]["error"].get<std::string>() + ")");
  require(margins[0] > -1e-6 && margins[1] > -1e-6, "a chance constraint is violated at a node");
  for (int i = 0; i < 2; ++i)
    require(margins[i] < 1e-3, std::string("the chance constraint of disc ") +
                                   (i == 0 ? "A" : "B") + " is not active (margin " +
                                   fmt(margins[i]) +
                                   " m): the Monte Carlo's count would test nothing");

  // ---- 2. Monte Carlo of the written solution ---------------------------------------------
  statlin::MonteCarloOptions mc_options;
  mc_options.samples = args.samples;
  mc_options.seed = 1;
  mc_options.threads = 2;
  mc_options.paths = args.samples;  // every sample's path, for the clearance counts
  clock = std::chrono::steady_clock::now();
  statlin::MonteCarloStudy study =
      statlin::monte_carlo((args.out / "solve" / "solution.json").string(), mc_options);
  const double mc_s = seconds_since(clock);
  // Per disc: the fraction of samples clear of it at each snapshot, its minimum
  // over time (what the chance constraint bounds), and the fraction clear at
  // every snapshot (the whole path; no bound is claimed for it).
  const auto& paths = study.result.path_states;
  const long n = static_cast<long>(paths.size());
  const int snapshots = static_cast<int>(study.result.t.size());
  const double tolerance = 3.0 * std::sqrt(p * (1.0 - p) / static_cast<double>(n));
  std::vector<double> min_clear(2, 1.0), path_clear(2, 0.0);
  for (int i = 0; i < 2; ++i) {
    const dubins::Disc& o = model.discs()[i];
    std::vector<char> always(n, 1);
    for (int j = 0; j < snapshots; ++j) {
      long clear = 0;
      for (long k = 0; k < n; ++k) {
        const bool ok = std::hypot(paths[k](0, j) - o.x, paths[k](1, j) - o.y) > o.r;
        clear += ok;
        always[k] = always[k] && ok;
      }
      min_clear[i] = std::min(min_clear[i], static_cast<double>(clear) / n);
    }
    path_clear[i] = static_cast<double>(std::count(always.begin(), always.end(), 1)) / n;
  }
  study.result.path_states.clear();  // not written: samples.csv would hold every path
  statlin::write_monte_carlo_files(args.out / "mc", study);
  const statlin::Ocp& ocp = *study.problem.ocp;
  const Eigen::VectorXd sl_mean = ocp.mean(study.sl.z.col(study.sl.z.cols() - 1).data());
  const Eigen::VectorXd exact_mean = sl_mean - sl_mean_bias(ocp, study.sl, model.speed());
  const Eigen::VectorXd& mc_mean = study.result.final_mean;
  const Eigen::VectorXd& ci = study.result.final_mean_ci;
  const auto& names = ocp.data().state_names;
  std::cout << "monte carlo: " << n << " samples (" << fmt(mc_s)
            << " s); final mean SL / exact / MC +- 95%:";
  for (int i = 0; i < mc_mean.size(); ++i)
    std::cout << " " << names[i] << " " << fmt(sl_mean(i)) << " / " << fmt(exact_mean(i)) << " / "
              << fmt(mc_mean(i)) << " +- " << fmt(ci(i));
  std::cout << "\nmean error of the SL over time: max |m_SL - m_MC| / sigma_SL "
            << fmt(study.errors.max_err_mean_over_std) << "\nclear of disc A: " << fmt(min_clear[0])
            << " (min over time; whole path " << fmt(path_clear[0])
            << "), disc B: " << fmt(min_clear[1]) << " (whole path " << fmt(path_clear[1])
            << "); p = " << fmt(p) << ", allowance " << fmt(tolerance) << "\n";
  summary["monte_carlo"] = {{"samples", n},
                            {"wall_s", mc_s},
                            {"sl_final_mean", as_vector(sl_mean)},
                            {"exact_final_mean", as_vector(exact_mean)},
                            {"mc_final_mean", as_vector(mc_mean)},
                            {"mc_final_mean_ci", as_vector(ci)},
                            {"max_err_mean_over_std", study.errors.max_err_mean_over_std},
                            {"p", p},
                            {"clear_min_over_time", min_clear},
                            {"clear_whole_path", path_clear},
                            {"binomial_allowance", tolerance}};
  save();
  // theta: the SL mean is exact, so it must lie in the interval itself.
  require(std::abs(sl_mean(2) - mc_mean(2)) <= ci(2),
          "the SL final mean of theta (" + fmt(sl_mean(2)) +
              ") is outside the Monte Carlo's 95% interval " + fmt(mc_mean(2)) + " +- " +
              fmt(ci(2)));
  // (x, y): the exact mean, from the SL's own heading moments, must.
  for (int i = 0; i < 2; ++i)
    require(std::abs(exact_mean(i) - mc_mean(i)) <= ci(i),
            "the exact final mean of " + names[i] + " (" + fmt(exact_mean(i)) +
                ") is outside the Monte Carlo's 95% interval " + fmt(mc_mean(i)) + " +- " +
                fmt(ci(i)));
  for (int i = 0; i < 2; ++i)
    require(min_clear[i] >= p - tolerance, std::string("the samples clear of disc ") +
                                               (i == 0 ? "A" : "B") + " fall to " +
                                               fmt(min_clear[i]) + " < p - " + fmt(tolerance));

  // ---- 3. continuation in the noise level -------------------------------------------------
  statlin::ContinuePathOptions path;
  path.config = "dubins_obstacles";
  path.overrides = args.overrides;
  path.param = "sigma_scale";
  path.from = problem.config.number("sigma_scale");
  path.to = args.to;
  path.method = "direct";
  path.init = (args.out / "solve" / "solution.json").string();
  path.out = (args.out / "continue").string();
  path.max_steps = 40;
  struct Step {
    double value, cost, tf, gap, margin_a;
  };
  std::vector<Step> steps;
  clock = std::chrono::steady_clock::now();
  const statlin::ContinuePathSummary continued =
      statlin::continue_path(path, [&](const statlin::PathStep& step, double) {
        if (!step.accepted || step.point == nullptr) return;
        const statlin::DirectSolution& ds = step.point->solution;
        const statlin::SolutionChecks checks = statlin::check_solution(step.point->ocp, ds);
        steps.push_back(
            {step.value, ds.cost.total, ds.tf, checks.max_state_gap, chance_margins(ds)[0]});
      });
  const double continue_s = seconds_since(clock);
  std::cout << "continuation: sigma_scale " << fmt(path.from) << " -> " << fmt(path.to) << ", "
            << continued.result.accepted << " accepted / " << continued.result.rejected
            << " rejected steps (" << fmt(continue_s) << " s)\n";
  nlohmann::json rows = nlohmann::json::array();
  for (const Step& r : steps) {
    std::cout << "  sigma_scale " << fmt(r.value) << ": tf " << fmt(r.tf) << " s, cost "
              << fmt(r.cost) << ", re-integration gap " << fmt(r.gap) << ", margin A "
              << fmt(r.margin_a) << " m\n";
    rows.push_back(
        {{"sigma_scale", r.value}, {"tf", r.tf}, {"cost", r.cost}, {"max_state_gap", r.gap}});
  }
  summary["continuation"] = {{"completed", continued.result.completed},
                             {"reason", continued.result.reason},
                             {"accepted", continued.result.accepted},
                             {"rejected", continued.result.rejected},
                             {"wall_s", continue_s},
                             {"steps", rows}};
  save();
  require(continued.result.completed, "the continuation stopped before sigma_scale " +
                                          fmt(path.to) + ": " + continued.result.reason);
  require(steps.size() >= 2 && std::abs(steps.back().value - path.to) < 1e-9,
          "the continuation's last accepted step is not at sigma_scale " + fmt(path.to));
  for (std::size_t k = 0; k < steps.size(); ++k) {
    require(std::isfinite(steps[k].gap) && steps[k].gap < 1e-2,
            "continuation step at sigma_scale " + fmt(steps[k].value) +
                " does not re-integrate (gap " + fmt(steps[k].gap) + ")");
    if (k > 0)
      require(steps[k].cost >= steps[k - 1].cost - 1e-6 * std::abs(steps[k - 1].cost),
              "the cost decreases with the noise between sigma_scale " + fmt(steps[k - 1].value) +
                  " and " + fmt(steps[k].value));
  }
  std::cout << "all checks passed; files in " << args.out.string() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const statlin::InputError& e) {
    std::cerr << "dubins_obstacles: " << e.what() << "\n";
    return 2;
  } catch (const CheckFailed& e) {
    std::cerr << "dubins_obstacles: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "dubins_obstacles: " << e.what() << "\n";
    return 1;
  }
}
