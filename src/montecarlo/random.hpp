#pragma once
// Per-sample random streams: sample i of a run with seed S draws from a
// xoshiro256++ generator whose state is expanded by SplitMix64 from (S, i).
// A sample's numbers therefore depend on nothing but (S, i): the same seed
// gives the same results for any thread count or scheduling.
#include <cmath>
#include <cstdint>

#include "core/lanes.hpp"

namespace statlin {

// The xoshiro256++ state of sample `sample` of a run with seed `seed`: SplitMix64
// from seed ^ (golden ratio * (sample + 1)). SampleStream and LaneStreams both
// start from it, so a lane's stream is the sample's.
inline void sample_stream_state(std::uint64_t seed, std::uint64_t sample, std::uint64_t state[4]) {
  std::uint64_t x = seed ^ (0x9E3779B97F4A7C15ull * (sample + 1));
  for (int i = 0; i < 4; ++i) {
    std::uint64_t z = (x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    state[i] = z ^ (z >> 31);
  }
}

class SampleStream {
 public:
  SampleStream(std::uint64_t seed, std::uint64_t sample) { sample_stream_state(seed, sample, s_); }

  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // Uniform in (0, 1): 53 random bits, never 0 (so log is safe).
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * 0x1.0p-53; }

  // Standard normal by Box–Muller, two at a time.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double a = 6.283185307179586 * uniform();
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// lanes::kWidth sample streams side by side: lane l is the xoshiro256++
// stream of SampleStream(seed, samples[l]) (the same 64-bit words and the same
// uniforms, bit for bit), turned into normals by the same Box–Muller pairing
// (the cosine first, the sine kept for the next draw) with lanes::log and
// lanes::sincos_turns instead of std::log, sin and cos. A lane's normals thus
// depend only on (seed, its sample), not on the other lanes or on its place.
class LaneStreams {
 public:
  LaneStreams(std::uint64_t seed, const std::uint64_t* samples) {
    for (int l = 0; l < lanes::kWidth; ++l) {
      std::uint64_t state[4];
      sample_stream_state(seed, samples[l], state);
      for (int i = 0; i < 4; ++i) s_[i][l] = state[i];
    }
  }

  lanes::VecU next() {
    const lanes::VecU result = rotl(s_[0] + s_[3], 23) + s_[0];
    const lanes::VecU t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // SampleStream::uniform's (v + 0.5) 2^-53 for the 53-bit v = next() >> 11,
  // with v converted exactly in two 32-bit halves (SSE2 has no 64-bit integer
  // to double conversion): the same doubles.
  lanes::Pack uniform() {
    using lanes::from_bits;
    const lanes::VecU v = next() >> 11;
    const lanes::VecD hi = from_bits((v >> 32) | 0x4330000000000000ull) - 0x1p52;
    const lanes::VecD lo = from_bits((v & 0xffffffffull) | 0x4330000000000000ull) - 0x1p52;
    return lanes::Pack((hi * 0x1p32 + lo + 0.5) * 0x1p-53);
  }

  lanes::Pack normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const lanes::Pack r = sqrt(-2.0 * log(uniform()));
    lanes::Pack s, c;
    lanes::sincos_turns(uniform(), s, c);
    spare_ = r * s;
    has_spare_ = true;
    return r * c;
  }

 private:
  static lanes::VecU rotl(lanes::VecU x, int k) { return (x << k) | (x >> (64 - k)); }
  lanes::VecU s_[4];
  lanes::Pack spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace statlin
