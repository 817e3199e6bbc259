// Explicit, seeded random number generator: xoshiro256** (Blackman & Vigna 2018) seeded through
// splitmix64. Integer arithmetic only for the state; uniform doubles are exact conversions of
// 53 random bits; normal draws use the ziggurat method (Marsaglia & Tsang 2000, Doornik's
// 128-layer variant), whose tables and rare wedge/tail paths use the deterministic exp/log of
// deterministic_math.hpp. So one seed gives bit-identical sequences on x86-64, aarch64 and armhf.
//
// Not thread-safe: one generator per thread/filter. No global state.
#pragma once

#include <cmath>
#include <cstdint>

#include "signloc/math/deterministic_math.hpp"

namespace signloc {

/// splitmix64 step (also usable on its own as a tiny hash/seed expander).
inline std::uint64_t splitmix64(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

namespace detail {
/// Ziggurat tables (128 layers): x[i] layer edges, f[i] = exp(-x[i]^2 / 2); computed once at
/// start-up with deterministic_math.hpp (so identical on every architecture).
struct ZigguratTables {
  ZigguratTables() noexcept;
  double x[129];
  double f[129];
};
extern const ZigguratTables kZiggurat;
}  // namespace detail

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) noexcept { reseed(seed); }

  /// Restarts the sequence of `seed`.
  void reseed(std::uint64_t seed) noexcept {
    std::uint64_t sm = seed;
    for (std::uint64_t& word : s_) word = splitmix64(sm);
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
    // Through int64: the value is < 2^53 (exact either way) and signed conversion is one
    // instruction on x86-64 (unsigned 64-bit conversion is a branchy sequence).
    return static_cast<double>(static_cast<std::int64_t>(nextU64() >> 11)) *
           (1.0 / 9007199254740992.0);
  }
  /// Uniform in (0, 1]: never 0 (safe for logarithms).
  double uniformOpen0() noexcept {
    return static_cast<double>(static_cast<std::int64_t>((nextU64() >> 11) + 1)) *
           (1.0 / 9007199254740992.0);
  }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform01(); }
  /// Uniform integer in [0, n), n >= 1 (Lemire's multiply-shift; bias < n / 2^32, negligible
  /// for particle counts).
  std::uint32_t below(std::uint32_t n) noexcept {
    const std::uint64_t r = nextU64() >> 32;
    return static_cast<std::uint32_t>((r * n) >> 32);
  }

  /// Standard normal N(0, 1): ziggurat (one 64-bit draw for ~98.8% of the values).
  double normal() noexcept {
    for (;;) {
      const std::uint64_t bits = nextU64();
      const unsigned layer = static_cast<unsigned>(bits & 127u);
      // 53 bits (11..63) for a signed uniform in (-1, 1); bits 0..6 chose the layer.
      const double u = 2.0 * (static_cast<double>(static_cast<std::int64_t>(bits >> 11)) *
                              (1.0 / 9007199254740992.0)) -
                       1.0;
      const double x = u * detail::kZiggurat.x[layer];
      const double ax = x < 0.0 ? -x : x;
      if (ax < detail::kZiggurat.x[layer + 1]) return x;
      const double slow = normalSlowPath(layer, u, x);
      if (slow == slow) return slow;  // NaN: rejected, draw again
    }
  }
  /// N(mean, sigma^2).
  double normal(double mean, double sigma) noexcept { return mean + sigma * normal(); }

  /// The 256-bit state (for golden tests and checkpoints).
  const std::uint64_t* state() const noexcept { return s_; }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) noexcept { return (x << k) | (x >> (64 - k)); }

  /// Base-layer tail or wedge test; returns NaN when the candidate is rejected.
  double normalSlowPath(unsigned layer, double u, double x) noexcept;

  std::uint64_t s_[4] = {};
};

}  // namespace signloc
