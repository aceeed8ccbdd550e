#pragma once
// Wall time for the summaries every solver records (steady: never goes back).
#include <chrono>

namespace statlin {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace statlin
