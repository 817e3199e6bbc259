// Explicit, seeded random number generator: xoshiro256** (Blackman & Vigna 2018) seeded through
// splitmix64. Integer arithmetic only for the state; uniform doubles are exact conversions of
// 53 random bits; normal draws use Marsaglia's polar method with the deterministic log of
// det_math.hpp. So one seed gives bit-identical sequences on x86-64, aarch64 and armhf.
//
// Not thread-safe: one generator per thread/filter. No global state.
#pragma once

#include <cmath>
#include <cstdint>

#include "signloc/math/det_math.hpp"

namespace signloc {

/// splitmix64 step (also usable on its own as a tiny hash/seed expander).
inline std::uint64_t splitmix64(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) noexcept { reseed(seed); }

  /// Restarts the sequence of `seed` (also drops a cached normal).
  void reseed(std::uint64_t seed) noexcept {
    std::uint64_t sm = seed;
    for (std::uint64_t& word : s_) word = splitmix64(sm);
    has_spare_ = false;
    spare_ = 0.0;
  }

  /// 64 random bits.
  std::uint64_t nextU64() noexcept {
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

  /// Uniform in [0, 1): 53 random bits times 2^-53 (exact).
  double uniform01() noexcept {
    return static_cast<double>(nextU64() >> 11) * (1.0 / 9007199254740992.0);
  }
  /// Uniform in (0, 1]: never 0 (safe for logarithms).
  double uniformOpen0() noexcept {
    return static_cast<double>((nextU64() >> 11) + 1) * (1.0 / 9007199254740992.0);
  }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform01(); }
  /// Uniform integer in [0, n), n >= 1 (Lemire's multiply-shift; bias < n / 2^32, negligible
  /// for particle counts).
  std::uint32_t below(std::uint32_t n) noexcept {
    const std::uint64_t r = nextU64() >> 32;
    return static_cast<std::uint32_t>((r * n) >> 32);
  }

  /// Standard normal N(0, 1), Marsaglia polar method (pairs; the second value is cached).
  double normal() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u;
    double v;
    double s;
    do {
      u = 2.0 * uniform01() - 1.0;
      v = 2.0 * uniform01() - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * det::detLog(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }
  /// N(mean, sigma^2).
  double normal(double mean, double sigma) noexcept { return mean + sigma * normal(); }

  /// The 256-bit state (for golden tests and checkpoints).
  const std::uint64_t* state() const noexcept { return s_; }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }

  std::uint64_t s_[4] = {};
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace signloc
