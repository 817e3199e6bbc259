// Deterministic elementary functions: the same bits on x86-64, aarch64 and armhf.
//
// Why: glibc's exp/log/sin/cos/atan2 are not guaranteed correctly rounded and their results
// differ in the last ulp between architectures (different code paths, FMA use). Anything that
// feeds back into the seeded particle filter's state (RNG normal draws, prediction, weights,
// resampling) would then diverge between the host and the boards. These versions use only
// +, -, *, / and sqrt (IEEE-754 correctly rounded everywhere) plus exact bit manipulation;
// the project builds with -ffp-contract=off so no FMA changes the rounding.
//
// Accuracy (checked in tests/core/math/test_deterministic_math.cpp against libm): a few ulp over
// the documented domains — plenty for a particle filter. Contracts:
// - detExp(x): any x; 0 below -745.2, +inf above 709.78, NaN for NaN.
// - detLog(x): x > 0 (subnormals included); -inf for 0, NaN for x < 0 or NaN, +inf for +inf.
// - detSinCos(x): |x| <= 1e5 rad (Cody-Waite reduction; larger arguments lose accuracy but stay
//   deterministic). The filter only passes wrapped angles.
// - detAtan2(y, x): all finite inputs, result in [-pi, pi]; atan2(0, 0) = 0.
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>

