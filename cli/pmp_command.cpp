// `statlin pmp`: Pontryagin's conditions checked on a stored solution with its
// costate — for a direct solution, whether its multiplier estimates and
// controls are near an extremal (and so whether the indirect method can start
// from it), node by node.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "core/errors.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "io/outputs.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "shooting/maximum_condition.hpp"

namespace statlin::cli {

namespace {

std::string pmp_csv(const PontryaginCheck& r) {
  std::vector<std::vector<double>> rows;
  for (const PontryaginNode& n : r.nodes)
    rows.push_back({n.t, n.H, n.H_scale, n.dH_du, n.lc_max_eigenvalue, n.ascent_gain, n.ascent_step,
                    n.ascent_error.empty() ? 0.0 : 1.0, n.sampled_gap});
  // 12 significant digits: pmp.csv's format.
  return format_csv({"t", "H", "H_scale", "dH_du", "lc_max_eigenvalue", "ascent_gain",
                     "ascent_step", "ascent_failed", "sampled_gap"},
                    rows, 12);
}

// NaN is not JSON: null.
nlohmann::json number(double x) {
  return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json();
}

// The stored solution with its controls replaced, at the nodes where the
// maximisation gained more than `min_gain`, by the maximiser it reached: a
// start for `solve --init` that satisfies the maximum condition there (a
// direct method's weak minimum is stationary node by node, but a needle
// variation towards another maximum of H lowers its cost). The states are not
// re-integrated, so the file is not a solution: `converged` is false and the
// indirect block, whose unknowns no longer belong to it, and the law block,
// whose controls and verdict are the source's, are dropped.
struct Improvement {
  nlohmann::json file;
  int replaced = 0;
  double largest_gain = 0.0;
};

Improvement improved_solution(const std::string& path, const Ocp& ocp, const Extremal& e,
                              const PontryaginCheck& r, double min_gain) {
  std::ifstream in(path);
  Improvement imp{nlohmann::json::parse(in), 0, 0.0};
  Eigen::MatrixXd u = e.u;
  nlohmann::json nodes = nlohmann::json::array();
  for (const int k : replace_by_maximisers(r, min_gain, u)) {
    const PontryaginNode& n = r.nodes[static_cast<std::size_t>(k)];
    nodes.push_back({{"t", n.t}, {"gain", n.ascent_gain}});
    ++imp.replaced;
    imp.largest_gain = std::max(imp.largest_gain, n.ascent_gain);
  }
  const Eigen::MatrixXd exported = ocp.export_controls(e.z, u);
  for (Eigen::Index k = 0; k < exported.cols(); ++k)
    imp.file["u"][static_cast<std::size_t>(k)] = to_json_array(exported.col(k));
  imp.file["converged"] = false;
  imp.file.erase("indirect");
  imp.file.erase("law");
  imp.file["improvement"] = {
      {"source", path},
      {"min_gain", min_gain},
      {"replaced_nodes", nodes},
      {"meaning",
       "controls replaced by the maximiser of H where it gained more than min_gain; states, "
       "cost and checks are the source's: an initial guess for solve --init, not a solution"}};
  return imp;
}

}  // namespace

Action add_pmp_command(CLI::App& app) {
  struct Args {
    std::string solution, out, improve;
    int samples = 1000;
    unsigned seed = 1;
    double improve_gain = 1.0;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "pmp", "check Pontryagin's conditions on a stored solution and its costate, node by node");
  cmd->add_option("solution", a->solution, "solution.json (with `costate`)")->required();
  cmd->add_option("--samples", a->samples, "admissible controls sampled per node");
  cmd->add_option("--seed", a->seed, "seed of the sampled controls");
  cmd->add_option("--out", a->out, "output directory")->required();
  cmd->add_option("--improve", a->improve,
                  "also write this copy of the solution with its controls replaced by the "
                  "maximiser of H where the maximisation gains more than --improve-gain (a start "
                  "for solve --init)");
  cmd->add_option("--improve-gain", a->improve_gain,
                  "smallest gain of H (its units) at which --improve replaces a node's control");
  return [a] {
    if (a->samples < 0) throw InputError("--samples must not be negative");
    if (!(a->improve_gain >= 0.0)) throw InputError("--improve-gain must not be negative");
    const StoredSolution stored = read_solution(a->solution);
    if (stored.relaxed)
      throw InputError(a->solution + ": a relaxed solution; check the original problem's instead");
    const ProblemInstance problem = load_problem_from_toml(stored.config_toml, a->solution);
    const Ocp& ocp = *problem.ocp;
    const int M = static_cast<int>(stored.guess.s.size());
    if (stored.costate.cols() != M || stored.costate.rows() != ocp.nz())
      throw InputError(a->solution + ": no `costate` on the solution's nodes");
    if (stored.guess.z.rows() != ocp.nz() || stored.guess.u.rows() != ocp.nu())
      throw InputError(a->solution + ": state or control dimension differs from its problem");
    Extremal e;
    e.tf = stored.tf;
    e.s = stored.guess.s;
    e.z = stored.guess.z;
    e.costate = stored.costate;
    e.u = ocp.import_controls(stored.guess.z, stored.guess.u);
    const Hamiltonian h(problem.ocp);
    const PontryaginCheck r = check_pontryagin(h, e, a->samples, a->seed);

    nlohmann::json j;
    j["solution"] = a->solution;
    j["problem"] = stored.problem;
    j["nodes"] = M;
    j["H_min"] = r.H_min;
    j["H_max"] = r.H_max;
    j["H_scale"] = r.H_scale;
    j["H_spread"] = r.H_spread;
    j["lc_violations"] = r.lc_violations;
    j["ascent_failures"] = r.ascent_failures;
    j["worst_ascent_gain"] = r.worst_ascent_gain;
    j["worst_ascent_gain_t"] = r.worst_ascent_gain_t;
    j["worst_sampled_gap"] = number(r.worst_sampled_gap > -1e300 ? r.worst_sampled_gap : NAN);
    j["worst_sampled_gap_t"] = r.worst_sampled_gap_t;
    j["nodes_beaten_by_sample"] = r.nodes_beaten_by_sample;
    j["samples_per_node"] = r.samples_per_node;
    j["seed"] = a->seed;
    j["worst_dH_du"] = number(r.worst_dH_du);
    nlohmann::json failures = nlohmann::json::array();
    for (const PontryaginNode& n : r.nodes)
      if (!n.ascent_error.empty()) failures.push_back({{"t", n.t}, {"error", n.ascent_error}});
    j["ascent_errors"] = failures;
    Improvement imp;
    if (!a->improve.empty()) {
      imp = improved_solution(a->solution, ocp, e, r, a->improve_gain);
      j["improved_file"] = a->improve;
      j["improved_nodes"] = imp.replaced;
    }
    ensure_directory(a->out);
    write_file_atomically((std::filesystem::path(a->out) / "pmp.csv").string(), pmp_csv(r));
    write_file_atomically((std::filesystem::path(a->out) / "pmp.json").string(), j.dump(2) + "\n");
    if (!a->improve.empty()) write_file_atomically(a->improve, imp.file.dump(2) + "\n");
    std::printf("H in [%.6g, %.6g] (spread %.3g of the terms' size %.6g); ", r.H_min, r.H_max,
                r.H_spread, r.H_scale);
    std::printf(
        "Legendre-Clebsch violated at %d of %d nodes; maximisation from the node's control "
        "failed at %d, gained up to %.3g (t = %.4g s); worst sampled gap %.3g (t = %.4g s)\n",
        r.lc_violations, M, r.ascent_failures, r.worst_ascent_gain, r.worst_ascent_gain_t,
        r.worst_sampled_gap, r.worst_sampled_gap_t);
    if (!a->improve.empty())
      std::printf("%s: controls replaced at %d of %d nodes (gains above %.3g, up to %.3g)\n",
                  a->improve.c_str(), imp.replaced, M, a->improve_gain, imp.largest_gain);
    return 0;
  };
}

}  // namespace statlin::cli
