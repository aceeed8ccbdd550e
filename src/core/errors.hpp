#pragma once
// Typed errors inside the library; the CLI turns them into a one-line message
// and an exit code (InputError -> 2, SolverError -> 1, OutputError -> 3,
// Interrupted -> 128 + the signal).
#include <atomic>
#include <stdexcept>
#include <string>

namespace statlin {

// The message of an InputError on one line: a control character (a file's
// bytes quoted in the message may hold any) is shown as \xNN.
inline std::string one_line(const std::string& text) {
  static const char* const hex = "0123456789abcdef";
  std::string out;
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u == 0x7f) {
      out += "\\x";
      out += hex[u >> 4];
      out += hex[u & 15];
    } else {
      out += c;
    }
  }
  return out;
}

// Bad input the user can fix: a config key, a file, a command-line value.
// The message is one line (one_line).
struct InputError : std::runtime_error {
  explicit InputError(const std::string& message) : std::runtime_error(one_line(message)) {}
  explicit InputError(const char* message) : InputError(std::string(message)) {}
};

// A numerical method failed (integrator, Newton, NLP); the message says where and why.
struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// An output file could not be written (disk full, a file size limit, no
// permission); the message names the file and the system's reason. The file
// is left as it was before the write (io/atomic_file.hpp).
struct OutputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The caller asked a long computation to stop (its options' `stop` flag was
// set, e.g. by a Ctrl-C handler of the Python module): nothing is returned and
// nothing was written. Not a SolverError, so that no method takes it for a
// failed iterate and tries again.
struct Interrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A stop flag of a long loop's options: null (the default) never stops. The
// caller owns the flag and may set it from another thread or a signal handler
// (a lock-free atomic).
using StopFlag = const std::atomic<bool>*;
inline bool stop_requested(StopFlag stop) {
  return stop != nullptr && stop->load(std::memory_order_relaxed);
}

}  // namespace statlin