namespace signloc::det {

inline constexpr double kPi = 3.14159265358979311600e+00;
inline constexpr double kTwoPi = 6.28318530717958623200e+00;
inline constexpr double kHalfPi = 1.57079632679489655800e+00;
inline constexpr double kLn2 = 6.93147180559945286227e-01;

namespace detail {
inline double fromBits(std::uint64_t bits) noexcept {
  double d;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}
inline std::uint64_t toBits(double d) noexcept {
  std::uint64_t bits;
  std::memcpy(&bits, &d, sizeof bits);
  return bits;
}
/// 2^k for -1022 <= k <= 1023 (a normal number), exact.
inline double pow2(int k) noexcept {
  return fromBits(static_cast<std::uint64_t>(k + 1023) << 52);
}
/// Nearest integer of x as int, |x| < 2^30 (ties away from zero; exact and deterministic).
inline int roundToInt(double x) noexcept {
  return static_cast<int>(x < 0.0 ? x - 0.5 : x + 0.5);
}
/// Cody-Waite reduction x = k ln2 + r, |r| <= ln2/2; returns e^r by a degree-13 Taylor
/// polynomial (coefficients 1/n!, Horner) and k in *k, so e^x = result * 2^k. |x| <= 745.2.
inline double expReduced(double x, int* k) noexcept {
  constexpr double kInvLn2 = 1.44269504088896338700e+00;
  constexpr double kLn2Hi = 6.93147180369123816490e-01;  // low 32 bits zero: k * hi is exact
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  *k = roundToInt(x * kInvLn2);
  const double kd = static_cast<double>(*k);
  const double r = (x - kd * kLn2Hi) - kd * kLn2Lo;
  double p = 1.0 / 6227020800.0;  // 1/13!
  p = p * r + 1.0 / 479001600.0;  // 1/12!
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  return p;
}
}  // namespace detail

/// e^x. Cody-Waite reduction x = k ln2 + r, |r| <= ln2/2, degree-13 Taylor polynomial.
inline double detExp(double x) noexcept {
  if (!(x == x)) return x;  // NaN
  if (x > 709.78) return std::numeric_limits<double>::infinity();
  if (x < -745.2) return 0.0;
  int k;
  const double p = detail::expReduced(x, &k);
  if (k < -1021) {
    // Result is subnormal (or close): scale in two exact steps.
    return (p * detail::pow2(k + 600)) * detail::pow2(-600);
  }
  if (k > 1023) return (p * detail::pow2(k - 1)) * 2.0;
  return p * detail::pow2(k);
}

/// e^x for x <= 0, branch-free so loops over particles vectorise; the same bits as detExp
/// (for x <= 0 both results are p * 2^k with one final rounding). x below -745.2 (and NaN)
/// gives 0; positive x is outside the contract.
inline double detExpNonPositive(double x) noexcept {
  const bool tiny = !(x >= -745.2);
  const double xc = tiny ? -745.0 : x;
  int k;
  const double p = detail::expReduced(xc, &k);
  // 2^k in two normal factors (k >= -1075): the first product is exact, the second rounds once.
  const int k1 = k / 2;
  const int k2 = k - k1;
  const double result = (p * detail::pow2(k1)) * detail::pow2(k2);
  return tiny ? 0.0 : result;
}

/// Natural logarithm. x = 2^e * m, m in [sqrt(2)/2, sqrt(2)); log m = 2 atanh(s),
/// s = (m - 1)/(m + 1), |s| <= 0.1716, series to s^21.
inline double detLog(double x) noexcept {
  if (!(x > 0.0)) {
    if (x == 0.0) return -std::numeric_limits<double>::infinity();
    return std::numeric_limits<double>::quiet_NaN();  // negative or NaN
  }
  if (x == std::numeric_limits<double>::infinity()) return x;
  int e = 0;
  if (x < 2.2250738585072014e-308) {  // subnormal: make it normal first (exact)
    x *= 18014398509481984.0;         // 2^54
    e = -54;
  }
  std::uint64_t bits = detail::toBits(x);
  e += static_cast<int>((bits >> 52) & 0x7ff) - 1023;
  bits = (bits & 0x000fffffffffffffULL) | 0x3ff0000000000000ULL;  // m in [1, 2)
  double m = detail::fromBits(bits);
  if (m > 1.41421356237309504880) {
    m *= 0.5;  // exact
    ++e;
  }
  const double s = (m - 1.0) / (m + 1.0);
  const double z = s * s;
  double p = 1.0 / 21.0;
  p = p * z + 1.0 / 19.0;
  p = p * z + 1.0 / 17.0;
  p = p * z + 1.0 / 15.0;
  p = p * z + 1.0 / 13.0;
  p = p * z + 1.0 / 11.0;
  p = p * z + 1.0 / 9.0;
  p = p * z + 1.0 / 7.0;
  p = p * z + 1.0 / 5.0;
  p = p * z + 1.0 / 3.0;
  // log m = 2s + 2s*z*p; written as 2s + (2s*z*p) to keep the small part separate.
  const double two_s = s + s;
  const double log_m = two_s + two_s * (z * p);
  constexpr double kLn2Hi = 6.93147180369123816490e-01;
  constexpr double kLn2Lo = 1.90821492927058770002e-10;
  const double ed = static_cast<double>(e);
  return ed * kLn2Hi + (log_m + ed * kLn2Lo);
}

namespace detail {
/// sin(r), cos(r) for |r| <= pi/4 + a little: Taylor series to r^17 / r^18.
inline void sinCosKernel(double r, double* s, double* c) noexcept {
  const double z = r * r;
  double ps = -1.0 / 355687428096000.0;  // -1/17!
  ps = ps * z + 1.0 / 1307674368000.0;   // 1/15!
  ps = ps * z - 1.0 / 6227020800.0;      // -1/13!
  ps = ps * z + 1.0 / 39916800.0;        // 1/11!
  ps = ps * z - 1.0 / 362880.0;          // -1/9!
  ps = ps * z + 1.0 / 5040.0;            // 1/7!
  ps = ps * z - 1.0 / 120.0;             // -1/5!
  ps = ps * z + 1.0 / 6.0;               // 1/3!
  *s = r - r * z * ps;                   // r - r^3/6 + ...
  double pc = 1.0 / 6402373705728000.0;  // 1/18!
  pc = pc * z - 1.0 / 20922789888000.0;  // -1/16!
  pc = pc * z + 1.0 / 87178291200.0;     // 1/14!
  pc = pc * z - 1.0 / 479001600.0;       // -1/12!
  pc = pc * z + 1.0 / 3628800.0;         // 1/10!
  pc = pc * z - 1.0 / 40320.0;           // -1/8!
  pc = pc * z + 1.0 / 720.0;             // 1/6!
  pc = pc * z - 1.0 / 24.0;              // -1/4!
  pc = pc * z + 0.5;                     // 1/2!
  *c = 1.0 - z * pc;
}
}  // namespace detail

/// sin(x) and cos(x) together (quadrant reduction by pi/2 in three parts). Branch-free (the
/// quadrant is applied with selects) so loops over particles can vectorise.
inline void detSinCos(double x, double* sin_out, double* cos_out) noexcept {
  constexpr double kInvHalfPi = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;  // first 33 bits of pi/2
  constexpr double kPio2_2 = 6.07710050630396597660e-11;  // next 33 bits
  constexpr double kPio2_3 = 2.02226624879595063154e-21;  // the rest
  const int k = detail::roundToInt(x * kInvHalfPi);
  const double kd = static_cast<double>(k);
  const double r = ((x - kd * kPio2_1) - kd * kPio2_2) - kd * kPio2_3;
  double s;
  double c;
  detail::sinCosKernel(r, &s, &c);
  const bool odd = (k & 1) != 0;
  const double so = odd ? c : s;
  const double co = odd ? s : c;
  *sin_out = (k & 2) != 0 ? -so : so;
  *cos_out = ((k + 1) & 2) != 0 ? -co : co;
}

inline double detSin(double x) noexcept {
  double s;
  double c;
  detSinCos(x, &s, &c);
  return s;
}
inline double detCos(double x) noexcept {
  double s;
  double c;
  detSinCos(x, &s, &c);
  return c;
}

/// atan(t) for t in [0, 1], branch-light (selects instead of jumps, so loops over particles
/// can vectorize). fdlibm's reduction (breakpoints 7/16, 11/16) and minimax coefficients.
inline double detAtanUnit(double t) noexcept {
  // t' = (t - c) / (1 + c t) with c in {0, 0.5, 1}; atan t = atan c + atan t'.
  const bool lo_band = t < 0.4375;
  const bool mid_band = t < 0.6875;
  const double c = lo_band ? 0.0 : (mid_band ? 0.5 : 1.0);
  const double hi =
      lo_band ? 0.0 : (mid_band ? 4.63647609000806093515e-01 : 7.85398163397448278999e-01);
  const double lo =
      lo_band ? 0.0 : (mid_band ? 2.26987774529616870924e-17 : 3.06161699786838301793e-17);
  const double x = (t - c) / (1.0 + c * t);
  const double z = x * x;
  const double w = z * z;
  const double s1 =
      z * (3.33333333333329318027e-01 +
           w * (1.42857142725034663711e-01 +
                w * (9.09088713343650656196e-02 +
                     w * (6.66107313738753120669e-02 +
                          w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)))));
  const double s2 =
      w * (-1.99999999998764832476e-01 +
           w * (-1.11111104054623557880e-01 +
                w * (-7.69187620504482999495e-02 +
                     w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02))));
  return hi - ((x * (s1 + s2) - lo) - x);
}

