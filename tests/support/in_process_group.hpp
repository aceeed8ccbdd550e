#pragma once
// A ProcessGroup of K members that are threads of this process (tests of the
// library's multi-process code without MPI).
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <vector>

#include "montecarlo/process_group.hpp"

namespace statlin::testing {

// K processes as K threads of this one: ProcessGroup's collectives on a shared
// board, each a barrier of all K, and its shared counter an atomic.
class InProcessGroup {
 public:
  explicit InProcessGroup(int size) : size_(size), slots_(size) {}

  statlin::ProcessGroup member(int rank) {
    statlin::ProcessGroup g;
    g.rank = rank;
    g.size = size_;
    g.all_gather = [this, rank](const std::vector<char>& mine) { return exchange(rank, mine); };
    g.agree = [this, rank](int status) {
      std::vector<char> mine(sizeof status);
      std::memcpy(mine.data(), &status, sizeof status);
      statlin::GroupOutcome outcome;
      const auto all = exchange(rank, mine);
      for (int r = 0; r < size_; ++r) {
        int s = 0;
        std::memcpy(&s, all[r].data(), sizeof s);
        outcome.status = std::max(outcome.status, s);
        if (s != 0 && outcome.first_rank < 0) outcome.first_rank = r;
      }
      return outcome;
    };
    g.next_ticket = [this] { return tickets_++; };
    return g;
  }

 private:
  std::vector<std::vector<char>> exchange(int rank, const std::vector<char>& mine) {
    std::unique_lock<std::mutex> lock(mutex_);
    const long round = round_;
    slots_[rank] = mine;
    if (++arrived_ == size_) {
      everything_ = slots_;
      arrived_ = 0;
      ++round_;
      changed_.notify_all();
    } else {
      changed_.wait(lock, [&] { return round_ != round; });
    }
    return everything_;
  }

  int size_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::vector<char>> slots_, everything_;
  int arrived_ = 0;
  long round_ = 0;
  std::atomic<long long> tickets_{0};
};

}  // namespace statlin::testing
