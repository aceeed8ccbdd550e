#pragma once
// Every method on one problem, side by side: collocation first (cold), then
// multiple shooting and the indirect method started from it, as a researcher
// would run them; each compared with the collocation's tf, cost and mean.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "problems/registry.hpp"
#include "studies/solve.hpp"

namespace statlin {

struct CompareOptions {
  // The methods after the collocation (which always runs first); `direct` in
  // the list is the collocation itself.
  std::vector<Method> methods{Method::direct, Method::multiple_shooting, Method::indirect};
  int nodes = 150;  // collocation nodes
  Scheme scheme = Scheme::trapezoidal;
  int intervals = 40;         // multiple shooting
  int arcs = 1;               // indirect
  int threads = 1;            // every method's; the same numbers for any count
  double max_wall_s = 600.0;  // each method's
};

struct CompareRow {
  Method method = Method::direct;
  Solution solution;
  double mean_gap_direct = 0.0;  // mean_gap against the collocation; NaN without a trajectory
};

struct CompareSummary {
  std::vector<CompareRow> rows;      // the collocation first
  std::vector<std::string> skipped;  // methods not run, and why
  bool all_converged() const;
};

// InputError naming the option that is out of range.
void validate(const CompareOptions& options);

// Solves in memory; write_compare_files writes the results.
CompareSummary compare(std::shared_ptr<const Ocp> ocp, const CompareOptions& options);

// The largest gap between two solutions' mean trajectories on 201 common
// normalised times, relative to max(1, |m|) per component.
double mean_gap(const Ocp& ocp, const DirectSolution& a, const DirectSolution& b);

// DIR/<method>/ (each method's solution files), DIR/compare.csv and
// DIR/compare.json; returns compare.json's content.
nlohmann::json write_compare_files(const std::filesystem::path& dir, const ProblemInstance& problem,
                                   const CompareOptions& options, const CompareSummary& summary);

}  // namespace statlin
