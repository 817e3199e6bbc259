// Wheel-encoder decoding from edge events: portable, heap-free state machines.
//
// QuadratureDecoder: two channels A and B in quadrature, 4x decoding (every edge of either
// channel is one tick). Forward is the Gray sequence AB = 00 -> 10 -> 11 -> 01 -> 00 (A leads B);
// the opposite order counts down. An event that does not move the state to a neighbour in that
// cycle is an invalid transition ("glitch"): the reported level equals the level already known
// (an edge was missed or bounced faster than the driver could report) or, for absolute samples,
// both channels changed at once. Glitches are counted and never move the tick count.
//
// PulseDirectionDecoder: one pulse line (both edges counted, so 2 ticks per pulse period) and a
// direction level sampled at each edge (direction high = forward unless inverted).
//
// Timestamps are CLOCK_MONOTONIC nanoseconds of the edge as stamped by the kernel.
#pragma once

#include <cstdint>

namespace signloc::odometry {

enum class QuadratureChannel : std::uint8_t { kA = 0, kB = 1 };

/// Counters of a decoder. ticks: signed 4x count since reset (forward positive).
struct EncoderCounts {
  std::int64_t ticks = 0;
  std::uint64_t edges = 0;      ///< events fed in (valid or not)
  std::uint32_t glitches = 0;   ///< invalid transitions (counted, not applied)
  std::uint32_t reversals = 0;  ///< valid steps whose direction differs from the previous step
  std::int8_t direction = 0;    ///< +1 forward, -1 backward, 0 before the first valid step
  std::int64_t last_edge_ns = 0;
};

class QuadratureDecoder {
 public:
  /// Sets the initial levels (read from the lines when they are requested) and zeroes counts.
  void reset(bool a, bool b, std::int64_t t_ns) noexcept;
  /// One edge event: `channel` now has `level`. Returns the tick step applied (-1, 0, +1).
  int onEdge(QuadratureChannel channel, bool level, std::int64_t t_ns) noexcept;
  /// One absolute sample of both channels (polling). Returns the tick step applied.
  int onSample(bool a, bool b, std::int64_t t_ns) noexcept;

  const EncoderCounts& counts() const noexcept { return counts_; }
  std::uint8_t state() const noexcept { return state_; }  ///< (A << 1) | B

 private:
  int apply(std::uint8_t next, std::int64_t t_ns) noexcept;
  std::uint8_t state_ = 0;
  EncoderCounts counts_{};
};

class PulseDirectionDecoder {
 public:
  explicit PulseDirectionDecoder(bool invert_direction = false) noexcept
      : invert_(invert_direction) {}
  void reset(bool pulse_level, std::int64_t t_ns) noexcept;
  /// One edge of the pulse line; `direction_level` is the direction line read at that edge.
  /// A reported level equal to the known one is a glitch. Returns the step applied.
  int onEdge(bool pulse_level, bool direction_level, std::int64_t t_ns) noexcept;
  const EncoderCounts& counts() const noexcept { return counts_; }

 private:
  bool invert_ = false;
  bool level_ = false;
  EncoderCounts counts_{};
};

}  // namespace signloc::odometry
