#include "signloc/filter/odometry_calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "signloc/math/rng.hpp"

namespace signloc {
namespace {

constexpr std::int64_t kMs = 1000000;

// A robot whose true (v, omega) is a fixed linear map of the wheel's (as with wrong radii and
// track): wheel ticks at 50 Hz, visual odometry (unbiased, noisy) at 10 Hz over the same time.
struct Truth {
  OdometryCalibration cal{0.995, 0.002, -0.0164, 0.981};
};

void drive(OdometryCalibrator& c, const Truth& t, Rng& rng, int seconds, bool slipping,
           std::int64_t* clock_ns) {
  for (int k = 0; k < seconds * 50; ++k) {
    // Wheel readings as the robot drives: 6 s straight segments at a varying speed, then 3 s
    // turns in place (both regressors excited, as on the paper's route).
    const double phase = static_cast<double>(*clock_ns) * 1e-9;
    const bool straight = std::fmod(phase, 9.0) < 6.0;
    const double vw = straight ? 0.4 + 0.2 * std::sin(0.7 * phase) : 0.0;
    const double ww = straight ? 0.0 : 0.6;
    *clock_ns += 20 * kMs;
    c.onWheel({vw, ww, *clock_ns});
    if (k % 5 == 4) {
      double v = t.cal.b0 * vw + t.cal.b1 * ww + 0.02 * rng.normal();
      const double w = t.cal.a0 * vw + t.cal.a1 * ww + 0.02 * rng.normal();
      if (slipping) v *= 0.6;  // wheels spin: the visual odometry sees less motion
      c.onVisual({v, w, *clock_ns}, slipping);
    }
  }
}

TEST(OdometryCalibrator, StartsNominalAndRecoversTheLinearMap) {
  OdometryCalibrator c;
  ASSERT_TRUE(c.configure(OdometryCalibrationConfig{}).isOk());
  const VelocitySample raw{0.5, 0.2, 0};
  const VelocitySample same = c.apply(raw);
  EXPECT_DOUBLE_EQ(same.v_mps, 0.5);
  EXPECT_DOUBLE_EQ(same.omega_radps, 0.2);

  Truth t;
  Rng rng(7);
  std::int64_t clock_ns = 0;
  drive(c, t, rng, 120, false, &clock_ns);
  const OdometryCalibration& k = c.calibration();
  EXPECT_NEAR(k.b0, t.cal.b0, 0.01);
  EXPECT_NEAR(k.a0, t.cal.a0, 0.003);  // the heading bias per metre: the error that matters
  EXPECT_NEAR(k.a1, t.cal.a1, 0.01);
  EXPECT_GT(c.pairsUsed(), 1000u);
  const VelocitySample fixed = c.apply(raw);
  EXPECT_NEAR(fixed.omega_radps, t.cal.a0 * 0.5 + t.cal.a1 * 0.2, 0.003);
}

TEST(OdometryCalibrator, SlippingPairsAndOutliersAreNotFitted) {
  OdometryCalibrator c;
  ASSERT_TRUE(c.configure(OdometryCalibrationConfig{}).isOk());
  Truth t;
  Rng rng(3);
  std::int64_t clock_ns = 0;
  drive(c, t, rng, 5, true, &clock_ns);  // flagged slipping: nothing used
  EXPECT_EQ(c.pairsUsed(), 0u);
  drive(c, t, rng, 60, false, &clock_ns);
  const double a0 = c.calibration().a0;
  // An unflagged gross disagreement (slip the selector missed) is gated, not fitted.
  for (int k = 0; k < 5; ++k) {
    clock_ns += 100 * kMs;
    c.onWheel({0.5, 0.0, clock_ns});
    c.onVisual({0.1, 0.4, clock_ns}, false);
  }
  EXPECT_GE(c.pairsRejected(), 4u);
  EXPECT_DOUBLE_EQ(c.calibration().a0, a0);
}

TEST(OdometryCalibrator, GapsAndNonFiniteInputsAreSkipped) {
  OdometryCalibrator c;
  ASSERT_TRUE(c.configure(OdometryCalibrationConfig{}).isOk());
  c.onWheel({0.5, 0.0, 0});
  c.onVisual({0.5, 0.0, 0}, false);
  c.onWheel({0.5, 0.0, 20 * kMs});
  c.onVisual({0.5, 0.0, 500 * kMs}, false);  // wheel motion spans 20 ms of a 500 ms interval
  c.onWheel({NAN, 0.0, 520 * kMs});
  c.onVisual({NAN, 0.0, 600 * kMs}, false);
  EXPECT_EQ(c.pairsUsed(), 0u);
  EXPECT_DOUBLE_EQ(c.calibration().b0, 1.0);
}

TEST(OdometryCalibrator, RejectsBadConfigurationAndDoesNotAllocate) {
  OdometryCalibrator c;
  OdometryCalibrationConfig bad;
  bad.prior_weight = 0.0;
  EXPECT_FALSE(c.configure(bad).isOk());
  bad = OdometryCalibrationConfig{};
  bad.max_residual_v_mps = NAN;
  EXPECT_FALSE(c.configure(bad).isOk());
  ASSERT_TRUE(c.configure(OdometryCalibrationConfig{}).isOk());
  Truth t;
  Rng rng(1);
  std::int64_t clock_ns = 0;
  SIGNLOC_EXPECT_NO_ALLOCATIONS(drive(c, t, rng, 10, false, &clock_ns));
}

}  // namespace
}  // namespace signloc
