#pragma once
#include <string>

namespace statlin {
// The TOML text of problems/configs/<name>.toml, embedded at build time, or
// nullptr when there is no such file.
const char* embedded_config(const std::string& name);
// The same; throws std::logic_error when there is no such file.
std::string default_config(const std::string& problem_name);
}  // namespace statlin
