// The program's processes on MPI_COMM_WORLD.
#include <mpi.h>

#include <climits>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "cli/process_session.hpp"

namespace statlin::cli {

namespace {

// The variables the launchers set in each process they start: Open MPI's
// mpirun, PMIx (Open MPI's mpirun, srun --mpi=pmix) and PMI (MPICH's Hydra,
// srun --mpi=pmi2).
bool started_by_an_mpi_launcher() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
    if (std::getenv(name) != nullptr) return true;
  return false;
}

std::vector<std::vector<char>> all_gather(const std::vector<char>& mine, int size) {
  long long count = static_cast<long long>(mine.size());
  std::vector<long long> counts(size);
  MPI_Allgather(&count, 1, MPI_LONG_LONG, counts.data(), 1, MPI_LONG_LONG, MPI_COMM_WORLD);
  std::vector<int> bytes(size), offsets(size);
  long long total = 0;
  for (int r = 0; r < size; ++r) {
    offsets[r] = static_cast<int>(total);
    bytes[r] = static_cast<int>(counts[r]);
    total += counts[r];
  }
  // The same total on every process, so every process throws here or none.
  if (total > INT_MAX)
    throw std::runtime_error(
        "the processes' Monte Carlo results exceed 2 GiB in one exchange (fewer samples or "
        "--paths)");
  std::vector<char> everything(static_cast<std::size_t>(total));
  MPI_Allgatherv(mine.data(), static_cast<int>(count), MPI_BYTE, everything.data(), bytes.data(),
                 offsets.data(), MPI_BYTE, MPI_COMM_WORLD);
  std::vector<std::vector<char>> by_rank(size);
  for (int r = 0; r < size; ++r)
    by_rank[r].assign(everything.begin() + offsets[r], everything.begin() + offsets[r] + bytes[r]);
  return by_rank;
}

// One reduction: the largest status, and (as size - rank, 0 for a zero
// status) the lowest rank with a nonzero one.
GroupOutcome agree(int status, int rank, int size) {
  int mine[2] = {status, status != 0 ? size - rank : 0}, all[2] = {0, 0};
  MPI_Allreduce(mine, all, 2, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return GroupOutcome{all[0], all[1] > 0 ? size - all[1] : -1};
}

}  // namespace

struct ProcessSession::MpiState {
  MPI_Win window = MPI_WIN_NULL;
};

ProcessSession::ProcessSession(int& argc, char**& argv) {
  if (!started_by_an_mpi_launcher()) return;
  // Only the main thread calls MPI; the Monte Carlo's threads do not.
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  mpi_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &group_.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &group_.size);
  // A stub MPI_Comm_rank (see CMakeLists.txt) would make every process rank 0.
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"})
    if (const char* launched = std::getenv(name))
      if (std::atoi(launched) != group_.rank)
        throw std::runtime_error(std::string("MPI_Comm_rank says ") + std::to_string(group_.rank) +
                                 " but the launcher set " + name + "=" + launched +
                                 ": not the MPI library the launcher runs");
  const int size = group_.size, rank = group_.rank;
  group_.all_gather = [size](const std::vector<char>& mine) { return all_gather(mine, size); };
  group_.agree = [rank, size](int status) { return agree(status, rank, size); };
  // The shared counter: one long long in a window on rank 0, taken by
  // MPI_Fetch_and_op (atomic among the processes) under a passive-target lock,
  // so that rank 0 need not be in MPI while another takes a ticket (on one
  // node Open MPI's osc/sm is plain shared memory; across nodes the RDMA
  // components do it in the network).
  state_ = std::make_unique<MpiState>();
  long long* counter = nullptr;
  MPI_Win_allocate(rank == 0 ? static_cast<MPI_Aint>(sizeof(long long)) : 0, sizeof(long long),
                   MPI_INFO_NULL, MPI_COMM_WORLD, &counter, &state_->window);
  if (rank == 0) {
    MPI_Win_lock(MPI_LOCK_EXCLUSIVE, 0, 0, state_->window);
    *counter = 0;
    MPI_Win_unlock(0, state_->window);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  MPI_Win window = state_->window;
  group_.next_ticket = [window] {
    const long long one = 1;
    long long ticket = 0;
    MPI_Win_lock(MPI_LOCK_SHARED, 0, 0, window);
    MPI_Fetch_and_op(&one, &ticket, MPI_LONG_LONG, 0, 0, MPI_SUM, window);
    MPI_Win_unlock(0, window);
    return ticket;
  };
}

ProcessSession::~ProcessSession() {
  if (!mpi_) return;
  if (state_ && state_->window != MPI_WIN_NULL) MPI_Win_free(&state_->window);
  MPI_Finalize();
}

}  // namespace statlin::cli
