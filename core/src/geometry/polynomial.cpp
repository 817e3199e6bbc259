#include "signloc/geometry/polynomial.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "target_clones.hpp"

namespace signloc {
namespace {

inline bool allFinite(double a, double b, double c, double d = 0.0, double e = 0.0) noexcept {
  return std::isfinite(a) && std::isfinite(b) && std::isfinite(c) && std::isfinite(d) &&
         std::isfinite(e);
}

// cos(acos(c) / 3) for c in [-1, 1], without libm's acos and cos (they dominated the P3P's
// resolvent step). With s = sqrt((1 + c) / 2) = cos(acos(c) / 2) the function is analytic in s on
// [0, 1] (~ 0.5 + s / sqrt(3) at s = 0, ~ 1 - (1 - s) 4/9 at s = 1), so a degree-10 least-squares
// polynomial in s is accurate to 7.1e-11 (measured on 1e5 points); evaluated by Estrin's scheme
// for a short dependency chain. Callers polish the cubic root with a Newton step afterwards.
inline double cosThirdOfAcos(double c) noexcept {
  const double s = std::sqrt(0.5 * (1.0 + c));
  const double s2 = s * s, s4 = s2 * s2, s8 = s4 * s4;
  const double e01 = 0.500000000070492812488 + 0.577350251546917230113 * s;
  const double e23 = -0.111110375518832688996 + 0.0534462667336447070118 * s;
  const double e45 = -0.0328182917828517599946 + 0.022339256168999117812 * s;
  const double e67 = -0.0153233983412050840655 + 0.00943851926271683071776 * s;
  const double e89 = -0.00453613137821638988209 + 0.00142620790873218926519 * s;
  const double e10 = -0.000212304722500873067494;
  const double lo = (e01 + e23 * s2) + (e45 + e67 * s2) * s4;
  const double hi = e89 + e10 * s2;
  return lo + hi * s8;
}

// Cube root of x >= 0 for solveCubic (not on P3P's path, which uses inverseCubeRootPositive)
// without libm's cbrt (which goes through frexp/ldexp calls): an exponent-divided-by-three bit
// estimate (relative error < 4 %) and two Halley steps y <- y (y^3 + 2x) / (2y^3 + x) (cubic
// convergence: < 7e-15 relative, measured on 1e7 values over 2^-900..2^900). Callers polish the
// cubic root with a Newton step afterwards, so the last bits do not matter. Subnormal and huge x
// are rescaled by exact powers of two (2^300 -> 2^100) first. Non-positive or NaN x gives 0.
inline double cubeRootNonNegative(double x) noexcept {
  if (!(x > 0.0)) return 0.0;
  double scale = 1.0;
  if (x < 1e-300) {
    x *= 0x1p300;
    scale = 0x1p-100;
  } else if (x > 1e300) {
    x *= 0x1p-300;
    scale = 0x1p100;
  }
  if (!(x < 1e300)) return x;  // +inf
  std::uint64_t u;
  std::memcpy(&u, &x, sizeof u);
  u = u / 3 + 0x2A9F7893782DA1CEULL;
  double y;
  std::memcpy(&y, &u, sizeof y);
  for (int i = 0; i < 2; ++i) {
    const double y3 = y * y * y;
    y = y * ((y3 + 2.0 * x) / (2.0 * y3 + x));  // the ratio first: y * (...) could underflow
  }
  return y * scale;
}

// x^(-1/3) for x > 0 without any division (the hot path of largestRootUnpolished, where
// Cardano needs both x^(1/3) = x z^2 and its reciprocal z; Halley steps for the cube root plus
// Cardano's P/(3A) would be three divisions in a row): a bit estimate
// I(z) = K - I(x)/3 (K tuned for the smallest maximum relative error, 3.4e-2) and kNewtonSteps
// division-free Newton steps z <- z (4 - x z^3) / 3 (error -2 e^2 per step: 2.3e-3, 1.1e-5,
// 2.3e-10, then rounding level; P3P takes 3 and leaves the rest to the Newton step on the cubic
// that follows). x z^3 is formed as (x z) z^2 so that neither factor overflows for x in
// [1e-300, 1e300]; x outside is rescaled by 2^300 or 2^-300 first (exact; the result by 2^100
// or 2^-100). Non-positive or NaN x gives 0; +inf gives 0 (as x^(-1/3)).
template <int kNewtonSteps>
inline double inverseCubeRootPositive(double x) noexcept {
  if (!(x > 0.0)) return 0.0;
  double scale = 1.0;
  if (x < 1e-300) {
    x *= 0x1p300;
    scale = 0x1p100;
  } else if (x > 1e300) {
    x *= 0x1p-300;
    scale = 0x1p-100;
  }
  if (!(x < 1e300)) return 0.0;  // +inf
  std::uint64_t u;
  std::memcpy(&u, &x, sizeof u);
  u = 0x553EF0FDDEB851ECULL - u / 3;
  double z;
  std::memcpy(&z, &u, sizeof z);
  constexpr double kThird = 1.0 / 3.0, kFourThirds = 4.0 / 3.0;
  for (int i = 0; i < kNewtonSteps; ++i) {
    const double xz3 = (x * z) * (z * z);
    z = z * (kFourThirds - kThird * xz3);
  }
  return z * scale;
}

inline double cubicValue(double a, double b, double c, double d, double x) noexcept {
  return ((a * x + b) * x + c) * x + d;
}

inline double quarticValue(double a, double b, double c, double d, double e, double x) noexcept {
  return (((a * x + b) * x + c) * x + d) * x + e;
}

// One Newton step x - p(x)/p'(x), kept only when it is finite and lowers |p|.
inline double polishCubicRoot(double a, double b, double c, double d, double x) noexcept {
  const double f = cubicValue(a, b, c, d, x);
  const double df = (3.0 * a * x + 2.0 * b) * x + c;
  if (f == 0.0 || df == 0.0) return x;
  const double x1 = x - f / df;
  if (!std::isfinite(x1)) return x;
  return std::fabs(cubicValue(a, b, c, d, x1)) < std::fabs(f) ? x1 : x;
}

inline double polishQuarticRoot(double a, double b, double c, double d, double e,
                                double x) noexcept {
  const double f = quarticValue(a, b, c, d, e, x);
  const double df = ((4.0 * a * x + 3.0 * b) * x + 2.0 * c) * x + d;
  if (f == 0.0 || df == 0.0) return x;
  const double x1 = x - f / df;
  if (!std::isfinite(x1)) return x;
  return std::fabs(quarticValue(a, b, c, d, e, x1)) < std::fabs(f) ? x1 : x;
}

// Roots of the monic quadratic w^2 + s w + t, appended to out[n...]; near-real complex pairs
// contribute their real part twice.
inline int monicQuadraticRoots(double s, double t, double tolerance, double* out) noexcept {
  const double h = -0.5 * s;
  const double disc = h * h - t;
  if (disc >= 0.0) {
    const double root = std::sqrt(disc);
    const double big = h + std::copysign(root, h);  // |big| >= |other root|: no cancellation
    out[0] = big;
    out[1] = big != 0.0 ? t / big : 0.0;
    return 2;
  }
  const double im = std::sqrt(-disc);
  if (im <= tolerance * (1.0 + std::fabs(h))) {
    out[0] = h;
    out[1] = h;
    return 2;
  }
  return 0;
}

// The closed-form largest root of the monic cubic x^3 + b x^2 + c x + d before any Newton
// step (callers polish: largestRootOfMonicCubic in the usual way, the quartic's factorisation
// with its square root in parallel). Finite input assumed. Kept out of line: inlined into
// solveQuartic, GCC laid this branch out as cold code (a 64-bit DIV for the bit estimate,
// selects instead of predicted branches) and the quartic measured slower.
[[gnu::noinline]] SIGNLOC_SCALAR_KERNEL double largestRootUnpolished(double b, double c,
                                                                     double d) noexcept {
  constexpr int kInverseCubeRootSteps = 3;
  // x = t - b/3: t^3 + P t + Q = 0.
  constexpr double kThird = 1.0 / 3.0;
  const double b3 = b * kThird;
  const double P = c - b * b3;
  const double Q = (2.0 * b3 * b3 - c) * b3 + d;
  const double half_q = 0.5 * Q;
  const double third_p = P * kThird;
  const double disc = half_q * half_q + third_p * third_p * third_p;
  double t;
  if (disc > 0.0) {
    // One real root; the cube root of the larger-magnitude term avoids cancellation.
    // t = A - (P/3)/A with A = -sgn(Q) w^(1/3), w = |Q/2| + sqrt(disc): with z = w^(-1/3),
    // A = -sgn(Q) w z^2 and 1/A = -sgn(Q) z, so t = -sgn(Q) z (w z - P/3) needs no division.
    const double w = std::fabs(half_q) + std::sqrt(disc);
    const double z = inverseCubeRootPositive<kInverseCubeRootSteps>(w);
    const double tz = z * (w * z - third_p);
    t = half_q >= 0.0 ? -tz : tz;
  } else if (third_p < 0.0) {
    // cos(phi) = -(Q/2) / rho^3 with rho = sqrt(-P/3), written -(Q/2) rho / (P/3)^2 so that
    // the division runs in parallel with the square root.
    const double rho = std::sqrt(-third_p);
    double cos_phi = (-half_q / (third_p * third_p)) * rho;
    cos_phi = std::min(1.0, std::max(-1.0, cos_phi));
    t = 2.0 * rho * cosThirdOfAcos(cos_phi);
  } else {
    t = 0.0;  // P == 0 and Q == 0: triple root
  }
  return t - b3;
}

}  // namespace

int solveQuadratic(double a, double b, double c, std::array<double, 2>& roots) noexcept {
  if (!allFinite(a, b, c)) return 0;
  if (a == 0.0) {
    if (b == 0.0) return 0;
    roots[0] = -c / b;
    return std::isfinite(roots[0]) ? 1 : 0;
  }
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0 || !std::isfinite(disc)) return 0;
  const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
  if (q == 0.0) {  // b == 0 and c == 0: double root at 0
    roots[0] = 0.0;
    roots[1] = 0.0;
    return 2;
  }
  roots[0] = q / a;
  roots[1] = c / q;
  int n = 0;
  for (int i = 0; i < 2; ++i) {
    if (std::isfinite(roots[i])) roots[n++] = roots[i];
  }
  return n;
}

