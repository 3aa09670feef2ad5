#include "core/rng.h"

#include <cmath>

#include "core/error.h"

namespace retex {

std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

Rng::Rng(std::uint64_t seed) : seed_(seed) {
  std::uint64_t x = seed;
  for (auto& s : s_) {
    x = mix64(x);
    s = x;
  }
}

static inline std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

std::uint64_t Rng::next() {
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

float Rng::uniform() { return static_cast<float>(next() >> 40) * (1.0f / 16777216.0f); }

double Rng::uniformDouble() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }

int Rng::uniformInt(int lo, int hi) {
  RETEX_CHECK(lo <= hi, "Rng::uniformInt: empty range [{}, {}]", lo, hi);
  std::uint64_t span = static_cast<std::uint64_t>(static_cast<std::int64_t>(hi) - lo) + 1;
  // Lemire-style rejection-free enough for spans << 2^64; use 128-bit multiply.
  unsigned __int128 m = static_cast<unsigned __int128>(next()) * span;
  return lo + static_cast<int>(static_cast<std::uint64_t>(m >> 64));
}

float Rng::normal() {
  double u1 = 1.0 - uniformDouble();  // (0, 1]
  double u2 = uniformDouble();
  return static_cast<float>(std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2));
}

Rng Rng::fork(std::uint64_t stream) const { return Rng(mix64(seed_ ^ mix64(stream + 0x1234567ull))); }

}  // namespace retex