/// atan2(y, x) in [-pi, pi], branch-light.
inline double detAtan2(double y, double x) noexcept {
  const double ay = y < 0.0 ? -y : y;
  const double ax = x < 0.0 ? -x : x;
  const bool swap = ay > ax;
  const double num = swap ? ax : ay;
  const double den = swap ? ay : ax;
  const double t = num / (den > 0.0 ? den : 1.0);  // num <= den, so 0/1 when both are 0
  double a = detAtanUnit(t);
  a = swap ? kHalfPi - a : a;
  a = x < 0.0 ? kPi - a : a;
  return y < 0.0 ? -a : a;
}

/// Single-precision atan2 (fdlibm's atanf reduction and coefficients, branch-light), error
/// below 2e-7 rad. Used where 4-wide float vectors pay off (the filter's correction kernel).
inline float detAtan2f(float y, float x) noexcept {
  const float ay = y < 0.0f ? -y : y;
  const float ax = x < 0.0f ? -x : x;
  const bool swap = ay > ax;
  const float num = swap ? ax : ay;
  const float den = swap ? ay : ax;
  const float t = num / (den > 0.0f ? den : 1.0f);
  const bool lo_band = t < 0.4375f;
  const bool mid_band = t < 0.6875f;
  const float c = lo_band ? 0.0f : (mid_band ? 0.5f : 1.0f);
  const float hi = lo_band ? 0.0f : (mid_band ? 4.6364760399e-01f : 7.8539812565e-01f);
  const float lo = lo_band ? 0.0f : (mid_band ? 5.0121582440e-09f : 3.7748947079e-08f);
  const float u = (t - c) / (1.0f + c * t);
  const float z = u * u;
  const float w = z * z;
  const float s1 = z * (3.3333328366e-01f + w * (1.4253635705e-01f + w * 6.1687607318e-02f));
  const float s2 = w * (-1.9999158382e-01f + w * -1.0648017377e-01f);
  float a = hi - ((u * (s1 + s2) - lo) - u);
  a = swap ? 1.57079632679489661923f - a : a;
  a = x < 0.0f ? 3.14159265358979323846f - a : a;
  return y < 0.0f ? -a : a;
}

/// Wraps an angle to (-pi, pi]. Exact for |a| <= 3 pi (one conditional step each way); larger
/// magnitudes are reduced by whole turns first.
inline double wrapAngle(double a) noexcept {
  if (a > 3.0 * kPi || a < -3.0 * kPi) {
    const double turns = static_cast<double>(detail::roundToInt(a / kTwoPi));
    a -= turns * kTwoPi;
  }
  a = a > kPi ? a - kTwoPi : a;
  a = a <= -kPi ? a + kTwoPi : a;
  return a;
}

/// Difference of two angles in (-pi, pi], both inputs in (-pi, pi] (branch-free).
inline double angleDiff(double a, double b) noexcept {
  double d = a - b;
  d = d > kPi ? d - kTwoPi : d;
  d = d <= -kPi ? d + kTwoPi : d;
  return d;
}

}  // namespace signloc::det
