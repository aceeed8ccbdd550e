// `statlin compare`: every method on one problem, side by side (DESIGN.md §4).
// Direct collocation first (cold); multiple shooting and the indirect method
// start from it, as a researcher would run them. Each method's files go to
// DIR/<method>/; DIR/compare.json and DIR/compare.csv hold the comparison.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/solution_files.hpp"
#include "core/errors.hpp"
#include "direct/collocation.hpp"
#include "direct/multiple_shooting.hpp"
#include "io/atomic_file.hpp"
#include "registry.hpp"
#include "shooting/indirect_solver.hpp"

namespace statlin::cli {

namespace {

// The largest gap between two solutions' mean trajectories on a common grid
// of normalised times, relative to max(1, |m|) per component.
double mean_gap(const Ocp& ocp, const DirectSolution& a, const DirectSolution& b) {
  auto at = [&](const DirectSolution& s, double t) {
    const auto& ss = s.s;
    std::size_t k = 0;
    while (k + 2 < ss.size() && ss[k + 1] < t) ++k;
    const double w = ss[k + 1] > ss[k] ? (t - ss[k]) / (ss[k + 1] - ss[k]) : 0.0;
    return Eigen::VectorXd((1 - w) * s.z.col(k).head(ocp.nx()) + w * s.z.col(k + 1).head(ocp.nx()));
  };
  double gap = 0.0;
  for (int i = 0; i <= 200; ++i) {
    const double t = i / 200.0;
    const Eigen::VectorXd ma = at(a, t), mb = at(b, t);
    for (int j = 0; j < ocp.nx(); ++j)
      gap = std::max(gap, std::abs(ma(j) - mb(j)) / std::max(1.0, std::abs(mb(j))));
  }
  return gap;
}

}  // namespace

Action add_compare_command(CLI::App& app) {
  struct Args {
    std::string config, out;
    std::vector<std::string> methods{"direct", "multiple-shooting", "indirect"}, overrides;
    int nodes = 0, intervals = 40, arcs = 1, threads = 1;
    double max_wall = 600.0;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand("compare", "all methods on one problem, side by side");
  cmd->add_option("config", a->config, "built-in problem name or TOML file")->required();
  cmd->add_option("--methods", a->methods,
                  "any of direct multiple-shooting indirect (direct always runs first)");
  cmd->add_option("--nodes", a->nodes, "collocation nodes (default: the config's `nodes`)");
  cmd->add_option("--intervals", a->intervals, "multiple-shooting intervals");
  cmd->add_option("--arcs", a->arcs, "indirect: shooting arcs");
  cmd->add_option("--max-wall", a->max_wall, "time limit of each method, s");
  cmd->add_option("--threads", a->threads,
                  "threads of each method (collocation: NLP evaluation; multiple shooting: "
                  "intervals; indirect: arcs); the same numbers for any count");
  cmd->add_option("--set", a->overrides, "override a config key: key=value");
  cmd->add_option("--out", a->out, "output directory")->required();
  return [a] {
    const ProblemInstance problem = load_problem(a->config, a->overrides);
    for (const auto& m : a->methods)
      if (m != "direct" && m != "multiple-shooting" && m != "indirect")
        throw InputError("--methods: '" + m + "' is not direct, multiple-shooting or indirect");
    if (a->intervals < 2 || a->arcs < 1 || !(a->max_wall > 0))
      throw InputError("--intervals must be >= 2, --arcs >= 1 and --max-wall > 0");
    if (a->threads < 1) throw InputError("--threads must be at least 1");
    DirectOptions d;
    d.nodes = a->nodes > 0 ? a->nodes : static_cast<int>(problem.config.integer("nodes"));
    if (d.nodes < 3) throw InputError("--nodes must be at least 3");
    d.scheme = collocation_scheme(problem.config, "");
    d.ipopt.max_wall_s = a->max_wall;
    d.threads = a->threads;
    const std::filesystem::path dir(a->out);
    ensure_directory(a->out);

    struct Row {
      std::string method;
      DirectSolution solution;
      nlohmann::json json;
    };
    std::vector<Row> rows;
    const DirectSolution direct = solve_collocation(problem.ocp, d);
    rows.push_back({"direct", direct, write_solution_files(dir / "direct", problem, direct)});
    const InitialGuess guess = initial_guess_from(direct);
    for (const auto& m : a->methods) {
      if (m == "direct") continue;
      if (!direct.summary.converged) {
        std::cerr << "statlin: compare: " << m << " not run: the direct solution it starts "
                  << "from did not converge\n";
        continue;
      }
      if (m == "multiple-shooting") {
        MultipleShootingOptions ms;
        ms.intervals = a->intervals;
        ms.ipopt.max_wall_s = a->max_wall;
        ms.threads = a->threads;
        const DirectSolution sol = solve_multiple_shooting(problem.ocp, ms, &guess);
        rows.push_back({m, sol, write_solution_files(dir / m, problem, sol)});
      } else {
        IndirectOptions io;
        io.shooting.arcs = a->arcs;
        io.newton.max_wall_s = a->max_wall;
        io.shooting.threads = a->threads;
        const IndirectSolution is = solve_indirect(problem.ocp, guess_from_direct(direct), io);
        const DirectSolution sol = as_direct_solution(is);
        const nlohmann::json block = indirect_block(problem.ocp, is, "direct (compare)", a->arcs);
        rows.push_back({m, sol, write_solution_files(dir / m, problem, sol, block)});
      }
    }

    // The comparison, against the direct solution.
    const Ocp& ocp = *problem.ocp;
    std::vector<std::string> header{"converged",    "tf",          "cost",          "fuel",
                                    "terminal_cov", "running_cov", "regularization"};
    for (const auto& s : ocp.data().state_names) header.push_back("std_" + s);
    for (const char* c :
         {"iterations", "wall_s", "tf_minus_direct", "cost_rel_diff_direct", "mean_gap_direct"})
      header.push_back(c);
    std::vector<std::vector<double>> table;
    nlohmann::json j;
    j["problem"] = problem.entry.name;
    j["config"] = problem.config.to_json();
    j["threads"] = a->threads;
    j["methods"] = nlohmann::json::array();
    std::printf("%-18s %-5s %12s %16s %10s %10s %12s\n", "method", "conv", "tf (s)", "cost",
                "iters", "wall (s)", "mean gap");
    bool all = true;
    for (const auto& r : rows) {
      const DirectSolution& s = r.solution;
      const double gap = s.s.size() >= 2 ? mean_gap(ocp, s, direct) : std::nan("");
      std::vector<double> row{double(s.summary.converged),
                              s.tf,
                              s.cost.total,
                              s.cost.fuel,
                              s.cost.terminal_cov,
                              s.cost.running_cov,
                              s.cost.regularization};
      const auto std_f = r.json.contains("final_std")
                             ? r.json.at("final_std").get<std::vector<double>>()
                             : std::vector<double>(ocp.nx(), std::nan(""));
      row.insert(row.end(), std_f.begin(), std_f.end());
      const double dcost = (s.cost.total - direct.cost.total) / std::abs(direct.cost.total);
      row.insert(row.end(),
                 {double(s.summary.iterations), s.summary.wall_s, s.tf - direct.tf, dcost, gap});
      table.push_back(row);
      j["methods"].push_back({{"method", r.method},
                              {"converged", s.summary.converged},
                              {"termination", s.summary.termination},
                              {"tf", s.tf},
                              {"cost", r.json.value("cost", nlohmann::json())},
                              {"final_std", std_f},
                              {"iterations", s.summary.iterations},
                              {"wall_s", s.summary.wall_s},
                              {"tf_minus_direct", s.tf - direct.tf},
                              {"cost_rel_diff_direct", dcost},
                              {"mean_gap_direct", gap},
                              {"files", (dir / r.method).string()}});
      all = all && s.summary.converged;
      std::printf("%-18s %-5s %12.6g %16.10g %10d %10.3g %12.3g\n", r.method.c_str(),
                  s.summary.converged ? "yes" : "no", s.tf, s.cost.total, s.summary.iterations,
                  s.summary.wall_s, gap);
    }
    j["methods_run"] = static_cast<int>(rows.size());
    std::string csv = "method";
    for (const auto& h : header) csv += "," + h;
    csv += "\n";
    for (std::size_t i = 0; i < table.size(); ++i) {
      csv += rows[i].method;
      for (const double v : table[i]) {
        char buf[32];
        std::snprintf(buf, sizeof buf, ",%.17g", v);
        csv += buf;
      }
      csv += "\n";
    }
    write_file_atomically((dir / "compare.csv").string(), csv);
    write_file_atomically((dir / "compare.json").string(), j.dump(2) + "\n");
    if (!all) {
      std::cerr << "statlin: compare: not every method converged; see " << (dir / "compare.json")
                << "\n";
      return 1;
    }
    return 0;
  };
}

}  // namespace statlin::cli
