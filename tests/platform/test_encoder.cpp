#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>

#include "signloc/platform/encoder.hpp"

namespace signloc::platform {
namespace {

TEST(DecodeEdgeBatch, MergesTwoLinesByKernelTimestamp) {
  // Forward cycle 00 -> 10 -> 11 -> 01 -> 00, delivered line by line (A's events first, as a
  // bulk read returns them), so only the timestamp order reconstructs the sequence.
  EdgeEvent ev[4] = {{10, 0, true}, {30, 0, false}, {20, 1, true}, {40, 1, false}};
  odometry::QuadratureDecoder q;
  q.reset(false, false, 0);
  odometry::PulseDirectionDecoder p;
  bool dir = false;
  EXPECT_EQ(decodeEdgeBatch(ev, 4, EncoderMode::kQuadrature, dir, q, p), 4);
  EXPECT_EQ(q.counts().ticks, 4);
  EXPECT_EQ(q.counts().glitches, 0u);
  EXPECT_EQ(q.counts().last_edge_ns, 40);
}

TEST(DecodeEdgeBatch, WrongOrderWouldBeGlitches) {
  // Sanity check of the test above: fed unsorted, the same edges decode as garbage.
  odometry::QuadratureDecoder q;
  q.reset(false, false, 0);
  (void)q.onEdge(odometry::QuadratureChannel::kA, true, 10);
  (void)q.onEdge(odometry::QuadratureChannel::kA, false, 30);
  (void)q.onEdge(odometry::QuadratureChannel::kB, true, 20);
  (void)q.onEdge(odometry::QuadratureChannel::kB, false, 40);
  EXPECT_NE(q.counts().ticks, 4);
}

TEST(DecodeEdgeBatch, PulseDirectionTracksTheDirectionLevelInTimestampOrder) {
  // Pulse edge at t=1 (direction low: -1), direction rises at t=2, pulse edges at 3 and 5 (+1
  // each), direction falls at t=4 is listed after them (a bulk read returns lines in turn).
  EdgeEvent ev[5] = {{1, 0, true}, {3, 0, false}, {5, 0, true}, {2, 1, true}, {4, 1, false}};
  odometry::QuadratureDecoder q;
  odometry::PulseDirectionDecoder p;
  p.reset(false, 0);
  bool dir = false;
  EXPECT_EQ(decodeEdgeBatch(ev, 5, EncoderMode::kPulseDirection, dir, q, p), 3);
  // t=1: -1 (dir low); t=3: +1 (dir high since t=2); t=5: -1 (dir low since t=4).
  EXPECT_EQ(p.counts().ticks, -1);
  EXPECT_EQ(p.counts().reversals, 2u);
  EXPECT_FALSE(dir);
}

TEST(GpiodEncoder, MissingChipIsReportedWithItsName) {
  auto enc = makeGpiodEncoder();
  EncoderConfig c;
  c.name = "left";
  c.chip = "no-such-gpiochip";
  const DeviceStatus s = enc->open(c);
  EXPECT_LT(s.code, 0);
  EXPECT_NE(s.message.find("left (no-such-gpiochip lines 0,1)"), std::string::npos) << s.message;
  int edges = -1;
  EXPECT_EQ(enc->poll(1, edges).code, -EBADF);
  EXPECT_EQ(edges, 0);
  enc->close();
}

TEST(GpiodEncoder, SameLineTwiceIsRejected) {
  auto enc = makeGpiodEncoder();
  EncoderConfig c;
  c.line_a = c.line_b = 3;
  EXPECT_EQ(enc->open(c).code, -EINVAL);
}

TEST(GpiodEncoder, OpensARealChipWhenPresent) {
  if (access("/dev/gpiochip0", R_OK | W_OK) != 0)
    GTEST_SKIP() << "/dev/gpiochip0 absent: no GPIO on this machine (the PL061 VM test covers it)";
  auto enc = makeGpiodEncoder();
  EncoderConfig c;
  const DeviceStatus s = enc->open(c);
  if (s.code == -EBUSY || s.code == -EINVAL) GTEST_SKIP() << s.message;
  ASSERT_TRUE(s) << s.message;
  int edges = 0;
  EXPECT_TRUE(enc->poll(1, edges));
}

TEST(NullEncoder, ReportsNoEdges) {
  auto enc = makeNullEncoder();
  ASSERT_TRUE(enc->open(EncoderConfig{}));
  int edges = -1;
  ASSERT_TRUE(enc->poll(1, edges));
  EXPECT_EQ(edges, 0);
  EXPECT_EQ(enc->reading().counts.ticks, 0);
}

}  // namespace
}  // namespace signloc::platform
