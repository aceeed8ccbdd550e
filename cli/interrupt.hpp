#pragma once
// SIGINT and SIGTERM while a command runs: the handler only records the
// signal in a lock-free atomic (async-signal-safe); the library polls it as
// its StopFlag (core/errors.hpp), stops at its next check and throws
// Interrupted, and main() prints one line and exits with 128 + the signal
// (130 for SIGINT, 143 for SIGTERM). A second signal of either kind takes the
// default action at once (atomic writes still leave no partial file, but a
// temporary `*.tmp.<pid>` may stay). The one global of the handler lives here,
// as in the Python module: the library keeps none.
#include <string>

#include "core/errors.hpp"

namespace statlin::cli {

// Installs the handlers for the process's lifetime (called once, by main()),
// and ignores SIGXFSZ (a write past `ulimit -f` fails with EFBIG instead).
void install_interrupt_handlers();

// The flag the library polls.
StopFlag interrupt_flag();

// The signal received (SIGINT, SIGTERM), 0 when none.
int interrupt_signal();

// Before a command writes its files: Interrupted when a signal came after the
// library's last check (nothing is written then).
void throw_if_interrupted();

// An Interrupted of the library with what the run leaves behind and how to go
// on appended, for main()'s one line.
[[noreturn]] void rethrow_interrupted(const Interrupted& e, const std::string& left);

// "SIGINT", "SIGTERM".
std::string signal_name(int signal);

}  // namespace statlin::cli
