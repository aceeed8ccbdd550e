#pragma once
// The program's processes: this one alone, or the ranks of an MPI job when an
// MPI launcher (mpirun, mpiexec, srun) started the program. MPI is initialised
// here and only here, and only under a launcher: started directly, the program
// is one process and never calls MPI. Built without MPI (STATLIN_MPI off), the
// program is always one process.
#include <memory>

#include "montecarlo/process_group.hpp"

namespace statlin::cli {

class ProcessSession {
 public:
  ProcessSession(int& argc, char**& argv);
  ~ProcessSession();  // finalises MPI if this session initialised it
  ProcessSession(const ProcessSession&) = delete;
  ProcessSession& operator=(const ProcessSession&) = delete;

  const ProcessGroup& group() const { return group_; }

 private:
  ProcessGroup group_;
  bool mpi_ = false;
  // What MPI hands out and takes back at the end (the window of
  // group_.next_ticket), defined beside the MPI code so that this header has none.
  struct MpiState;
  std::unique_ptr<MpiState> state_;
};

}  // namespace statlin::cli
