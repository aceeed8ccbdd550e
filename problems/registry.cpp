#include "problems/registry.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "core/errors.hpp"
#include "ocp/ocp_model.hpp"
#include "problems/accessibility_sampling.hpp"
#include "problems/default_configs.hpp"
#include "problems/double_integrator.hpp"
#include "problems/linear_oscillator.hpp"
#include "problems/powered_descent_feedback.hpp"
#include "problems/powered_descent_open_loop.hpp"

namespace statlin {

namespace {
template <class Model>
std::function<std::shared_ptr<const Ocp>(const Config&)> maker() {
  return [](const Config& config) { return make_ocp(Model(config)); };
}
template <class Model>
std::function<AccessibilityProblem(const Config&)> accessibility_maker() {
  return [](const Config& config) {
    Model model(config);
    AccessibilitySampling sampling = accessibility_sampling(model);
    return AccessibilityProblem{make_field_family(std::move(model)), std::move(sampling)};
  };
}
}  // namespace

std::vector<ProblemEntry> problem_registry() {
  const std::vector<std::string> descent_common = {"sigma_scale", "Q_scale", "P0_scale"};
  auto with = [&](std::vector<std::string> extra) {
    extra.insert(extra.end(), descent_common.begin(), descent_common.end());
    return extra;
  };
  return {
      {"powered_descent_open_loop", "paper Problem 5: open-loop thrust, umin <= |u| <= umax",
       default_config("powered_descent_open_loop"), with({"eps_b"}),
       maker<PoweredDescentOpenLoop>(), accessibility_maker<PoweredDescentOpenLoop>()},
      {"powered_descent_saturated",
       "paper Problem 7: partial feedback nu in R^10 through a smooth saturation (eps)",
       default_config("powered_descent_saturated"), with({"eps", "gain_penalty"}),
       maker<PoweredDescentSaturated>(), accessibility_maker<PoweredDescentSaturated>()},
      {"powered_descent_chance",
       "paper Problem 8: partial feedback nu in R^10 with chance constraints at level p",
       default_config("powered_descent_chance"), with({"p", "barrier", "gain_penalty"}),
       maker<PoweredDescentChance>(), accessibility_maker<PoweredDescentChance>()},
      {"linear_oscillator",
       "damped oscillator with additive noise (SL is exact)",
       default_config("linear_oscillator"),
       {"sigma_scale", "Q_scale", "control_weight"},
       maker<LinearOscillator>(),
       accessibility_maker<LinearOscillator>()},
      {"double_integrator",
       "deterministic OCP x'' = u with a closed-form solution",
       default_config("double_integrator"),
       {"time_weight"},
       maker<DoubleIntegrator>(),
       accessibility_maker<DoubleIntegrator>()},
  };
}

ProblemEntry find_problem(const std::string& name) {
  std::string known;
  for (auto& e : problem_registry()) {
    if (e.name == name) return e;
    known += (known.empty() ? "" : ", ") + e.name;
  }
  throw InputError("unknown problem '" + name + "' (built in: " + known + ")");
}

ProblemInstance load_problem_from_toml(const std::string& text, const std::string& source,
                                       const std::vector<std::string>& overrides) {
  const Config raw = Config::from_toml(text, source);
  if (!raw.has("problem")) throw InputError(source + ": missing config key 'problem'");
  ProblemEntry entry = find_problem(raw.string("problem"));
  Config config = Config::from_toml(entry.default_config, "defaults of " + entry.name);
  config.merge_toml(text, source);
  for (const auto& o : overrides) config.apply_override(o);
  auto ocp = entry.make(config);
  return {std::move(entry), std::move(config), std::move(ocp)};
}

namespace {
// A shipped config that is not a problem's default (problems/configs/
// <name>.toml, e.g. powered_descent_open_loop_as_printed), or empty.
std::string named_config(const std::string& name) {
  for (const auto& e : problem_registry())
    if (e.name == name) return {};
  try {
    return default_config(name);
  } catch (const std::logic_error&) {
    return {};
  }
}
}  // namespace

ProblemInstance load_problem(const std::string& config_argument,
                             const std::vector<std::string>& overrides) {
  if (const std::string text = named_config(config_argument); !text.empty())
    return load_problem_from_toml(text, config_argument, overrides);
  std::string name = config_argument;
  std::string file_text;
  const bool is_file =
      std::filesystem::exists(config_argument) || config_argument.find('/') != std::string::npos ||
      (config_argument.size() > 5 && config_argument.substr(config_argument.size() - 5) == ".toml");
  if (is_file) {
    std::ifstream in(config_argument);
    if (!in) throw InputError(config_argument + ": cannot read config file");
    std::stringstream buf;
    buf << in.rdbuf();
    file_text = buf.str();
    const Config raw = Config::from_toml(file_text, config_argument);
    if (!raw.has("problem")) throw InputError(config_argument + ": missing config key 'problem'");
    name = raw.string("problem");
  }
  ProblemEntry entry = find_problem(name);
  Config config = Config::from_toml(entry.default_config, "defaults of " + name);
  if (is_file) config.merge_toml(file_text, config_argument);
  for (const auto& o : overrides) config.apply_override(o);
  auto ocp = entry.make(config);
  return {std::move(entry), std::move(config), std::move(ocp)};
}

ProblemInstance in_exported_form(const ProblemInstance& instance) {
  if (!instance.config.has("feedback_form") ||
      instance.config.string("feedback_form") == "absolute")
    return instance;
  Config config = instance.config;
  config.apply_override("feedback_form=absolute");
  auto ocp = instance.entry.make(config);
  return {instance.entry, std::move(config), std::move(ocp)};
}

}  // namespace statlin
