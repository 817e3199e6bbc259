#include "signloc/filter/odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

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

/// Detector states over 20 s of 50 Hz wheel samples whose heading comes from quantised
/// cumulative counts (1 mrad steps: up to 0.05 rad/s per-sample noise) against a visual
/// odometry with 0.03 rad/s of noise; the wheels' heading rate is `slip_radps` too high from 5
/// to 7 s. Returns the times of the detector's transitions.
std::vector<double> slowSlipTransitions(const SlipConfig& c, double slip_radps) {
  SlipDetector d;
  EXPECT_TRUE(d.configure(c).isOk());
  constexpr double kQuantumRad = 0.001, kDt = 0.02;
  std::uint32_t lcg = 12345;
  const auto noise = [&] {  // uniform in [-0.5, 0.5), std 0.29
    lcg = lcg * 1664525u + 1013904223u;
    return (lcg >> 8) / 16777216.0 - 0.5;
  };
  double heading = 0.0, prev_counted = 0.0;
  std::vector<double> transitions;
  bool slipping = false;
  for (int k = 1; k <= 1000; ++k) {
    const double t = k * kDt;
    const double omega = 0.2 * std::sin(0.3 * t);
    heading += (omega + (t > 5.0 && t <= 7.0 ? slip_radps : 0.0)) * kDt;
    const double counted = std::floor(heading / kQuantumRad) * kQuantumRad;
    const auto stamp = static_cast<std::int64_t>(std::llround(t * 1e9));
    const VelocitySample wheel{0.3, (counted - prev_counted) / kDt, stamp};
    prev_counted = counted;
    const VelocitySample vis{0.3, omega + 0.1 * noise(), stamp};
    if (d.update(wheel, vis) != slipping) {
      slipping = !slipping;
      transitions.push_back(t);
    }
  }
  return transitions;
}

/// Per-sample thresholds above the ticks' quantisation noise, without a window.
SlipConfig perSampleThresholds() {
  SlipConfig c;
  c.enter_v_mps = 0.08;
  c.enter_omega_radps = 0.10;
  c.exit_v_mps = 0.04;
  c.exit_omega_radps = 0.05;
  c.enter_samples = 2;
  c.exit_samples = 10;
  return c;
}

TEST(SlipDetector, IntegratedResidualsCatchASlowSlip) {
  SlipConfig c = perSampleThresholds();
  // A 0.05 rad/s slip stays below them: never detected per sample.
  EXPECT_TRUE(slowSlipTransitions(c, 0.05).empty());
  c.window_s = 0.5;
  c.enter_distance_m = 0.03;
  c.enter_heading_rad = 0.015;
  EXPECT_TRUE(slowSlipTransitions(c, 0.0).empty());  // the noise alone: no false switch
  const std::vector<double> t = slowSlipTransitions(c, 0.05);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_GT(t[0], 5.0);
  EXPECT_LT(t[0], 5.6);  // within ~0.5 s (0.015 rad of heading error)
  EXPECT_GT(t[1], 7.0);
  EXPECT_LT(t[1], 8.5);  // grip again once the integral decayed
  // A window without thresholds is a configuration error.
  c.enter_heading_rad = 0.0;
  SlipDetector d;
  EXPECT_FALSE(d.configure(c).isOk());
  c.enter_heading_rad = 0.015;
  c.window_s = NAN;
  EXPECT_FALSE(d.configure(c).isOk());
}

/// A drive from rest: v ramps to 0.5 m/s at 0.3 m/s^2, then a 0.6 rad/s turn starts and ends
/// at 1.2 rad/s^2 (2 to 5 s); wheel samples at 50 Hz and visual ones at 10 Hz, each the exact
/// mean over its own interval (stamped at its end), fed as the pipeline does (OdometrySelector).
/// The wheels' heading rate is `slip_radps` too high from 3.0 to 3.5 s (a one-sided spin in the
/// turn). Returns the times at which the switch changes state.
std::vector<double> rampTransitions(const SlipConfig& c, double slip_radps) {
  OdometrySelector sel;
  EXPECT_TRUE(sel.configure(c, 200 * kMs).isOk());
  const auto v = [](double t) { return std::fmin(0.5, 0.3 * t); };
  const auto omega = [](double t) {
    const double up = std::fmin(0.6, std::fmax(0.0, 1.2 * (t - 2.0)));
    return std::fmin(up, std::fmax(0.0, 1.2 * (5.0 - t)));
  };
  const auto mean = [](const auto& f, double a, double b) {
    double sum = 0.0;
    for (int i = 0; i < 100; ++i) sum += f(a + (b - a) * (i + 0.5) / 100.0);
    return sum / 100.0;
  };
  std::vector<double> transitions;
  bool slipping = false;
  for (int k = 1; k <= 400; ++k) {
    const double t = k * 0.02;
    const auto stamp = static_cast<std::int64_t>(std::llround(t * 1e9));
    if (k % 5 == 0) sel.onVisual({mean(v, t - 0.1, t), mean(omega, t - 0.1, t), stamp});
    const double spin = (t > 3.0 + 1e-9 && t <= 3.5 + 1e-9) ? slip_radps : 0.0;
    const OdometryChoice choice =
        sel.select({mean(v, t - 0.02, t), mean(omega, t - 0.02, t) + spin, stamp});
    if (choice.slipping != slipping) {
      slipping = choice.slipping;
      transitions.push_back(t);
    }
  }
  return transitions;
}

TEST(SlipDetector, AccelerationsAndTurnTransitionsAreNoSlip) {
  SlipConfig c = perSampleThresholds();
  c.window_s = 0.5;
  c.enter_distance_m = 0.03;
  c.enter_heading_rad = 0.015;
  // Compared with the older, longer visual interval, the turn's start looks like slip.
  EXPECT_FALSE(rampTransitions(c, 0.0).empty());
  c.max_accel_mps2 = 0.45;
  c.max_turn_accel_radps2 = 1.5;
  EXPECT_TRUE(rampTransitions(c, 0.0).empty());
  // A slip's step change beyond the acceleration limit is still caught at once, inside the turn.
  const std::vector<double> t = rampTransitions(c, 0.35);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_GT(t[0], 3.0);
  EXPECT_LT(t[0], 3.13);
  EXPECT_GT(t[1], 4.9);  // grip once the integrated 0.175 rad decayed below 7.5 mrad (~1.6 s)
  EXPECT_LT(t[1], 5.3);
  // The allowance needs the window (the wheels' integral over the visual interval).
  SlipDetector d;
  c.window_s = 0.0;
  EXPECT_FALSE(d.configure(c).isOk());
  c.window_s = 0.5;
  c.max_turn_accel_radps2 = NAN;
  EXPECT_FALSE(d.configure(c).isOk());
  c.max_turn_accel_radps2 = -1.0;
  EXPECT_FALSE(d.configure(c).isOk());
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
