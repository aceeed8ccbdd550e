#include "problems/registry.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "core/errors.hpp"
#include "problems/default_configs.hpp"

namespace statlin {

namespace registry_detail {
// Defined in the translation unit CMake generates from every header of
// problems/ (built_in_problems.cpp.in): calling it keeps that unit, and with
// it the built-in problems' registrations, in any program that uses the
// registry, although the library is static.
int built_in_problem_headers();

std::string built_in_config(const std::string& name) {
  const char* text = embedded_config(name);
  return text == nullptr ? std::string() : std::string(text);
}
}  // namespace registry_detail

namespace {

// The registrations of this program. Process-wide by necessity: problems
// register themselves while the program starts, before any configuration
// exists to carry them. Filled once at start-up, read afterwards.
struct Registrations {
  std::mutex mutex;
  std::map<std::string, ProblemEntry> by_name;
  // The entries checked (checked_entry), by name: every lookup reads them, and
  // checking parses every default config, so it is done once per registration.
  std::vector<ProblemEntry> checked;
  bool checked_current = false;
};
Registrations& registrations() {
  static Registrations r;
  return r;
}

}  // namespace

void register_problem(ProblemEntry entry) {
  if (entry.name.empty()) throw std::logic_error("statlin: a problem needs a name");
  Registrations& r = registrations();
  const std::lock_guard<std::mutex> lock(r.mutex);
  const auto it = r.by_name.find(entry.name);
  if (it != r.by_name.end()) {
    const bool same = it->second.model_type != nullptr && entry.model_type != nullptr &&
                      *it->second.model_type == *entry.model_type;
    if (same) return;
    throw std::logic_error("statlin: two different models are registered as problem '" +
                           entry.name + "'");
  }
  r.by_name.emplace(entry.name, std::move(entry));
  r.checked_current = false;
}

ProblemEntry checked_entry(ProblemEntry entry) {
  const std::string source = "the default config of problem '" + entry.name + "'";
  if (entry.default_config.empty())
    throw InputError(source + " is empty: a built-in problem's is problems/configs/" + entry.name +
                     ".toml; a problem registered from outside passes its TOML text");
  const Config c = Config::from_toml(entry.default_config, source);
  if (!c.has("problem") || c.string("problem") != entry.name)
    throw InputError(source + " needs the key problem = \"" + entry.name + "\"");
  if (!c.has("nodes"))
    throw InputError(source +
                     " needs the key 'nodes' (the grid nodes of the direct methods, e.g. "
                     "nodes = 50)");
  (void)c.integer("nodes");
  entry.continuable = tagged_keys(entry.default_config, "continuable");
  for (const auto& k : entry.continuable) {
    if (!c.has(k)) throw InputError(source + ": tagged key '" + k + "' is not a config key");
    try {
      (void)c.number(k);
    } catch (const InputError&) {
      throw InputError(source + ": key '" + k +
                       "' is tagged continuable but is not a number (only scalars are continued)");
    }
  }
  if (!entry.make || !entry.accessibility)
    throw std::logic_error("statlin: problem '" + entry.name + "' has no model");
  return entry;
}

std::vector<ProblemEntry> problem_registry() {
  (void)registry_detail::built_in_problem_headers();
  Registrations& r = registrations();
  const std::lock_guard<std::mutex> lock(r.mutex);
  if (!r.checked_current) {
    // A bad entry throws here, and again at the next lookup.
    std::vector<ProblemEntry> entries;
    for (const auto& [name, e] : r.by_name) entries.push_back(checked_entry(e));
    r.checked = std::move(entries);
    r.checked_current = true;
  }
  return r.checked;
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
  return registry_detail::built_in_config(name);
}
}  // namespace

ProblemInstance load_problem(const std::string& config_argument,
                             const std::vector<std::string>& overrides) {
  if (const std::string text = named_config(config_argument); !text.empty())
    return load_problem_from_toml(text, config_argument, overrides);
  std::string name = config_argument;
  std::string file_text;
  const bool looks_like_path =
      config_argument.find('/') != std::string::npos ||
      (config_argument.size() > 5 && config_argument.substr(config_argument.size() - 5) == ".toml");
  const auto entries = problem_registry();
  const bool registered = std::any_of(entries.begin(), entries.end(), [&](const ProblemEntry& e) {
    return e.name == config_argument;
  });
  const bool is_file = looks_like_path || (!registered && std::filesystem::exists(config_argument));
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
  const std::string& setting = instance.entry.exported_form_setting;
  const std::string key = setting.substr(0, setting.find('='));
  if (setting.empty() || !instance.config.has(key)) return instance;
  Config config = instance.config;
  config.apply_override(setting);
  if (config.to_json() == instance.config.to_json()) return instance;
  auto ocp = instance.entry.make(config);
  return {instance.entry, std::move(config), std::move(ocp)};
}

}  // namespace statlin
