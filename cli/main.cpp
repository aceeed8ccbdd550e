// statlin: robust motion planning by statistical linearization.
// Exit codes: 0 success, 1 a solver or integrator failed, 2 bad input, 3 an
// output file could not be written, 128 + the signal (130 SIGINT, 143
// SIGTERM) when a signal stopped the command (cli/interrupt.hpp).
//
// Under an MPI launcher every process runs the same command (only `mc` and
// `simulate`, which share their Monte Carlo blocks, and `sweep`, which shares
// its points); rank 0 prints.
// Every process ends by agreeing on the exit status with the others: all exit
// with the largest status, and only the lowest failing rank prints its error,
// so that bad input, refused on every process, prints one line.
#include <csignal>
#include <iostream>
#include <string>

#include "cli/commands.hpp"
#include "cli/interrupt.hpp"
#include "cli/process_session.hpp"
#include "core/errors.hpp"

int main(int argc, char** argv) {
  statlin::cli::ProcessSession session(argc, argv);
  statlin::cli::install_interrupt_handlers();
  const statlin::ProcessGroup& group = session.group();
  CLI::App app{"statlin: robust motion planning by statistical linearization"};
  app.require_subcommand(1);
  auto problems = statlin::cli::add_problems_command(app);
  auto simulate = statlin::cli::add_simulate_command(app, group);
  auto solve = statlin::cli::add_solve_command(app);
  auto mc = statlin::cli::add_mc_command(app, group);
  auto accessibility = statlin::cli::add_accessibility_command(app);
  auto continuation = statlin::cli::add_continue_command(app);
  auto compare = statlin::cli::add_compare_command(app);
  auto pmp = statlin::cli::add_pmp_command(app);
  auto sweep = statlin::cli::add_sweep_command(app, group);
  int code = 2;
  std::string error;  // the one line this process prints if it fails
  try {
    app.parse(argc, argv);
    if (group.size > 1 && !app.got_subcommand("mc") && !app.got_subcommand("simulate") &&
        !app.got_subcommand("sweep"))
      throw statlin::InputError("only `mc`, `simulate` and `sweep` run on several processes (" +
                                std::to_string(group.size) + " here)");
    if (app.got_subcommand("problems")) code = problems();
    if (app.got_subcommand("simulate")) code = simulate();
    if (app.got_subcommand("solve")) code = solve();
    if (app.got_subcommand("mc")) code = mc();
    if (app.got_subcommand("accessibility")) code = accessibility();
    if (app.got_subcommand("continue")) code = continuation();
    if (app.got_subcommand("compare")) code = compare();
    if (app.got_subcommand("pmp")) code = pmp();
    if (app.got_subcommand("sweep")) code = sweep();
    // A command without stop checks (compare, pmp, single shooting) ran to
    // its end: its files are whole, but the signal is still reported.
    if (const int sig = statlin::cli::interrupt_signal(); sig != 0) {
      error = "interrupted by " + statlin::cli::signal_name(sig) +
              " after the command's last stop check; the files it wrote are complete";
      code = 128 + sig;
    }
  } catch (const CLI::CallForHelp& e) {
    code = group.rank == 0 ? app.exit(e) : 0;
  } catch (const CLI::CallForAllHelp& e) {
    code = group.rank == 0 ? app.exit(e) : 0;
  } catch (const CLI::ParseError& e) {
    error = e.what(), code = 2;
  } catch (const statlin::GroupFailed& e) {
    return e.status;  // the process that failed reports
  } catch (const statlin::Interrupted& e) {
    const int sig = statlin::cli::interrupt_signal();
    error = "interrupted by " + statlin::cli::signal_name(sig) + ": " + e.what();
    code = 128 + (sig != 0 ? sig : SIGINT);
  } catch (const statlin::OutputError& e) {
    error = e.what(), code = 3;
  } catch (const statlin::InputError& e) {
    error = e.what(), code = 2;
  } catch (const statlin::SolverError& e) {
    error = e.what(), code = 1;
  } catch (const std::exception& e) {
    error = std::string("internal error: ") + e.what(), code = 1;
  }
  if (group.size > 1) {
    const statlin::GroupOutcome outcome = group.agree(code);
    if (outcome.first_rank != group.rank) error.clear();
    code = outcome.status;
  }
  if (!error.empty()) std::cerr << "statlin: " << error << "\n";
  return code;
}
