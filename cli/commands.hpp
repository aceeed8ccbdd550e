#pragma once
// The statlin subcommands. Each registers its options on the CLI11 app and
// returns the action to run after parsing; the action returns the exit code.
#include <CLI/CLI.hpp>
#include <functional>

#include "montecarlo/process_group.hpp"

namespace statlin::cli {

using Action = std::function<int()>;

Action add_problems_command(CLI::App& app);
// `simulate` and `mc` share their Monte Carlo blocks with the processes of
// `group`; rank 0 prints and writes.
Action add_simulate_command(CLI::App& app, const ProcessGroup& group);
Action add_solve_command(CLI::App& app);
Action add_mc_command(CLI::App& app, const ProcessGroup& group);
Action add_accessibility_command(CLI::App& app);  // src/cli/accessibility_command.cpp
Action add_continue_command(CLI::App& app);       // src/cli/continue_command.cpp
Action add_compare_command(CLI::App& app);        // src/cli/compare_command.cpp
Action add_pmp_command(CLI::App& app);            // src/cli/pmp_command.cpp
// `sweep` shares its points with the processes of `group`; each writes the
// points it ran, rank 0 sweep.json and sweep.csv.
Action add_sweep_command(CLI::App& app, const ProcessGroup& group);  // cli/sweep_command.cpp

}  // namespace statlin::cli
