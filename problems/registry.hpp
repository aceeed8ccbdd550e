#pragma once
// The problems statlin knows by name, and how a problem joins them.
//
// A problem is a model (model/model_hooks.hpp lists what it provides) and a
// TOML of defaults. It registers itself, once, at the end of its header:
//
//   STATLIN_REGISTER_PROBLEM(NoisyUnicycle, "noisy_unicycle", "one-line summary")
//
// which for a built-in problem takes problems/configs/<name>.toml (embedded
// at build time). A problem defined outside the repository passes its TOML
// itself, with the macro's _WITH_CONFIG form or register_problem<Model>().
// In the defaults, `problem = "<name>"` and `nodes` (the grid of the direct
// methods) are required, and a key whose comment starts with `# continuable`
// is one the continuation driver may follow (`statlin problems` lists them).
//
// Every registered problem gets the generated test suites (derivatives
// against finite differences, the moment system's consistency, the
// integrators) by being in problem_registry().
#include <functional>
#include <memory>
#include <string>
#include <typeinfo>
#include <vector>

#include "config/config.hpp"
#include "diagnostics/accessibility.hpp"
#include "model/model_hooks.hpp"
#include "ocp/ocp.hpp"
#include "ocp/ocp_model.hpp"

namespace statlin {

struct ProblemEntry {
  std::string name;
  std::string summary;
  std::string default_config;            // TOML text (problems/configs/<name>.toml)
  std::vector<std::string> continuable;  // the keys tagged `# continuable` in default_config
  // A `--set` assignment under which the solver's control is the exported one
  // (the model's exported_form_setting), or empty.
  std::string exported_form_setting;
  std::function<std::shared_ptr<const Ocp>(const Config&)> make;
  // The family {f(., u)} and its sampling for `statlin accessibility`: the
  // runtime Ocp exposes only doubles, the test needs f with nested Jets.
  std::function<AccessibilityProblem(const Config&)> accessibility;
  const std::type_info* model_type = nullptr;  // tells a repeated registration from a clash
};

// The entry of Model (its requirements are checked here, at compile time).
// `continuable` is filled by problem_registry() from the TOML.
template <class Model>
ProblemEntry problem_entry(std::string name, std::string summary, std::string default_toml);

// Adds an entry to the problems of this program. Registering the same model
// under the same name again does nothing; another model under a taken name
// throws std::logic_error.
void register_problem(ProblemEntry entry);

template <class Model>
bool register_problem(std::string name, std::string summary, std::string default_toml) {
  register_problem(
      problem_entry<Model>(std::move(name), std::move(summary), std::move(default_toml)));
  return true;
}

// Every registered problem, sorted by name, its defaults checked (see
// checked_entry) and its continuable keys read from them.
std::vector<ProblemEntry> problem_registry();

// The entry with its defaults checked and `continuable` filled: throws
// InputError naming the problem and the key when the TOML does not parse,
// lacks `problem = "<name>"` or `nodes`, or tags a key that is not a number.
ProblemEntry checked_entry(ProblemEntry entry);

// Throws InputError listing the known names.
ProblemEntry find_problem(const std::string& name);

struct ProblemInstance {
  ProblemEntry entry;
  Config config;  // effective values after the file and the overrides
  std::shared_ptr<const Ocp> ocp;
};

// CONFIG as the CLI takes it: a registered problem's name (even where a file of that name
// exists: `./name` is the file), a shipped config of problems/configs/, or a TOML file whose
// `problem` key names one; then `--set key=value` overrides, in order.
ProblemInstance load_problem(const std::string& config_argument,
                             const std::vector<std::string>& overrides);

// The same from TOML text (e.g. the effective config stored in a solution.json).
ProblemInstance load_problem_from_toml(const std::string& text, const std::string& source,
                                       const std::vector<std::string>& overrides = {});

// The same problem with the solver's control parametrisation equal to the
// exported one (docs/file-formats.md; the entry's exported_form_setting applied), for
// integrating the SL under a control that comes from a file: a control CSV or
// a solution.json.
ProblemInstance in_exported_form(const ProblemInstance& instance);

// ---- implementation of the templates --------------------------------------------------------

namespace registry_detail {
template <class Model>
AccessibilitySampling accessibility_sampling_of(const Model& model) {
  if constexpr (hook::has_accessibility_sampling<Model>) {
    return model.accessibility_sampling();
  } else {
    AccessibilitySampling s = default_sampling(model.data());
    s.admissible = admissible_at_initial_mean(model);
    return s;
  }
}
// The default config of a built-in problem, or empty (checked_entry says what is missing).
std::string built_in_config(const std::string& name);
}  // namespace registry_detail

template <class Model>
ProblemEntry problem_entry(std::string name, std::string summary, std::string default_toml) {
  static_assert(std::is_constructible_v<Model, const Config&>,
                "statlin: a registered problem model needs a constructor `explicit Model(const "
                "Config& config)` (it reads its keys from the config)");
  ProblemEntry e;
  e.name = std::move(name);
  e.summary = std::move(summary);
  e.default_config = std::move(default_toml);
  if constexpr (check_model<Model>() && std::is_constructible_v<Model, const Config&>) {
    e.exported_form_setting = hook::exported_form_setting<Model>();
    e.make = [](const Config& config) { return make_ocp(Model(config)); };
    e.accessibility = [](const Config& config) {
      Model model(config);
      AccessibilitySampling sampling = registry_detail::accessibility_sampling_of(model);
      return AccessibilityProblem{make_field_family(std::move(model)), std::move(sampling)};
    };
    e.model_type = &typeid(Model);
  }
  return e;
}

}  // namespace statlin

#define STATLIN_REGISTRY_CONCAT_(a, b) a##b
#define STATLIN_REGISTRY_CONCAT(a, b) STATLIN_REGISTRY_CONCAT_(a, b)

// Registers Model when the program starts, with the TOML text `default_toml`.
// In a header, each translation unit that includes it registers again, which
// is harmless (the same model under the same name).
#define STATLIN_REGISTER_PROBLEM_WITH_CONFIG(Model, name, summary, default_toml)                  \
  namespace {                                                                                     \
  [[maybe_unused]] const bool STATLIN_REGISTRY_CONCAT(statlin_registered_problem_, __COUNTER__) = \
      ::statlin::register_problem<Model>(name, summary, default_toml);                            \
  }                                                                                               \
  static_assert(true, "")

// A built-in problem: its TOML is problems/configs/<name>.toml.
#define STATLIN_REGISTER_PROBLEM(Model, name, summary)       \
  STATLIN_REGISTER_PROBLEM_WITH_CONFIG(Model, name, summary, \
                                       ::statlin::registry_detail::built_in_config(name))
