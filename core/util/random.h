// Deterministic random numbers. The same seed gives the same stream on every platform and
// standard library (std::*_distribution is implementation-defined, so it is not used).
#pragma once

#include <cstdint>

namespace handkin {

// splitmix64 of (seed, stream): independent seeds for parallel work items, so results do
// not depend on how work is scheduled.
uint64_t MixSeed(uint64_t seed, uint64_t stream);

// xoshiro256** (Blackman & Vigna), seeded through splitmix64.
class Rng {
 public:
  explicit Rng(uint64_t seed);

  uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform();
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n); n > 0.
  uint64_t UniformInt(uint64_t n);
  // Standard normal (Box-Muller, both values used).
  double Normal();
  double Normal(double mean, double sigma) { return mean + sigma * Normal(); }
  bool Bernoulli(double p) { return Uniform() < p; }

 private:
  uint64_t s_[4];
  double spare_normal_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace handkin
