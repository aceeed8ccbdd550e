#include "cli/interrupt.hpp"

#include <atomic>
#include <csignal>

namespace statlin::cli {

namespace {

std::atomic<bool> stop_flag{false};
std::atomic<int> received{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

extern "C" void on_signal(int sig) {
  int none = 0;
  if (!received.compare_exchange_strong(none, sig)) {
    // The second signal: the user insists. signal() and raise() are
    // async-signal-safe.
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  stop_flag.store(true);
}

}  // namespace

void install_interrupt_handlers() {
  struct sigaction action = {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // a file write in progress completes
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  // Past a file size limit (ulimit -f) a write then fails with EFBIG, which
  // the writer reports naming the file, instead of SIGXFSZ killing the
  // process with a core dump.
  std::signal(SIGXFSZ, SIG_IGN);
}

StopFlag interrupt_flag() {
  return &stop_flag;
}

int interrupt_signal() {
  return received.load();
}

void throw_if_interrupted() {
  if (stop_requested(interrupt_flag())) throw Interrupted("interrupted after the computation");
}

void rethrow_interrupted(const Interrupted& e, const std::string& left) {
  throw Interrupted(std::string(e.what()) + "; " + left);
}

std::string signal_name(int signal) {
  switch (signal) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    default:
      return "signal " + std::to_string(signal);
  }
}

}  // namespace statlin::cli
