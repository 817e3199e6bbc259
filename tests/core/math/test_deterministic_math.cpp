#include "signloc/math/deterministic_math.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "signloc/math/rng.hpp"

namespace signloc {
namespace {

// Relative error in units of the spacing of doubles near the reference value.
double ulpError(double got, double want) {
  if (got == want) return 0.0;
  const double ulp = std::nextafter(std::fabs(want), INFINITY) - std::fabs(want);
  return std::fabs(got - want) / ulp;
}

TEST(DetMath, ExpMatchesLibmWithinFewUlp) {
  Rng rng(7);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double x = rng.uniform(-740.0, 709.0);
    worst = std::fmax(worst, ulpError(det::detExp(x), std::exp(x)));
  }
  EXPECT_LT(worst, 4.0);
  EXPECT_EQ(det::detExp(0.0), 1.0);
  EXPECT_EQ(det::detExp(-800.0), 0.0);
  EXPECT_TRUE(std::isinf(det::detExp(710.0)));
  EXPECT_TRUE(std::isnan(det::detExp(NAN)));
  // Subnormal results stay close.
  EXPECT_NEAR(det::detExp(-740.0) / std::exp(-740.0), 1.0, 1e-10);
}

TEST(DetMath, ExpNonPositiveHasTheSameBitsAsExp) {
  Rng rng(12);
  for (int i = 0; i < 200000; ++i) {
    const double x = -std::exp(rng.uniform(-30.0, 6.62));  // down to -750
    ASSERT_EQ(det::detExpNonPositive(x), det::detExp(x)) << x;
  }
  EXPECT_EQ(det::detExpNonPositive(0.0), 1.0);
  EXPECT_EQ(det::detExpNonPositive(-INFINITY), 0.0);
  EXPECT_EQ(det::detExpNonPositive(-1e300), 0.0);
}

TEST(DetMath, LogMatchesLibmWithinFewUlp) {
  Rng rng(8);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double x = std::exp(rng.uniform(-700.0, 700.0));
    worst = std::fmax(worst, ulpError(det::detLog(x), std::log(x)));
  }
  for (int i = 0; i < 200000; ++i) {  // near 1, where cancellation matters
    const double x = rng.uniform(0.5, 2.0);
    const double want = std::log(x);
    if (std::fabs(want) > 1e-300) worst = std::fmax(worst, ulpError(det::detLog(x), want));
  }
  EXPECT_LT(worst, 4.0);
  EXPECT_EQ(det::detLog(1.0), 0.0);
  EXPECT_TRUE(std::isinf(det::detLog(0.0)));
  EXPECT_TRUE(std::isnan(det::detLog(-1.0)));
  EXPECT_NEAR(det::detLog(4.9406564584124654e-324), std::log(4.9406564584124654e-324), 1e-12);
}

TEST(DetMath, SinCosMatchLibm) {
  Rng rng(9);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double x = rng.uniform(-100.0, 100.0);
    double s;
    double c;
    det::detSinCos(x, &s, &c);
    worst = std::fmax(worst, std::fabs(s - std::sin(x)));
    worst = std::fmax(worst, std::fabs(c - std::cos(x)));
  }
  EXPECT_LT(worst, 4e-16);
}

TEST(DetMath, Atan2MatchesLibmInAllQuadrants) {
  Rng rng(10);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double y = rng.uniform(-50.0, 50.0);
    const double x = rng.uniform(-50.0, 50.0);
    worst = std::fmax(worst, std::fabs(det::detAtan2(y, x) - std::atan2(y, x)));
  }
  EXPECT_LT(worst, 1e-15);
  EXPECT_EQ(det::detAtan2(0.0, 0.0), 0.0);
  EXPECT_EQ(det::detAtan2(0.0, 1.0), 0.0);
  EXPECT_NEAR(det::detAtan2(1.0, 0.0), M_PI / 2, 1e-16);
  EXPECT_NEAR(det::detAtan2(0.0, -1.0), M_PI, 1e-15);
  EXPECT_NEAR(det::detAtan2(-1.0, -1e-300), -M_PI / 2, 1e-15);
}

TEST(DetMath, Atan2fIsSinglePrecisionAccurate) {
  Rng rng(11);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const float y = static_cast<float>(rng.uniform(-50.0, 50.0));
    const float x = static_cast<float>(rng.uniform(-50.0, 50.0));
    const double want = std::atan2(static_cast<double>(y), static_cast<double>(x));
    worst = std::fmax(worst, std::fabs(static_cast<double>(det::detAtan2f(y, x)) - want));
  }
  EXPECT_LT(worst, 5e-7);
  EXPECT_EQ(det::detAtan2f(0.0f, 0.0f), 0.0f);
}

TEST(DetMath, WrapAngleRange) {
  for (double a = -50.0; a < 50.0; a += 0.01) {
    const double w = det::wrapAngle(a);
    EXPECT_GT(w, -M_PI);
    EXPECT_LE(w, M_PI);
    EXPECT_NEAR(std::remainder(w - a, 2 * M_PI), 0.0, 1e-12);
  }
  EXPECT_EQ(det::wrapAngle(-det::kPi), det::kPi);
  EXPECT_NEAR(det::angleDiff(3.0, -3.0), 6.0 - 2 * M_PI, 1e-15);
  EXPECT_NEAR(det::angleDiff(-3.0, 3.0), 2 * M_PI - 6.0, 1e-15);
}

TEST(Rng, SameSeedSameSequenceDifferentSeedDifferent) {
  Rng a(42);
  Rng b(42);
  Rng c(43);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t va = a.nextU64();
    EXPECT_EQ(va, b.nextU64());
    differ += va != c.nextU64();
  }
  EXPECT_GT(differ, 990);
}

// Reference value of xoshiro256** seeded by splitmix64(0): first output of the published
// reference implementations (state from splitmix64 starting at 0).
TEST(Rng, SplitmixMatchesReference) {
  std::uint64_t s = 0;
  EXPECT_EQ(splitmix64(s), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(splitmix64(s), 0x6e789e6aa1b965f4ULL);
}

TEST(Rng, UniformAndNormalMoments) {
  Rng rng(5);
  const int n = 400000;
  double su = 0, su2 = 0, sn = 0, sn2 = 0, sn4 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform01();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    su2 += u * u;
    const double z = rng.normal();
    sn += z;
    sn2 += z * z;
    sn4 += z * z * z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.002);
  EXPECT_NEAR(su2 / n - 0.25, 1.0 / 12.0, 0.001);
  EXPECT_NEAR(sn / n, 0.0, 0.006);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
  EXPECT_NEAR(sn4 / n, 3.0, 0.05);  // kurtosis of a normal
}

}  // namespace
}  // namespace signloc
