#pragma once
// Stateless 32-bit hashes: the C++ side of kernels/common/random.clh. Kernels draw
// random numbers as hash(seed, x, y, draw), so a C++ twin reproduces them exactly.
#include <cstdint>

namespace retex {

// "lowbias32" finalizer (rt_hash in random.clh).
constexpr std::uint32_t hash32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

// Hash of four words (rt_hash4).
constexpr std::uint32_t hash32x4(std::uint32_t seed, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  return hash32(c ^ hash32(b ^ hash32(a ^ hash32(seed))));
}

// Uniform integer in [0, n) from a hash (rt_below): the high word of h * n.
constexpr std::uint32_t hashBelow(std::uint32_t h, std::uint32_t n) {
  return static_cast<std::uint32_t>((static_cast<std::uint64_t>(h) * n) >> 32);
}

}  // namespace retex
