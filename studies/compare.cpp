#include "studies/compare.hpp"

#include <algorithm>
#include <cmath>

#include "core/errors.hpp"
#include "io/atomic_file.hpp"
#include "io/csv.hpp"
#include "studies/solution_files.hpp"

namespace statlin {

bool CompareSummary::all_converged() const {
  return std::all_of(rows.begin(), rows.end(),
                     [](const CompareRow& r) { return r.solution.converged(); });
}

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

void validate(const CompareOptions& options) {
  for (const Method m : options.methods)
    if (m == Method::single_shooting)
      throw InputError("--methods: 'single-shooting' is not direct, multiple-shooting or indirect");
  if (options.intervals < 2 || options.arcs < 1 || !(options.max_wall_s > 0))
    throw InputError("--intervals must be >= 2, --arcs >= 1 and --max-wall > 0");
  if (options.threads < 1) throw InputError("--threads must be at least 1");
  if (options.nodes < 3) throw InputError("--nodes must be at least 3");
}

CompareSummary compare(std::shared_ptr<const Ocp> ocp, const CompareOptions& options) {
  validate(options);
  SolveOptions direct;
  direct.direct.nodes = options.nodes;
  direct.direct.scheme = options.scheme;
  direct.direct.ipopt.max_wall_s = options.max_wall_s;
  direct.direct.threads = options.threads;
  CompareSummary summary;
  summary.rows.push_back({Method::direct, solve(ocp, direct)});
  const DirectSolution collocation = summary.rows.front().solution.solution;  // rows grow
  for (const Method m : options.methods) {
    if (m == Method::direct) continue;
    if (!collocation.summary.converged) {
      summary.skipped.push_back(method_name(m) +
                                " not run: the direct solution it starts from did not converge");
      continue;
    }
    SolveOptions o;
    o.method = m;
    SolveStart start;
    if (m == Method::multiple_shooting) {
      o.direct.nodes = options.intervals + 1;
      o.direct.ipopt.max_wall_s = options.max_wall_s;
      o.direct.threads = options.threads;
      start.guess = initial_guess_from(collocation);
    } else {
      o.indirect.shooting.arcs = options.arcs;
      o.indirect.newton.max_wall_s = options.max_wall_s;
      o.indirect.shooting.threads = options.threads;
      start.indirect = guess_from_direct(collocation);
      start.origin = "direct (compare)";
    }
    summary.rows.push_back({m, solve(ocp, o, start)});
  }
  for (CompareRow& r : summary.rows) {
    const DirectSolution& s = r.solution.solution;
    r.mean_gap_direct = s.s.size() >= 2 ? mean_gap(*ocp, s, collocation) : std::nan("");
  }
  return summary;
}

nlohmann::json write_compare_files(const std::filesystem::path& dir, const ProblemInstance& problem,
                                   const CompareOptions& options, const CompareSummary& summary) {
  const Ocp& ocp = *problem.ocp;
  const DirectSolution& direct = summary.rows.front().solution.solution;
  std::vector<std::string> header{"converged",    "tf",          "cost",          "fuel",
                                  "terminal_cov", "running_cov", "regularization"};
  for (const auto& s : ocp.data().state_names) header.push_back("std_" + s);
  for (const char* c :
       {"iterations", "wall_s", "tf_minus_direct", "cost_rel_diff_direct", "mean_gap_direct"})
    header.push_back(c);
  std::vector<std::string> labels;
  std::vector<std::vector<double>> table;
  nlohmann::json j;
  j["problem"] = problem.entry.name;
  j["config"] = problem.config.to_json();
  j["threads"] = options.threads;
  j["methods"] = nlohmann::json::array();
  ensure_directory(dir.string());
  for (const auto& r : summary.rows) {
    const std::string name = method_name(r.method);
    const nlohmann::json files = write_solution_files(dir / name, problem, r.solution);
    const DirectSolution& s = r.solution.solution;
    std::vector<double> row{double(s.summary.converged),
                            s.tf,
                            s.cost.total,
                            s.cost.fuel,
                            s.cost.terminal_cov,
                            s.cost.running_cov,
                            s.cost.regularization};
    const auto std_f = files.contains("final_std")
                           ? files.at("final_std").get<std::vector<double>>()
                           : std::vector<double>(ocp.nx(), std::nan(""));
    row.insert(row.end(), std_f.begin(), std_f.end());
    const double dcost = (s.cost.total - direct.cost.total) / std::abs(direct.cost.total);
    row.insert(row.end(), {double(s.summary.iterations), s.summary.wall_s, s.tf - direct.tf, dcost,
                           r.mean_gap_direct});
    labels.push_back(name);
    table.push_back(row);
    j["methods"].push_back({{"method", name},
                            {"converged", s.summary.converged},
                            {"termination", s.summary.termination},
                            {"tf", s.tf},
                            {"cost", files.value("cost", nlohmann::json())},
                            {"final_std", std_f},
                            {"iterations", s.summary.iterations},
                            {"wall_s", s.summary.wall_s},
                            {"tf_minus_direct", s.tf - direct.tf},
                            {"cost_rel_diff_direct", dcost},
                            {"mean_gap_direct", r.mean_gap_direct},
                            {"files", (dir / name).string()}});
  }
  j["methods_run"] = static_cast<int>(summary.rows.size());
  write_file_atomically((dir / "compare.csv").string(),
                        format_csv("method", labels, header, table));
  write_file_atomically((dir / "compare.json").string(), j.dump(2) + "\n");
  return j;
}

}  // namespace statlin
