#include "signloc/geometry/polynomial.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

namespace signloc {
namespace {

// Coefficients (a..e) of a * prod (x - r_i).
std::array<double, 5> quarticFromRoots(double a, double r0, double r1, double r2, double r3) {
  // Expand step by step: start with a, multiply by (x - r).
  std::array<double, 5> c{a, 0, 0, 0, 0};  // c[0] x^k ... highest first, grows
  int deg = 0;
  for (double r : {r0, r1, r2, r3}) {
    std::array<double, 5> n{};
    for (int i = 0; i <= deg; ++i) {
      n[static_cast<std::size_t>(i)] += c[static_cast<std::size_t>(i)];
      n[static_cast<std::size_t>(i + 1)] -= r * c[static_cast<std::size_t>(i)];
    }
    c = n;
    ++deg;
  }
  return c;
}

// Largest distance from each expected root to the nearest returned root (every expected root
// must be matched by a distinct returned root).
template <std::size_t N>
double matchError(std::array<double, N> expected, const double* got, int n) {
  if (n != static_cast<int>(N)) return std::numeric_limits<double>::infinity();
  std::array<bool, N> used{};
  double worst = 0.0;
  for (double x : expected) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_i = N;
    for (std::size_t i = 0; i < N; ++i) {
      if (used[i]) continue;
      const double d = std::fabs(got[i] - x);
      if (d < best) best = d, best_i = i;
    }
    if (best_i == N) return std::numeric_limits<double>::infinity();
    used[best_i] = true;
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(Quadratic, KnownRootsAndLinearAndNoRealRoots) {
  std::array<double, 2> r{};
  ASSERT_EQ(solveQuadratic(1.0, -3.0, 2.0, r), 2);
  EXPECT_LT(matchError<2>({1.0, 2.0}, r.data(), 2), 1e-15);
  // Cancellation-prone: roots 1e-9 and 1e9.
  ASSERT_EQ(solveQuadratic(1.0, -(1e9 + 1e-9), 1.0, r), 2);
  EXPECT_NEAR(std::min(r[0], r[1]), 1e-9, 1e-24);
  ASSERT_EQ(solveQuadratic(0.0, 2.0, -1.0, r), 1);
  EXPECT_DOUBLE_EQ(r[0], 0.5);
  EXPECT_EQ(solveQuadratic(1.0, 0.0, 1.0, r), 0);
  EXPECT_EQ(solveQuadratic(0.0, 0.0, 1.0, r), 0);
  EXPECT_EQ(solveQuadratic(std::nan(""), 0.0, 1.0, r), 0);
}

TEST(Cubic, ThreeDistinctRoots) {
  std::array<double, 3> r{};
  // 2 (x-1)(x+2)(x-3) = 2x^3 - 4x^2 - 10x + 12
  ASSERT_EQ(solveCubic(2.0, -4.0, -10.0, 12.0, r), 3);
  EXPECT_LT(matchError<3>({1.0, -2.0, 3.0}, r.data(), 3), 1e-13);
}

TEST(Cubic, OneRealRoot) {
  std::array<double, 3> r{};
  // (x - 2)(x^2 + 1) = x^3 - 2x^2 + x - 2
  ASSERT_EQ(solveCubic(1.0, -2.0, 1.0, -2.0, r), 1);
  EXPECT_NEAR(r[0], 2.0, 1e-14);
  EXPECT_NEAR(largestRootOfMonicCubic(-2.0, 1.0, -2.0), 2.0, 1e-14);
}

// x^3 = c: the one-real-root branch takes a cube root (no libm cbrt; bit estimate + Halley
// steps). Over the range where (c/2)^2, the discriminant, is a normal double.
TEST(Cubic, PureCubeRoots) {
  for (const double c : {1e-150, 3e-101, 1e-20, 0.125, 1.0, 2.0, 8.0, 27.0, 1e20, 7e100, 1e150}) {
    const double expected = std::cbrt(c);
    if (c < 1e14) {  // solveCubic treats a leading 1 below 1e-15 x the others as zero
      std::array<double, 3> r{};
      ASSERT_GE(solveCubic(1.0, 0.0, 0.0, -c, r), 1) << c;
      EXPECT_NEAR(r[0], expected, 4e-16 * expected) << c;
    }
    EXPECT_NEAR(largestRootOfMonicCubic(0.0, 0.0, -c), expected, 4e-16 * expected) << c;
    EXPECT_NEAR(largestRootOfMonicCubic(0.0, 0.0, c), -expected, 4e-16 * expected) << c;
  }
}

TEST(Cubic, TripleAndDoubleRoots) {
  std::array<double, 3> r{};
  // (x - 1)^3: rounding limits the accuracy to ~eps^(1/3).
  const int n = solveCubic(1.0, -3.0, 3.0, -1.0, r);
  ASSERT_GE(n, 1);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(r[static_cast<std::size_t>(i)], 1.0, 1e-4);
  // (x - 1)^2 (x + 2) = x^3 - 3x + 2
  const int n2 = solveCubic(1.0, 0.0, -3.0, 2.0, r);
  ASSERT_GE(n2, 1);
  bool has_minus_two = false;
  for (int i = 0; i < n2; ++i) {
    const double x = r[static_cast<std::size_t>(i)];
    EXPECT_TRUE(std::fabs(x - 1.0) < 1e-6 || std::fabs(x + 2.0) < 1e-12) << x;
    has_minus_two |= std::fabs(x + 2.0) < 1e-12;
  }
  EXPECT_TRUE(has_minus_two);
  EXPECT_NEAR(largestRootOfMonicCubic(0.0, -3.0, 2.0), 1.0, 1e-6);
}

TEST(Cubic, LargestRootSeeded) {
  // Three real roots (the trigonometric branch) and one real root (Cardano), well separated.
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> uni(-5.0, 5.0);
  int bad = 0;
  for (int k = 0; k < 20000; ++k) {
    std::array<double, 3> x{uni(rng), uni(rng), uni(rng)};
    std::sort(x.begin(), x.end());
    if (x[2] - x[1] < 1e-2) continue;
    const double b = -(x[0] + x[1] + x[2]);
    const double c = x[0] * x[1] + x[0] * x[2] + x[1] * x[2];
    const double d = -x[0] * x[1] * x[2];
    if (std::fabs(largestRootOfMonicCubic(b, c, d) - x[2]) > 1e-11 * (1.0 + std::fabs(x[2]))) ++bad;
    // (x - r)(x^2 + 1): one real root.
    const double r = uni(rng);
    if (std::fabs(largestRootOfMonicCubic(-r, 1.0, -r) - r) > 1e-12 * (1.0 + std::fabs(r))) ++bad;
  }
  EXPECT_EQ(bad, 0);
}

TEST(Cubic, DegenerateLeadingCoefficientAndNaN) {
  std::array<double, 3> r{};
  ASSERT_EQ(solveCubic(0.0, 1.0, -3.0, 2.0, r), 2);
  EXPECT_LT(matchError<2>({1.0, 2.0}, r.data(), 2), 1e-15);
  EXPECT_EQ(solveCubic(1.0, std::numeric_limits<double>::infinity(), 0.0, 0.0, r), 0);
  EXPECT_EQ(largestRootOfMonicCubic(std::nan(""), 0.0, 0.0), 0.0);
}

TEST(Quartic, FourDistinctRoots) {
  std::array<double, 4> r{};
  const auto c = quarticFromRoots(3.0, -1.5, 0.25, 2.0, 7.0);
  ASSERT_EQ(solveQuartic(c[0], c[1], c[2], c[3], c[4], r), 4);
  EXPECT_LT(matchError<4>({-1.5, 0.25, 2.0, 7.0}, r.data(), 4), 1e-12);
}

TEST(Quartic, TwoRealRootsAndAComplexPair) {
  std::array<double, 4> r{};
  // (x - 1)(x + 3)(x^2 + 2x + 5): pair -1 +- 2i is far from real and must be dropped.
  // (x^2 + 2x - 3)(x^2 + 2x + 5) = x^4 + 4x^3 + 6x^2 + 4x - 15
  ASSERT_EQ(solveQuartic(1.0, 4.0, 6.0, 4.0, -15.0, r), 2);
  EXPECT_LT(matchError<2>({1.0, -3.0}, r.data(), 2), 1e-13);
}

TEST(Quartic, NoRealRoots) {
  std::array<double, 4> r{};
  EXPECT_EQ(solveQuartic(1.0, 0.0, 5.0, 0.0, 4.0, r), 0);  // (x^2+1)(x^2+4)
}

TEST(Quartic, QuadrupleRootIsNotLost) {
  std::array<double, 4> r{};
  // (x - 1)^4 = x^4 - 4x^3 + 6x^2 - 4x + 1; roots are good to ~eps^(1/4) only.
  const int n = solveQuartic(1.0, -4.0, 6.0, -4.0, 1.0, r);
  ASSERT_EQ(n, 4);
  for (int i = 0; i < n; ++i) EXPECT_NEAR(r[static_cast<std::size_t>(i)], 1.0, 1e-3);
  // -4 (x - 1)^4 (the P3P quartic's limit on sign geometry in the textbook variable), and a
  // quadruple root at 0.
  ASSERT_EQ(solveQuartic(-4.0, 16.0, -24.0, 16.0, -4.0, r), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r[static_cast<std::size_t>(i)], 1.0, 1e-3);
  ASSERT_EQ(solveQuartic(1.0, 0.0, 0.0, 0.0, 0.0, r), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r[static_cast<std::size_t>(i)], 0.0, 1e-12);
}

TEST(Quartic, TwoDoubleRoots) {
  std::array<double, 4> r{};
  const auto c = quarticFromRoots(1.0, 0.5, 0.5, -2.0, -2.0);
  ASSERT_EQ(solveQuartic(c[0], c[1], c[2], c[3], c[4], r), 4);
  EXPECT_LT(matchError<4>({0.5, 0.5, -2.0, -2.0}, r.data(), 4), 1e-6);
}

TEST(Quartic, ClosePairs) {
  std::array<double, 4> r{};
  for (double gap : {1e-3, 1e-5, 1e-7}) {
    const auto c = quarticFromRoots(1.0, 1.0, 1.0 + gap, -2.0, 3.0);
    ASSERT_EQ(solveQuartic(c[0], c[1], c[2], c[3], c[4], r), 4) << gap;
    // A close pair is limited by ~eps / gap (and by ~sqrt(eps) as gap -> 0).
    const double tol = std::min(1e-7, 1e-14 / gap) + 1e-12;
    EXPECT_LT(matchError<4>({1.0, 1.0 + gap, -2.0, 3.0}, r.data(), 4), tol) << gap;
  }
  // Two close pairs around +-1 (the weak-perspective P3P limit).
  const auto c = quarticFromRoots(2.0, 1.0, 1.0 + 1e-4, -1.0, -1.0 - 1e-4);
  ASSERT_EQ(solveQuartic(c[0], c[1], c[2], c[3], c[4], r), 4);
  EXPECT_LT(matchError<4>({1.0, 1.0 + 1e-4, -1.0, -1.0 - 1e-4}, r.data(), 4), 1e-10);
}

TEST(Quartic, DominantRootDoesNotBuryACloseRealPair) {
  // From a P3P general-set problem: a small leading coefficient puts one root near -7.5e3; a
  // plain shift by -b/4 moves the close pair near 0.8 by ~3e-3.
  std::array<double, 4> r{};
  const auto c = quarticFromRoots(-6.7e-5, -7471.4, 0.643, 0.8016, 0.8065);
  ASSERT_EQ(solveQuartic(c[0], c[1], c[2], c[3], c[4], r), 4);
  EXPECT_LT(matchError<4>({-7471.4, 0.643, 0.8016, 0.8065}, r.data(), 4), 1e-9);
  // Also with polishing off, as P3P calls it.
  QuarticOptions raw;
  raw.polish = false;
  ASSERT_EQ(solveQuartic(c[0], c[1], c[2], c[3], c[4], r, raw), 4);
  EXPECT_LT(matchError<4>({-7471.4, 0.643, 0.8016, 0.8065}, r.data(), 4), 1e-9);
}

TEST(Cubic, NearRealPairIsKeptAsDoubleRoot) {
  std::array<double, 3> r{};
  // (x - 3)(x^2 - 2x + 1 + 1e-14): pair 1 +- 1e-7 i (a rounded double root).
  const double q = 1.0 + 1e-14;
  ASSERT_EQ(solveCubic(1.0, -5.0, 6.0 + q, -3.0 * q, r), 3);
  EXPECT_LT(matchError<3>({3.0, 1.0, 1.0}, r.data(), 3), 1e-6);
  EXPECT_EQ(solveCubic(1.0, -5.0, 6.0 + q, -3.0 * q, r, 0.0), 1);
}

TEST(Quartic, ExactRealOnlyModeDropsNearRealPairs) {
  std::array<double, 4> r{};
  // (x^2 + 1e-8)(x - 2)(x - 3): the pair +-1e-4 i is "near real" by default, not with 0.
  const auto base = quarticFromRoots(1.0, 2.0, 3.0, 0.0, 0.0);  // x^2 (x-2)(x-3)
  QuarticOptions exact;
  exact.near_real_tolerance = 0.0;
  // add 1e-8 * (x-2)(x-3) = 1e-8 (x^2 - 5x + 6)
  const double c2 = base[2] + 1e-8, c3 = base[3] - 5e-8, c4 = base[4] + 6e-8;
  EXPECT_EQ(solveQuartic(base[0], base[1], c2, c3, c4, r, exact), 2);
  EXPECT_EQ(solveQuartic(base[0], base[1], c2, c3, c4, r), 4);
}

TEST(Quartic, DegenerateLeadingCoefficientAndNonFinite) {
  std::array<double, 4> r{};
  // 0 x^4 + (x - 1)(x - 2)(x - 4)
  ASSERT_EQ(solveQuartic(0.0, 1.0, -7.0, 14.0, -8.0, r), 3);
  EXPECT_LT(matchError<3>({1.0, 2.0, 4.0}, r.data(), 3), 1e-12);
  EXPECT_EQ(solveQuartic(1.0, std::nan(""), 0.0, 0.0, -1.0, r), 0);
  EXPECT_EQ(solveQuartic(0.0, 0.0, 0.0, 0.0, 0.0, r), 0);
}

TEST(Quartic, RandomRootsSeeded) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> uni(-3.0, 3.0);
  std::array<double, 4> r{};
  int worst_fail = 0;
  for (int k = 0; k < 20000; ++k) {
    std::array<double, 4> x{uni(rng), uni(rng), uni(rng), uni(rng)};
    std::sort(x.begin(), x.end());
    double min_gap = 1e9;
    for (int i = 0; i < 3; ++i)
      min_gap =
          std::min(min_gap, x[static_cast<std::size_t>(i + 1)] - x[static_cast<std::size_t>(i)]);
    if (min_gap < 1e-3) continue;
    const auto c = quarticFromRoots(uni(rng) + 4.0, x[0], x[1], x[2], x[3]);
    const int n = solveQuartic(c[0], c[1], c[2], c[3], c[4], r);
    if (matchError<4>(x, r.data(), n) > 1e-9) ++worst_fail;
  }
  EXPECT_EQ(worst_fail, 0);
}

}  // namespace
}  // namespace signloc
