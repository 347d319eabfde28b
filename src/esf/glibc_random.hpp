// A re-entrant copy of glibc's rand(): the TYPE_3 additive feedback generator that srand()/rand()
// use (degree 31, separation 3). Stock PCL seeds rand() from the wall clock inside
// ESFEstimation::compute; this generator gives the same numbers from the same seed, but its state
// is an object, so that each call (and each thread) owns one and results are reproducible.
#pragma once

#include <cstdint>

namespace toolsub {

class GlibcRandom {
 public:
  explicit GlibcRandom(std::uint32_t seed) {
    // srandom_r: seed 0 is taken as 1; the state is filled by the Park-Miller minimal standard
    // generator (16807 * x mod 2^31 - 1, computed with Schrage's method as glibc does).
    std::int32_t word = seed == 0 ? 1 : static_cast<std::int32_t>(seed);
    state_[0] = static_cast<std::uint32_t>(word);
    for (int i = 1; i < kDegree; ++i) {
      const std::int32_t hi = word / 127773;
      const std::int32_t lo = word % 127773;
      word = 16807 * lo - 2836 * hi;
      if (word < 0) word += 2147483647;
      state_[i] = static_cast<std::uint32_t>(word);
    }
    front_ = kSeparation;
    rear_ = 0;
    for (int i = 0; i < 10 * kDegree; ++i) next();  // glibc discards the first 310 outputs
  }

  // The next value of rand(): uniform in [0, RAND_MAX = 2^31 - 1].
  int next() {
    const std::uint32_t value = state_[front_] += state_[rear_];
    if (++front_ >= kDegree) front_ = 0;
    if (++rear_ >= kDegree) rear_ = 0;
    return static_cast<int>(value >> 1);
  }

 private:
  static constexpr int kDegree = 31;
  static constexpr int kSeparation = 3;
  std::uint32_t state_[kDegree];
  int front_;
  int rear_;
};

}  // namespace toolsub
