#pragma once
// f(e, t) for e in [0, n) on `threads` threads; t is the thread's index in
// [0, threads), for per-thread scratch (an integrator). Items are handed out
// in increasing order to whichever thread is free (items of unequal cost, such
// as shooting arcs with and without switches, keep both cores busy). Each
// f(e, t) must write only its own item's results and must not depend on which
// items its thread ran before: then the numbers are the same bits for any
// thread count. The exception of the lowest item that threw is rethrown (every
// lower item was handed out before it and completed), as a serial loop would.
#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace statlin {

template <class F>
void parallel_for(int n, int threads, const F& f) {
  if (threads <= 1 || n < 2 * threads) {
    for (int e = 0; e < n; ++e) f(e, 0);
    return;
  }
  std::atomic<int> next{0};
  std::vector<int> failed_at(threads, n);
  std::vector<std::exception_ptr> errors(threads);
  auto run = [&](int t) {
    for (int e = next++; e < n; e = next++) {
      try {
        f(e, t);
      } catch (...) {
        failed_at[t] = e;
        errors[t] = std::current_exception();
        return;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
  run(0);
  for (auto& th : pool) th.join();
  const auto first = std::min_element(failed_at.begin(), failed_at.end()) - failed_at.begin();
  if (errors[first]) std::rethrow_exception(errors[first]);
}

}  // namespace statlin
