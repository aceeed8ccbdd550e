#pragma once
// The processes that run one Monte Carlo or one sweep together (the ranks of
// an MPI job): two collective operations and a shared counter that the library
// calls and a transport implements (the program's, cli/process_session.hpp, on
// MPI). The default is one process, which exchanges nothing and never calls
// any of them.
//
// Collective means that every process of the group makes the same sequence of
// calls. A process that fails outside a collective (bad input, a failed write)
// joins the other processes' next collective through `agree` with its nonzero
// status, so that none of them waits for it forever: a collective that starts
// with `agree` (run_monte_carlo does) then throws GroupFailed on every process
// that reached it.
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace statlin {

struct GroupOutcome {
  int status = 0;       // the largest status any process passed
  int first_rank = -1;  // the lowest rank that passed a nonzero status; -1 if none did
};

struct ProcessGroup {
  int rank = 0, size = 1;
  // Every process passes its bytes; every process gets every process's bytes, by rank.
  std::function<std::vector<std::vector<char>>(const std::vector<char>&)> all_gather;
  // Every process passes its status (0: fine); every process gets the outcome.
  std::function<GroupOutcome(int status)> agree;
  // Not collective: a counter the processes share, starting at 0 for the
  // program's run; each call returns the next value, never one that any
  // process got before (the sweep's dynamic scheduling: a process that is
  // done with a point takes the next one). Empty: the caller counts alone.
  std::function<long long()> next_ticket;
};

// Thrown where a collective learns that another process failed before it
// (`agree` returned a nonzero status): that process reports its own error,
// this one only ends with `status`.
struct GroupFailed : std::runtime_error {
  int status;
  explicit GroupFailed(int s)
      : std::runtime_error("another process of the group failed (status " + std::to_string(s) +
                           ")"),
        status(s) {}
};

}  // namespace statlin
