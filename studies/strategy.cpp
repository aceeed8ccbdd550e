#include "studies/strategy.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>
#include <utility>

#include "core/errors.hpp"
#include "ocp/relaxed_ocp.hpp"
#include "shooting/hamiltonian.hpp"
#include "shooting/maximum_condition.hpp"
#include "studies/solution_files.hpp"

namespace statlin {

namespace {

constexpr std::array<std::pair<Strategy, const char*>, 3> kStrategies = {{
    {Strategy::plain, "plain"},
    {Strategy::refine, "refine"},
    {Strategy::global, "global"},
}};

using Clock = std::chrono::steady_clock;

std::string number(double x) {
  std::ostringstream o;
  o << x;
  return o.str();
}

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

StrategyStage stage_of(const std::string& name, const DirectSolution& s, double wall_s) {
  StrategyStage st;
  st.name = name;
  st.nodes = static_cast<int>(s.s.size());
  st.converged = s.summary.converged;
  st.termination = s.summary.termination;
  st.cost = s.cost.total;
  st.tf = s.tf;
  st.iterations = s.summary.iterations;
  st.wall_s = wall_s;
  st.eval_s = s.summary.function_eval_s;
  st.ipopt_s = s.summary.wall_s - s.summary.function_eval_s;
  return st;
}

// The global strategy's bookkeeping: each stage's options get what is left
// of the wall-time budget, and every stage is recorded.
class Stages {
 public:
  Stages(const SolveOptions& options, StrategySummary& summary)
      : options_(options), summary_(summary), deadline_s_(options.direct.ipopt.max_wall_s) {}

  // The collocation's options on `nodes` uniform nodes, with the rest of the budget.
  DirectOptions on(int nodes) const {
    DirectOptions o = options_.direct;
    o.nodes = nodes;
    o.mesh.clear();
    o.warm_start.reset();
    o.ipopt.max_wall_s = std::max(deadline_s_ - seconds_since(start_), 1e-3);
    return o;
  }
  bool out_of_time() const { return seconds_since(start_) >= deadline_s_; }

  DirectSolution solve(const std::string& name, std::shared_ptr<const Ocp> ocp,
                       const DirectOptions& o, const InitialGuess* guess) {
    const auto t0 = Clock::now();
    DirectSolution s = solve_collocation(std::move(ocp), o, guess);
    summary_.stages.push_back(stage_of(name, s, seconds_since(t0)));
    return s;
  }
  StrategyStage& last() { return summary_.stages.back(); }
  double elapsed() const { return seconds_since(start_); }

