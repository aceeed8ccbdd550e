#pragma once
// Typed errors inside the library; the CLI turns them into a one-line message
// and an exit code (InputError -> 2, SolverError -> 1).
#include <stdexcept>
#include <string>

namespace statlin {

// Bad input the user can fix: a config key, a file, a command-line value.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A numerical method failed (integrator, Newton, NLP); the message says where and why.
struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace statlin
