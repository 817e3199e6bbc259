#include "signloc/odometry/quadrature.hpp"

#include <gtest/gtest.h>

#include "alloc_counter.hpp"

namespace signloc::odometry {
namespace {

using Ch = QuadratureChannel;

// Feeds one full forward cycle (00 -> 10 -> 11 -> 01 -> 00) as edge events.
void forwardCycle(QuadratureDecoder& d, std::int64_t& t) {
  EXPECT_EQ(d.onEdge(Ch::kA, true, t += 10), +1);
  EXPECT_EQ(d.onEdge(Ch::kB, true, t += 10), +1);
  EXPECT_EQ(d.onEdge(Ch::kA, false, t += 10), +1);
  EXPECT_EQ(d.onEdge(Ch::kB, false, t += 10), +1);
}
void backwardCycle(QuadratureDecoder& d, std::int64_t& t) {
  EXPECT_EQ(d.onEdge(Ch::kB, true, t += 10), -1);
  EXPECT_EQ(d.onEdge(Ch::kA, true, t += 10), -1);
  EXPECT_EQ(d.onEdge(Ch::kB, false, t += 10), -1);
  EXPECT_EQ(d.onEdge(Ch::kA, false, t += 10), -1);
}

TEST(QuadratureDecoder, CountsFourTicksPerCycleForward) {
  QuadratureDecoder d;
  d.reset(false, false, 0);
  std::int64_t t = 0;
  for (int i = 0; i < 5; ++i) forwardCycle(d, t);
  EXPECT_EQ(d.counts().ticks, 20);
  EXPECT_EQ(d.counts().edges, 20u);
  EXPECT_EQ(d.counts().glitches, 0u);
  EXPECT_EQ(d.counts().direction, +1);
  EXPECT_EQ(d.counts().reversals, 0u);
  EXPECT_EQ(d.counts().last_edge_ns, t);
}

TEST(QuadratureDecoder, CountsBackwardAndReversals) {
  QuadratureDecoder d;
  d.reset(false, false, 0);
  std::int64_t t = 0;
  for (int i = 0; i < 3; ++i) forwardCycle(d, t);
  for (int i = 0; i < 5; ++i) backwardCycle(d, t);
  EXPECT_EQ(d.counts().ticks, 12 - 20);
  EXPECT_EQ(d.counts().direction, -1);
  EXPECT_EQ(d.counts().reversals, 1u);
}

TEST(QuadratureDecoder, StartsFromAnyInitialState) {
  QuadratureDecoder d;
  d.reset(true, true, 0);  // state 11: forward next is A falling
  EXPECT_EQ(d.onEdge(Ch::kA, false, 1), +1);
  EXPECT_EQ(d.state(), 1u);
  EXPECT_EQ(d.onEdge(Ch::kA, true, 2), -1);  // bounce back
  EXPECT_EQ(d.counts().ticks, 0);
  EXPECT_EQ(d.counts().reversals, 1u);
}

TEST(QuadratureDecoder, RepeatedLevelIsAGlitchAndDoesNotCount) {
  QuadratureDecoder d;
  d.reset(false, false, 0);
  EXPECT_EQ(d.onEdge(Ch::kA, true, 1), +1);
  EXPECT_EQ(d.onEdge(Ch::kA, true, 2), 0);  // missed falling edge in between
  EXPECT_EQ(d.counts().glitches, 1u);
  EXPECT_EQ(d.counts().ticks, 1);
  EXPECT_EQ(d.onEdge(Ch::kB, true, 3), +1);  // decoding continues correctly
  EXPECT_EQ(d.counts().ticks, 2);
  EXPECT_EQ(d.counts().edges, 3u);
}

TEST(QuadratureDecoder, SampleWithBothChannelsChangedIsAGlitch) {
  QuadratureDecoder d;
  d.reset(false, false, 0);
  EXPECT_EQ(d.onSample(true, true, 1), 0);
  EXPECT_EQ(d.counts().glitches, 1u);
  EXPECT_EQ(d.onSample(true, true, 2), 0);  // unchanged sample: not an edge, not a glitch
  EXPECT_EQ(d.counts().glitches, 1u);
  EXPECT_EQ(d.counts().edges, 1u);
  EXPECT_EQ(d.onSample(false, true, 3), +1);  // 11 -> 01 is forward
  EXPECT_EQ(d.counts().ticks, 1);
}

TEST(QuadratureDecoder, AllocatesNothing) {
  QuadratureDecoder d;
  SIGNLOC_EXPECT_NO_ALLOCATIONS({
    d.reset(false, false, 0);
    std::int64_t t = 0;
    for (int i = 0; i < 100; ++i) (void)d.onEdge(i % 2 ? Ch::kB : Ch::kA, (i / 2) % 2 == 0, t++);
  });
}

TEST(PulseDirectionDecoder, CountsBothEdgesWithDirection) {
  PulseDirectionDecoder d;
  d.reset(false, 0);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(d.onEdge(i % 2 == 0, true, i + 1), +1);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(d.onEdge(i % 2 == 0, false, i + 10), -1);
  EXPECT_EQ(d.counts().ticks, 2);
  EXPECT_EQ(d.counts().reversals, 1u);
  EXPECT_EQ(d.onEdge(false, true, 20), 0);  // level already low: glitch
  EXPECT_EQ(d.counts().glitches, 1u);
}

TEST(PulseDirectionDecoder, InvertedDirection) {
  PulseDirectionDecoder d(true);
  d.reset(true, 0);
  EXPECT_EQ(d.onEdge(false, true, 1), -1);
  EXPECT_EQ(d.onEdge(true, false, 2), +1);
  EXPECT_EQ(d.counts().ticks, 0);
}

}  // namespace
}  // namespace signloc::odometry
