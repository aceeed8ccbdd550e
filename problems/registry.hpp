#pragma once
// The built-in problems (a Crocoddyl-style factory: every registered problem
// gets the whole derivative and consistency test suite for free).
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "diagnostics/accessibility.hpp"
#include "ocp/ocp.hpp"

namespace statlin {

struct ProblemEntry {
  std::string name;
  std::string summary;
  std::string default_config;            // TOML text (problems/configs/<name>.toml)
  std::vector<std::string> continuable;  // scalar keys the continuation driver may follow
  std::function<std::shared_ptr<const Ocp>(const Config&)> make;
  // The family {f(., u)} and its sampling for `statlin accessibility`: the
  // runtime Ocp exposes only doubles, the test needs f with nested Jets.
  std::function<AccessibilityProblem(const Config&)> accessibility;
};

std::vector<ProblemEntry> problem_registry();

// Throws InputError listing the known names.
ProblemEntry find_problem(const std::string& name);

struct ProblemInstance {
  ProblemEntry entry;
  Config config;  // effective values after the file and the overrides
  std::shared_ptr<const Ocp> ocp;
};

// CONFIG as the CLI takes it: a built-in problem's name or a TOML file whose
// `problem` key names one; then `--set key=value` overrides, in order.
ProblemInstance load_problem(const std::string& config_argument,
                             const std::vector<std::string>& overrides);

// The same from TOML text (e.g. the effective config stored in a solution.json).
ProblemInstance load_problem_from_toml(const std::string& text, const std::string& source,
                                       const std::vector<std::string>& overrides = {});

// The same problem with the solver's control parametrisation equal to the
// exported one (docs/file-formats.md), for integrating the SL under a control that
// comes from a file: a control CSV or a solution.json.
ProblemInstance in_exported_form(const ProblemInstance& instance);

}  // namespace statlin