double largestRootOfMonicCubic(double b, double c, double d) noexcept {
  if (!allFinite(b, c, d)) return 0.0;
  const double x = polishCubicRoot(1.0, b, c, d, largestRootUnpolished(b, c, d));
  return std::isfinite(x) ? x : 0.0;
}

int solveCubic(double a, double b, double c, double d, std::array<double, 3>& roots,
               double near_real_tolerance) noexcept {
  if (!allFinite(a, b, c, d)) return 0;
  const double scale = std::max(std::max(std::fabs(b), std::fabs(c)), std::fabs(d));
  if (a == 0.0 || std::fabs(a) <= 1e-15 * scale) {
    std::array<double, 2> r2{};
    const int n = solveQuadratic(b, c, d, r2);
    for (int i = 0; i < n; ++i)
      roots[static_cast<std::size_t>(i)] = r2[static_cast<std::size_t>(i)];
    return n;
  }
  const double bn = b / a, cn = c / a, dn = d / a;
  if (!allFinite(bn, cn, dn)) return 0;
  const double b3 = bn / 3.0;
  const double P = cn - bn * b3;
  const double Q = (2.0 * b3 * b3 - cn) * b3 + dn;
  const double half_q = 0.5 * Q;
  const double third_p = P / 3.0;
  const double disc = half_q * half_q + third_p * third_p * third_p;
  int n = 0;
  if (disc > 0.0) {
    const double A =
        -cubeRootNonNegative(std::fabs(half_q) + std::sqrt(disc)) * (half_q >= 0.0 ? 1.0 : -1.0);
    const double Bc = A != 0.0 ? -third_p / A : 0.0;
    roots[0] = A + Bc - b3;
    n = 1;
    // The other two roots are -(A+Bc)/2 - b/3 +- i sqrt(3)/2 (A - Bc): keep a near-real pair.
    const double re = -0.5 * (A + Bc) - b3;
    const double im = 0.8660254037844386 * std::fabs(A - Bc);
    if (im <= near_real_tolerance * (1.0 + std::fabs(re))) {
      roots[1] = re;
      roots[2] = re;
      n = 3;
    }
  } else if (third_p < 0.0) {
    const double rho = std::sqrt(-third_p);
    double cos_phi = -half_q / (rho * rho * rho);
    cos_phi = std::min(1.0, std::max(-1.0, cos_phi));
    const double phi3 = std::acos(cos_phi) / 3.0;
    constexpr double kTwoPiOver3 = 2.0943951023931954923;
    roots[0] = 2.0 * rho * std::cos(phi3) - b3;
    roots[1] = 2.0 * rho * std::cos(phi3 - kTwoPiOver3) - b3;
    roots[2] = 2.0 * rho * std::cos(phi3 + kTwoPiOver3) - b3;
    n = 3;
  } else {
    roots[0] = roots[1] = roots[2] = -b3;
    n = 3;
  }
  int kept = 0;
  for (int i = 0; i < n; ++i) {
    const double x = polishCubicRoot(1.0, bn, cn, dn, roots[static_cast<std::size_t>(i)]);
    if (std::isfinite(x)) roots[static_cast<std::size_t>(kept++)] = x;
  }
  return kept;
}

