#include "signloc/filter/odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace signloc {
namespace {

constexpr std::int64_t kMs = 1000000;

DiffDriveParams drive() {
  DiffDriveParams p;
  p.ticks_per_rev = 1000.0;
  p.left_wheel_radius_m = 0.1;
  p.right_wheel_radius_m = 0.1;
  p.track_width_m = 0.5;
  return p;
}

TEST(WheelOdometry, TicksToVelocities) {
  WheelOdometry odo;
  ASSERT_TRUE(odo.configure(drive()).isOk());
  EXPECT_EQ(odo.update(0, 0, 0).status().code(), StatusCode::kNotFound);  // first reading
  // 500 ticks each in 0.5 s: half a revolution = 0.1 * pi m per wheel -> v = 0.2 pi m/s.
  auto r = odo.update(500, 500, 500 * kMs);
  ASSERT_TRUE(r.isOk());
  EXPECT_NEAR(r.value().v_mps, 0.2 * M_PI, 1e-12);
  EXPECT_NEAR(r.value().omega_radps, 0.0, 1e-12);
  EXPECT_EQ(r.value().stamp_ns, 500 * kMs);
  EXPECT_DOUBLE_EQ(odo.lastIntervalS(), 0.5);
  // Turning in place: right +250, left -250 in 0.25 s -> each wheel 0.05 pi m; omega = 0.1 pi /
  // (0.5 * 0.25) = 0.8 pi rad/s.
  r = odo.update(250, 750, 750 * kMs);
  ASSERT_TRUE(r.isOk());
  EXPECT_NEAR(r.value().v_mps, 0.0, 1e-12);
  EXPECT_NEAR(r.value().omega_radps, 0.8 * M_PI, 1e-12);
  EXPECT_DOUBLE_EQ(odo.lastIntervalS(), 0.25);
}

TEST(WheelOdometry, UnequalWheelRadii) {
  DiffDriveParams p = drive();
  p.left_wheel_radius_m = 0.09;
  WheelOdometry odo;
  ASSERT_TRUE(odo.configure(p).isOk());
  (void)odo.update(0, 0, 0);
  auto r = odo.update(1000, 1000, 1000 * kMs);  // one revolution each in 1 s
  ASSERT_TRUE(r.isOk());
  const double dl = 2 * M_PI * 0.09, dr = 2 * M_PI * 0.1;
  EXPECT_NEAR(r.value().v_mps, 0.5 * (dl + dr), 1e-12);
  EXPECT_NEAR(r.value().omega_radps, (dr - dl) / 0.5, 1e-12);
}

TEST(WheelOdometry, RejectsBadTimeAndBadConfig) {
  WheelOdometry odo;
  EXPECT_FALSE(odo.update(0, 0, 0).isOk());  // not configured
  DiffDriveParams bad = drive();
  bad.track_width_m = 0.0;
  EXPECT_FALSE(odo.configure(bad).isOk());
  bad = drive();
  bad.ticks_per_rev = NAN;
  EXPECT_FALSE(odo.configure(bad).isOk());
  bad = drive();
  bad.right_wheel_radius_m = -0.1;
  EXPECT_FALSE(odo.configure(bad).isOk());
  ASSERT_TRUE(odo.configure(drive()).isOk());
  (void)odo.update(0, 0, 100 * kMs);
  EXPECT_EQ(odo.update(10, 10, 100 * kMs).status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(odo.update(10, 10, 50 * kMs).status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(odo.update(10, 10, 5000 * kMs).status().code(), StatusCode::kOutOfRange);  // gap
  EXPECT_EQ(odo.rejectedDtCount(), 3u);
  auto r = odo.update(20, 20, 5100 * kMs);  // differencing restarted after the gap
  ASSERT_TRUE(r.isOk());
  EXPECT_NEAR(odo.lastIntervalS(), 0.1, 1e-12);  // the interval since the restart, not the gap
  EXPECT_NEAR(r.value().v_mps, 10.0 * 2 * M_PI * 0.1 / 1000.0 / 0.1, 1e-12);
}

SlipConfig slipConfig() {
  SlipConfig c;
  c.enter_v_mps = 0.2;
  c.enter_omega_radps = 0.5;
  c.exit_v_mps = 0.05;
  c.exit_omega_radps = 0.1;
  c.enter_samples = 2;
  c.exit_samples = 3;
  return c;
}

TEST(WheelOdometry, WrappedTickDeltaTakesTheShortWayRound) {
  constexpr std::int64_t kMax64 = std::numeric_limits<std::int64_t>::max();
  constexpr std::int64_t kMin64 = std::numeric_limits<std::int64_t>::min();
  EXPECT_EQ(wrappedTickDelta(5, 2, 64), 3);
  EXPECT_EQ(wrappedTickDelta(2, 5, 64), -3);
  EXPECT_EQ(wrappedTickDelta(kMin64 + 4, kMax64 - 5, 64), 10);  // int64 total past INT64_MAX
  EXPECT_EQ(wrappedTickDelta(kMax64 - 5, kMin64 + 4, 64), -10);
  // 32-bit register passed as uint32 (0xFFFFFFF6 -> 5) and as int32 (INT32_MAX - 1 -> INT32_MIN).
  EXPECT_EQ(wrappedTickDelta(5, 0xFFFFFFF6LL, 32), 15);
  EXPECT_EQ(wrappedTickDelta(0xFFFFFFF6LL, 5, 32), -15);
  EXPECT_EQ(wrappedTickDelta(std::numeric_limits<std::int32_t>::min(),
                             std::numeric_limits<std::int32_t>::max() - 1, 32),
            2);
  EXPECT_EQ(wrappedTickDelta(0x7FFF, 0x8001, 16), -2);
  EXPECT_EQ(wrappedTickDelta(0x10005, 0x0003, 16), 2);  // bits above the width are ignored
}

TEST(WheelOdometry, CountersThatWrapGiveTheTrueStep) {
  for (const int bits : {32, 64}) {
    DiffDriveParams p = drive();
    p.counter_bits = bits;
    WheelOdometry odo;
    ASSERT_TRUE(odo.configure(p).isOk());
    // 500 ticks per wheel in 0.5 s across the wrap (as TicksToVelocities: v = 0.2 pi m/s).
    const std::int64_t before = bits == 64 ? std::numeric_limits<std::int64_t>::max() - 199
                                           : std::int64_t{0xFFFFFFFF} - 199;
    const std::int64_t after = bits == 64 ? std::numeric_limits<std::int64_t>::min() + 300 : 300;
    EXPECT_EQ(odo.update(before, before, 0).status().code(), StatusCode::kNotFound);
    auto r = odo.update(after, after, 500 * kMs);
    ASSERT_TRUE(r.isOk()) << bits;
    EXPECT_NEAR(r.value().v_mps, 0.2 * M_PI, 1e-12) << bits;
    EXPECT_NEAR(r.value().omega_radps, 0.0, 1e-12) << bits;
  }
  DiffDriveParams bad = drive();
  bad.counter_bits = 65;
  WheelOdometry odo;
  EXPECT_FALSE(odo.configure(bad).isOk());
  bad.counter_bits = 1;
  EXPECT_FALSE(odo.configure(bad).isOk());
}

TEST(WheelOdometry, StampsFarApartAreRejectedWithoutOverflow) {
  WheelOdometry odo;
  ASSERT_TRUE(odo.configure(drive()).isOk());
  // 1e19 ns apart: beyond int64 (a corrupt stamp); the step is rejected, not overflowed.
  EXPECT_EQ(odo.update(0, 0, -5000000000000000000LL).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(odo.update(1, 1, 5000000000000000000LL).status().code(), StatusCode::kOutOfRange);
  EXPECT_EQ(odo.rejectedDtCount(), 1u);
}

TEST(SlipDetector, SwitchesWithHysteresis) {
  SlipDetector d;
  ASSERT_TRUE(d.configure(slipConfig()).isOk());
  const VelocitySample vis{0.5, 0.0, 0};
  auto wheel = [](double v) { return VelocitySample{v, 0.0, 0}; };
  EXPECT_FALSE(d.update(wheel(0.5), vis));
  EXPECT_FALSE(d.update(wheel(0.8), vis));  // one disagreement: not yet
  EXPECT_FALSE(d.update(wheel(0.5), vis));  // run broken
  EXPECT_FALSE(d.update(wheel(0.8), vis));
  EXPECT_TRUE(d.update(wheel(0.8), vis));  // two in a row: slipping
  // In the dead band (between exit and enter thresholds) the state holds.
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(d.update(wheel(0.6), vis));
  EXPECT_TRUE(d.update(wheel(0.52), vis));
  EXPECT_TRUE(d.update(wheel(0.52), vis));
  EXPECT_TRUE(d.update(wheel(0.6), vis));  // run broken
  EXPECT_TRUE(d.update(wheel(0.52), vis));
  EXPECT_TRUE(d.update(wheel(0.52), vis));
  EXPECT_FALSE(d.update(wheel(0.52), vis));  // three agreeing in a row: grip
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(d.update(wheel(0.6), vis));  // dead band again
  EXPECT_EQ(d.transitions(), 2u);
  // Angular disagreement alone also counts.
  EXPECT_FALSE(d.update({0.5, 1.0, 0}, vis));
  EXPECT_TRUE(d.update({0.5, 1.0, 0}, vis));
  // Non-finite inputs are ignored and counted.
  EXPECT_TRUE(d.update({NAN, 0.0, 0}, vis));
  EXPECT_EQ(d.rejectedCount(), 1u);
}

TEST(SlipDetector, RejectsInvertedThresholds) {
  SlipDetector d;
  SlipConfig c = slipConfig();
  c.exit_v_mps = 0.3;  // above enter
  EXPECT_FALSE(d.configure(c).isOk());
  c = slipConfig();
  c.enter_samples = 0;
  EXPECT_FALSE(d.configure(c).isOk());
  c = slipConfig();
  c.enter_omega_radps = NAN;
  EXPECT_FALSE(d.configure(c).isOk());
}

TEST(OdometrySelector, UsesVisualWhileSlippingAndReportsTheSource) {
  OdometrySelector sel;
  ASSERT_TRUE(sel.configure(slipConfig(), 100 * kMs).isOk());
  // No visual odometry yet: wheel.
  OdometryChoice c = sel.select({0.5, 0.0, 10 * kMs});
  EXPECT_EQ(c.source, OdometrySource::kWheel);
  sel.onVisual({0.5, 0.0, 20 * kMs});
  c = sel.select({0.5, 0.0, 30 * kMs});
  EXPECT_EQ(c.source, OdometrySource::kWheel);
  EXPECT_FALSE(c.slipping);
  // Wheels spin (1.5 m/s) while the camera sees 0.4 m/s.
  for (int k = 0; k < 2; ++k) {
    sel.onVisual({0.4, 0.05, (40 + 20 * k) * kMs});
    c = sel.select({1.5, 0.0, (50 + 20 * k) * kMs});
  }
  EXPECT_TRUE(c.slipping);
  EXPECT_EQ(c.source, OdometrySource::kVisual);
  EXPECT_DOUBLE_EQ(c.velocity.v_mps, 0.4);
  EXPECT_DOUBLE_EQ(c.velocity.omega_radps, 0.05);
  EXPECT_EQ(c.velocity.stamp_ns, 70 * kMs);
  EXPECT_STREQ(toString(c.source), "visual");
  // Visual odometry goes stale: fall back to the wheels (the slip state is kept).
  c = sel.select({1.5, 0.0, 500 * kMs});
  EXPECT_EQ(c.source, OdometrySource::kWheel);
  EXPECT_TRUE(c.slipping);
  EXPECT_EQ(sel.visualUsedCount(), 1u);
  EXPECT_EQ(sel.wheelUsedCount(), 4u);
  EXPECT_FALSE(sel.configure(slipConfig(), 0).isOk());
}

}  // namespace
}  // namespace signloc
