#pragma once
// f(e, t) for e in [0, n) on `threads` threads, in contiguous chunks; t is the
// chunk's thread index in [0, threads), for per-thread scratch (an integrator).
// Each f(e, t) must write only its own item's results, which the caller
// assembles in item order afterwards: then the numbers are the same bits for
// any thread count. An exception is rethrown from the lowest chunk that threw.
#include <algorithm>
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
  const int chunk = (n + threads - 1) / threads;
  std::vector<std::exception_ptr> errors(threads);
  auto run = [&](int t) {
    try {
      for (int e = t * chunk; e < std::min(n, (t + 1) * chunk); ++e) f(e, t);
    } catch (...) {
      errors[t] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
  run(0);
  for (auto& th : pool) th.join();
  for (const auto& error : errors)
    if (error) std::rethrow_exception(error);
}

}  // namespace statlin
