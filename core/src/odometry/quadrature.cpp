#include "signloc/odometry/quadrature.hpp"

namespace signloc::odometry {

namespace {
// Step from state `from` to `to` (states are (A << 1) | B): +1 forward, -1 backward, 0 invalid.
// Forward cycle 00 -> 10 -> 11 -> 01 -> 00, i.e. state indices 0 -> 2 -> 3 -> 1 -> 0.
constexpr std::int8_t kStep[4][4] = {
    // to: 00  01  10  11
    {0, -1, +1, 0},  // from 00
    {+1, 0, 0, -1},  // from 01
    {-1, 0, 0, +1},  // from 10
    {0, +1, -1, 0},  // from 11
};

void countStep(EncoderCounts& c, int step, std::int64_t t_ns) noexcept {
  ++c.edges;
  c.last_edge_ns = t_ns;
  if (step == 0) {
    ++c.glitches;
    return;
  }
  const auto dir = static_cast<std::int8_t>(step);
  if (c.direction != 0 && c.direction != dir) ++c.reversals;
  c.direction = dir;
  c.ticks += step;
}
}  // namespace

void QuadratureDecoder::reset(bool a, bool b, std::int64_t t_ns) noexcept {
  state_ = static_cast<std::uint8_t>((a ? 2 : 0) | (b ? 1 : 0));
  counts_ = EncoderCounts{};
  counts_.last_edge_ns = t_ns;
}

int QuadratureDecoder::apply(std::uint8_t next, std::int64_t t_ns) noexcept {
  const int step = kStep[state_][next];
  countStep(counts_, step, t_ns);
  // On an invalid transition the new levels are still the best knowledge of the lines: adopt
  // them so the next valid edge is decoded against reality.
  state_ = next;
  return step;
}

int QuadratureDecoder::onEdge(QuadratureChannel channel, bool level, std::int64_t t_ns) noexcept {
  const std::uint8_t bit = channel == QuadratureChannel::kA ? 2 : 1;
  const auto next = static_cast<std::uint8_t>(level ? (state_ | bit) : (state_ & ~bit & 3));
  return apply(next, t_ns);
}

int QuadratureDecoder::onSample(bool a, bool b, std::int64_t t_ns) noexcept {
  const auto next = static_cast<std::uint8_t>((a ? 2 : 0) | (b ? 1 : 0));
  if (next == state_) return 0;  // no change: not an edge at all
  return apply(next, t_ns);
}

void PulseDirectionDecoder::reset(bool pulse_level, std::int64_t t_ns) noexcept {
  level_ = pulse_level;
  counts_ = EncoderCounts{};
  counts_.last_edge_ns = t_ns;
}

int PulseDirectionDecoder::onEdge(bool pulse_level, bool direction_level,
                                  std::int64_t t_ns) noexcept {
  int step = 0;
  if (pulse_level != level_) step = (direction_level != invert_) ? +1 : -1;
  level_ = pulse_level;
  countStep(counts_, step, t_ns);
  return step;
}

}  // namespace signloc::odometry