SIGNLOC_SCALAR_KERNEL int solveQuartic(double a, double b, double c, double d, double e,
                                       std::array<double, 4>& roots,
                                       const QuarticOptions& options) noexcept {
  if (!allFinite(a, b, c, d, e)) return 0;
  const double scale =
      std::max(std::max(std::fabs(b), std::fabs(c)), std::max(std::fabs(d), std::fabs(e)));
  if (a == 0.0 || std::fabs(a) <= 1e-15 * scale) {
    std::array<double, 3> r3{};
    const int n = solveCubic(b, c, d, e, r3, options.near_real_tolerance);
    for (int i = 0; i < n; ++i)
      roots[static_cast<std::size_t>(i)] = r3[static_cast<std::size_t>(i)];
    return n;
  }
  const double inv_a = 1.0 / a;
  // |b|, |c|, |d|, |e| < 1e15 |a| here, so the normalised coefficients are finite exactly when
  // 1/a is (it overflows for a subnormal a).
  if (!std::isfinite(inv_a)) return 0;
  const double bn = b * inv_a, cn = c * inv_a, dn = d * inv_a, en = e * inv_a;
  const double bn2 = bn * bn;
  if (bn2 > 64.0 * std::fabs(cn) && bn2 * std::fabs(bn) > 512.0 * std::fabs(dn) &&
      bn2 * bn2 > 4096.0 * std::fabs(en)) {
    // One root dominates (|y0| ~ |b| >> the others): the shift by -b/4 would bury the others
    // in cancellation. Find y0 by Newton from -b + c/b, divide it out from the constant end
    // (stable for the largest root), and solve the remaining cubic in closed form.
    double y0 = -bn + cn / bn;
    for (int it = 0; it < 3; ++it) y0 = polishQuarticRoot(1.0, bn, cn, dn, en, y0);
    if (std::isfinite(y0) && y0 != 0.0) {
      const double inv_y0 = 1.0 / y0;
      const double k0 = -en * inv_y0;  // y^3 + k2 y^2 + k1 y + k0
      const double k1 = (k0 - dn) * inv_y0;
      const double k2 = (k1 - cn) * inv_y0;
      std::array<double, 3> r3{};
      const int n3 = solveCubic(1.0, k2, k1, k0, r3, options.near_real_tolerance);
      int kept = 0;
      roots[static_cast<std::size_t>(kept++)] = y0;
      for (int i = 0; i < n3; ++i) {
        double y = r3[static_cast<std::size_t>(i)];
        if (options.polish) y = polishQuarticRoot(1.0, bn, cn, dn, en, y);
        if (std::isfinite(y)) roots[static_cast<std::size_t>(kept++)] = y;
      }
      return kept;
    }
  }
  // Depressed quartic w^4 + p w^2 + q w + r, y = w - b/4.
  const double b4 = 0.25 * bn;
  const double b4sq = b4 * b4;
  const double p = cn - 6.0 * b4sq;
  const double q = dn - 2.0 * cn * b4 + 8.0 * b4sq * b4;
  const double r = en - dn * b4 + cn * b4sq - 3.0 * b4sq * b4sq;
  // Resolvent: m = alpha^2 >= 0, the largest root, polished by one Newton step. The step is
  // not waited for: sqrt(m0) and 1/m0 of the closed-form root m0 run in parallel with it and
  // are corrected to second order in rel = step/m0 (|rel| <= 1e-6, so the neglected terms are
  // <= 1e-18 relative); otherwise (m0 <= 0, a large step) the usual guarded step and sqrt.
  // The step is kept without re-evaluating the resolvent (from 1e-6 of a root Newton improves
  // it or stays at rounding level).
  const double rb = 2.0 * p, rc = p * p - 4.0 * r, rd = -q * q;
  const double m0 = largestRootUnpolished(rb, rc, rd);
  const double step = (((m0 + rb) * m0 + rc) * m0 + rd) / ((3.0 * m0 + 2.0 * rb) * m0 + rc);
  const double sqrt_m0 = std::sqrt(std::fabs(m0));
  const double inv_m0 = 1.0 / m0;
  const double rel = step * inv_m0;
  double m, alpha, q_over_m;
  if (m0 > 0.0 && std::fabs(rel) <= 1e-6) {
    m = m0 - step;
    alpha = sqrt_m0 * (1.0 - rel * (0.5 + 0.125 * rel));  // sqrt(m0 (1 - rel))
    q_over_m = q * inv_m0 * (1.0 + rel * (1.0 + rel));    // q / (m0 (1 - rel))
  } else {
    m = polishCubicRoot(1.0, rb, rc, rd, m0);
    if (!(m > 0.0)) m = 0.0;  // also NaN
    alpha = std::sqrt(m);
    q_over_m = m > 0.0 ? q / m : 0.0;
  }
  const double sum = p + m;  // G + B
  const double disc_t = sum * sum - 4.0 * r;
  // Error estimates (header): q/alpha is the better difference when m * s >= (G - B)^2 with
  // s = |p| + sqrt|r|; compared squared (s^2 ~ p^2 + |r| within a factor 2) to avoid a sqrt.
  double diff;  // G - B
  if (alpha > 0.0 && m * m * (p * p + std::fabs(r)) >= disc_t * disc_t) {
    diff = q_over_m * alpha;  // = q / alpha
  } else {
    diff = std::copysign(std::sqrt(std::max(0.0, disc_t)), q);
  }
  const double beta = 0.5 * (sum - diff);
  const double gamma = 0.5 * (sum + diff);
  double w[4];
  int n = monicQuadraticRoots(alpha, beta, options.near_real_tolerance, w);
  n += monicQuadraticRoots(-alpha, gamma, options.near_real_tolerance, w + n);
  int kept = 0;
  for (int i = 0; i < n; ++i) {
    double y = w[i] - b4;
    if (options.polish) y = polishQuarticRoot(1.0, bn, cn, dn, en, y);
    if (std::isfinite(y)) roots[static_cast<std::size_t>(kept++)] = y;
  }
  return kept;
}

}  // namespace signloc
