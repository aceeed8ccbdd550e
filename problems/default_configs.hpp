#pragma once
#include <string>

namespace statlin {
// The TOML text of problems/configs/<name>.toml, embedded at build time.
std::string default_config(const std::string& problem_name);
}  // namespace statlin
