// statlin: robust motion planning by statistical linearization.
// Exit codes: 0 success, 1 a solver or integrator failed, 2 bad input.
#include <iostream>

#include "cli/commands.hpp"
#include "core/errors.hpp"

int main(int argc, char** argv) {
  CLI::App app{"statlin: robust motion planning by statistical linearization"};
  app.require_subcommand(1);
  auto problems = statlin::cli::add_problems_command(app);
  auto simulate = statlin::cli::add_simulate_command(app);
  auto solve = statlin::cli::add_solve_command(app);
  auto mc = statlin::cli::add_mc_command(app);
  auto accessibility = statlin::cli::add_accessibility_command(app);
  auto continuation = statlin::cli::add_continue_command(app);
  auto compare = statlin::cli::add_compare_command(app);
  auto pmp = statlin::cli::add_pmp_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "statlin: " << e.what() << "\n";
    return 2;
  }
  try {
    if (app.got_subcommand("problems")) return problems();
    if (app.got_subcommand("simulate")) return simulate();
    if (app.got_subcommand("solve")) return solve();
    if (app.got_subcommand("mc")) return mc();
    if (app.got_subcommand("accessibility")) return accessibility();
    if (app.got_subcommand("continue")) return continuation();
    if (app.got_subcommand("compare")) return compare();
    if (app.got_subcommand("pmp")) return pmp();
  } catch (const statlin::InputError& e) {
    std::cerr << "statlin: " << e.what() << "\n";
    return 2;
  } catch (const statlin::SolverError& e) {
    std::cerr << "statlin: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "statlin: internal error: " << e.what() << "\n";
    return 1;
  }
  return 2;
}