 private:
  const SolveOptions& options_;
  StrategySummary& summary_;
  double deadline_s_;
  Clock::time_point start_ = Clock::now();
};

// The relaxed problem of the escape round: the problem's gains bounded by
// `gain_max` where its config has that key.
std::shared_ptr<const RelaxedOcp> relaxed_problem(const ProblemInstance& problem, double gain_max) {
  if (!problem.config.has("gain_max")) return std::make_shared<const RelaxedOcp>(problem.ocp);
  Config c = problem.config;
  std::ostringstream assignment;
  assignment.precision(17);
  assignment << "gain_max=" << gain_max;
  c.apply_override(assignment.str());
  return std::make_shared<const RelaxedOcp>(problem.entry.make(c));
}

// The solution's controls replaced by the maximiser of H where the
// maximisation from them gains more than min_gain (as `pmp --improve`).
// The check runs on the solution as `statlin pmp` reads its file, and the
// start is read back as `solve --init` reads the improved file.
InitialGuess needle_guess(const Ocp& ocp, const Hamiltonian& h, const DirectSolution& s,
                          const GlobalStrategyOptions& g, StrategyStage& record) {
  InitialGuess guess = start_as_read_back(ocp, ocp, s);
  Extremal e;
  e.tf = guess.tf;
  e.s = guess.s;
  e.z = guess.z;
  e.costate = s.costate;
  e.u = guess.u;
  const PontryaginCheck check = check_pontryagin(h, e, g.needle_samples, g.needle_seed);
  const std::vector<int> replaced = replace_by_maximisers(check, g.needle_min_gain, guess.u);
  record.replaced_nodes = static_cast<int>(replaced.size());
  for (const int k : replaced)
    record.largest_gain = std::max(record.largest_gain, check.nodes[k].ascent_gain);
  guess.u = ocp.import_controls(guess.z, ocp.export_controls(guess.z, guess.u));
  return guess;
}

// One escape round from `best`: the relaxed coarse problem, the classical
// coarse one from its dominant control, the fine grid from that. The fine
// solution, or nullopt when a stage did not converge.
std::optional<DirectSolution> escape_round(const std::shared_ptr<const RelaxedOcp>& relaxed_ptr,
                                           const ProblemInstance& problem,
                                           const DirectSolution& best, int round, int coarse_nodes,
                                           int fine_nodes, Stages& stages) {
  const RelaxedOcp& relaxed = *relaxed_ptr;
  const std::string tag = "-" + std::to_string(round);
  DirectOptions ro = stages.on(coarse_nodes);
  ro.scheme = Scheme::trapezoidal_hold;  // a held relaxed law is what chattering realises
  const InitialGuess rstart = relaxed_guess(
      relaxed, start_as_read_back(*problem.ocp, relaxed.original(), best), coarse_nodes);
  const DirectSolution r = stages.solve("relaxed" + tag, relaxed_ptr, ro, &rstart);
  if (!r.summary.converged || stages.out_of_time()) return std::nullopt;
  const InitialGuess dominant = start_as_read_back(relaxed, *problem.ocp, r);
  const DirectSolution coarse =
      stages.solve("escape-coarse" + tag, problem.ocp, stages.on(coarse_nodes), &dominant);
  if (!coarse.summary.converged || stages.out_of_time()) return std::nullopt;
  const InitialGuess from_coarse = start_as_read_back(*problem.ocp, *problem.ocp, coarse);
  DirectSolution fine =
      stages.solve("escape" + tag, problem.ocp, stages.on(fine_nodes), &from_coarse);
  if (!fine.summary.converged) return std::nullopt;
  return fine;
}

Solution global_solve(const ProblemInstance& problem, const SolveOptions& options,
                      const SolveStart& start, const GlobalStrategyOptions& g) {
  Solution out;
  out.strategy = StrategySummary{"global", {}, "", "", 0.0};
  StrategySummary& summary = *out.strategy;
  Stages stages(options, summary);
  const int fine_nodes = options.direct.nodes;
  const InitialGuess* guess = start.guess ? &*start.guess : nullptr;

  // The coarse grid, then the fine one from it.
  DirectSolution best;
  std::string best_name;
  if (g.coarse_nodes >= 3 && g.coarse_nodes < fine_nodes) {
    const DirectSolution coarse =
        stages.solve("coarse", problem.ocp, stages.on(g.coarse_nodes), guess);
    if (!coarse.summary.converged) {
      out.solution = coarse;
      summary.kept = "coarse";
      summary.ended = "the coarse solve did not converge";
      return out;
    }
    const InitialGuess from_coarse = start_as_read_back(*problem.ocp, *problem.ocp, coarse);
    best = stages.solve("fine", problem.ocp, stages.on(fine_nodes), &from_coarse);
  } else {
    best = stages.solve("fine", problem.ocp, stages.on(fine_nodes), guess);
  }
  best_name = "fine";
  auto finish = [&](std::string why) {
    summary.kept = best_name;
    summary.ended = std::move(why);
    summary.wall_s = stages.elapsed();
    out.solution = std::move(best);
    return out;
  };
  if (!best.summary.converged) return finish("the fine solve did not converge");

  // Escape rounds.
  const auto relaxed = relaxed_problem(problem, g.relaxed_gain_max);
  std::string ended = "escape: " + std::to_string(g.escape_rounds) + " rounds";
  for (int round = 1; round <= g.escape_rounds; ++round) {
    if (stages.out_of_time()) return finish("the wall-time limit was reached");
    std::optional<DirectSolution> fine = escape_round(
        relaxed, problem, best, round, std::min(g.coarse_nodes, fine_nodes), fine_nodes, stages);
    if (!fine) {
      ended = "escape round " + std::to_string(round) + ": a stage did not converge";
      break;
    }
    if (fine->cost.total >= best.cost.total) {
      ended = "escape round " + std::to_string(round) + " did not lower the cost";
      break;
    }
    const double gain = (best.cost.total - fine->cost.total) / std::abs(best.cost.total);
    best = std::move(*fine);
    best_name = "escape-" + std::to_string(round);
    if (gain < g.escape_min_gain) {
      ended = "escape round " + std::to_string(round) + " gained less than " +
              number(g.escape_min_gain) + " of the cost";
      break;
    }
  }

  // Needle rounds.
  const Hamiltonian h(problem.ocp);
  for (int round = 1; round <= g.needle_rounds; ++round) {
    if (stages.out_of_time()) return finish("the wall-time limit was reached");
    StrategyStage pmp;
    pmp.name = "needle-" + std::to_string(round);
    const auto t0 = Clock::now();
    const InitialGuess improved = needle_guess(*problem.ocp, h, best, g, pmp);
    if (pmp.replaced_nodes == 0) {
      pmp.wall_s = seconds_since(t0);
      pmp.termination =
          "no node where another maximum of H gains more than " + number(g.needle_min_gain);
      summary.stages.push_back(pmp);
      ended += "; needle round " + std::to_string(round) + ": the maximum condition holds";
      return finish(ended);
    }
    DirectSolution s = stages.solve(pmp.name, problem.ocp, stages.on(fine_nodes), &improved);
    StrategyStage& recorded = stages.last();
    recorded.replaced_nodes = pmp.replaced_nodes;
    recorded.largest_gain = pmp.largest_gain;
    recorded.wall_s = seconds_since(t0);
    if (!s.summary.converged) {
      ended += "; needle round " + std::to_string(round) + " did not converge";
      return finish(ended);
    }
    if (s.cost.total >= best.cost.total - 1e-7 * std::abs(best.cost.total)) {
      ended += "; needle round " + std::to_string(round) + " did not lower the cost";
      return finish(ended);
    }
    best = std::move(s);
    best_name = pmp.name;
  }
  ended += "; needle: " + std::to_string(g.needle_rounds) + " rounds";
  return finish(ended);
}

}  // namespace

std::optional<Strategy> strategy_from_name(const std::string& name) {
  for (const auto& [strategy, text] : kStrategies)
    if (name == text) return strategy;
  return std::nullopt;
}

std::string strategy_name(Strategy strategy) {
  for (const auto& [s, text] : kStrategies)
    if (s == strategy) return text;
  throw std::logic_error("strategy_name: unknown strategy");
}

Strategy configured_strategy(const Config& config) {
  if (!config.has("strategy")) return Strategy::plain;
  const std::string name = config.string("strategy");
  if (const auto s = strategy_from_name(name)) return *s;
  throw InputError("strategy: '" + name + "' is not " + kStrategyNames);
}

Solution solve_with_strategy(const ProblemInstance& problem, Strategy strategy,
                             const SolveOptions& options, const SolveStart& start,
                             const GlobalStrategyOptions& global) {
  if (strategy != Strategy::plain && options.method != Method::direct)
    throw InputError("--strategy " + strategy_name(strategy) + " needs --method direct");
  if (strategy != Strategy::plain && options.relaxed)
    throw InputError("--strategy " + strategy_name(strategy) + " and --relaxed exclude each other");
  if (strategy == Strategy::refine && !options.refinement)
    throw std::logic_error("solve_with_strategy: refine without refinement options");
  if (strategy == Strategy::global) {
    validate(options);
    Solution out = global_solve(problem, options, start, global);
    out.ocp = problem.ocp;
    out.method = Method::direct;
    return out;
  }
  SolveOptions o = options;
  if (strategy == Strategy::plain) o.refinement.reset();
  const auto t0 = Clock::now();
  Solution out = solve(problem.ocp, o, start);
  if (options.method != Method::direct) return out;
  StrategyStage stage =
      stage_of(strategy == Strategy::plain ? "plain" : "refine", out.solution, seconds_since(t0));
  out.strategy = StrategySummary{strategy_name(strategy), {stage}, stage.name, "", stage.wall_s};
  return out;
}

}  // namespace statlin
