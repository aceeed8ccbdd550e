#pragma once
// Problem configuration: a problem's default TOML merged with a user file and
// `--set key=value` overrides. Every key a user gives must exist in the
// defaults and keep its type (integers may stand for floats); lookups that fail
// throw InputError naming the key.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace statlin {

class Config {
 public:
  // `defaults` is TOML text; `source` names it in error messages.
  static Config from_toml(const std::string& defaults, const std::string& source);
  Config(const Config&);
  Config& operator=(const Config&);
  Config(Config&&) noexcept;
  Config& operator=(Config&&) noexcept;
  ~Config();

  // Overrides every key of a TOML file (which must exist in the defaults).
  void merge_file(const std::string& path);
  // Overrides every key of TOML text; `source` names it in error messages.
  void merge_toml(const std::string& text, const std::string& source);
  // "key=value" with a TOML value (bare words are taken as strings).
  void apply_override(const std::string& assignment);

  bool has(const std::string& key) const;
  double number(const std::string& key) const;
  long integer(const std::string& key) const;
  bool boolean(const std::string& key) const;
  std::string string(const std::string& key) const;
  // A numeric array; `size` >= 0 requires exactly that many entries.
  std::vector<double> vector(const std::string& key, int size = -1) const;

  std::vector<std::string> keys() const;
  nlohmann::json to_json() const;
  std::string to_toml() const;

 private:
  struct Impl;
  explicit Config(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The keys of TOML text whose line's comment begins with the word `tag`
// (`sigma_scale = 1.0  # continuable: scales the noise`), in file order: the
// way a problem's defaults mark the keys the continuation driver may follow.
std::vector<std::string> tagged_keys(const std::string& toml_text, const std::string& tag);

}  // namespace statlin
