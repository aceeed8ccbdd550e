// solution.json as the commands read it (io/solution_file.hpp: read_solution):
// solve --init (start_guess, indirect_guess), mc (its problem from the stored
// config_toml, the dimensions, exported_law) and pmp (the costate on the
// nodes). Input: the file. What is read has consistent shapes: N >= 2 nodes,
// knots from 0 to 1, a positive tf, as many state and control columns as
// nodes; every later step either refuses with a one-line InputError or
// returns.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.hpp"
#include "io/solution_file.hpp"
#include "problems/registry.hpp"
#include "solution/solution.hpp"
#include "studies/solution_files.hpp"

using namespace statlin;

namespace {

void check_shapes(const StoredSolution& s) {
  const auto N = static_cast<Eigen::Index>(s.guess.s.size());
  fuzz::require(N >= 2, "solution: fewer than two nodes");
  fuzz::require(s.tf > 0, "solution: tf not positive");
  fuzz::require(s.guess.z.cols() == N && s.guess.u.cols() == N, "solution: columns != nodes");
  fuzz::require(s.guess.s.front() == 0.0 && s.guess.s.back() == 1.0, "solution: knots not 0..1");
  fuzz::require(s.costate.size() == 0 || s.costate.cols() == N, "solution: costate columns");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = fuzz::write_scratch("solution.json", data, size);
  fuzz::expect_read_or_refusal([&] {
    const StoredSolution stored = read_solution(path);
    check_shapes(stored);
    const ProblemInstance problem = load_problem_from_toml(stored.config_toml, path);
    const Ocp& ocp = *problem.ocp;
    // solve --init
    fuzz::expect_read_or_refusal([&] {
      const InitialGuess guess = start_guess(stored, problem.entry.name, ocp, path);
      (void)indirect_guess(stored, guess.u, path, 1);
    });
    // mc: the law it samples
    fuzz::expect_read_or_refusal([&] {
      if (stored.relaxed) return;
      const ProblemInstance exported = in_exported_form(problem);
      if (stored.law.nu() != exported.ocp->nu() || stored.guess.z.rows() != ocp.nz()) return;
      const ControlLaw law = exported_law(ocp, stored);
      law.validate();
    });
    // pmp: the costate it checks
    fuzz::expect_read_or_refusal([&] {
      if (stored.costate.cols() != static_cast<Eigen::Index>(stored.guess.s.size()) ||
          stored.costate.rows() != ocp.nz() || stored.guess.z.rows() != ocp.nz() ||
          stored.guess.u.rows() != ocp.nu())
        return;
      (void)ocp.import_controls(stored.guess.z, stored.guess.u);
    });
  });
  return 0;
}
