#pragma once
// Deterministic random numbers: the same --seed gives the same results on every
// platform (no std:: distributions, whose output is implementation-defined).
#include <cstdint>

namespace retex {

// xoshiro256** seeded through splitmix64.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0);
  std::uint64_t next();                 // 64 random bits
  std::uint32_t nextU32() { return static_cast<std::uint32_t>(next() >> 32); }
  float uniform();                      // [0, 1), 24-bit resolution
  double uniformDouble();               // [0, 1), 53-bit resolution
  int uniformInt(int lo, int hi);       // [lo, hi], inclusive; requires lo <= hi
  float normal();                       // standard normal (Box-Muller)
  // An independent stream derived from this one's seed and `stream` (for per-item / per-level seeds).
  Rng fork(std::uint64_t stream) const;
  std::uint64_t seed() const { return seed_; }

 private:
  std::uint64_t seed_;
  std::uint64_t s_[4];
};

// splitmix64 finalizer: a good 64-bit mix, also used to derive kernel seeds.
std::uint64_t mix64(std::uint64_t x);

}  // namespace retex
