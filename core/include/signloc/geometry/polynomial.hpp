// Closed-form real roots of quadratic, cubic and quartic polynomials (heap-free, no exceptions).
//
// Contract: every function writes the real roots it finds into `roots` and returns how many
// (multiple roots appear once per multiplicity, e.g. (x-1)^4 gives four roots near 1). Roots are
// not sorted. Non-finite coefficients give 0 roots; the output never contains NaN or Inf. When
// the leading coefficient is zero (or negligible, see below) the degree drops by one.
//
// Method
// - Quadratic: the cancellation-free pair q = -(b + sign(b) sqrt(b^2 - 4ac))/2, x1 = q/a,
//   x2 = c/q.
// - Cubic: depressed to t^3 + P t + Q (x = t - b/3a); Cardano with the cancellation-free cube root
//   when the discriminant Q^2/4 + P^3/27 > 0 (one real root), the trigonometric form
//   2 sqrt(-P/3) cos(phi/3 - 2 pi k/3) otherwise (three real roots); then one guarded Newton step
//   per root on the original cubic (kept only if it lowers |p(x)|).
// - Quartic: made monic and depressed (y = w - b/4) to w^4 + p w^2 + q w + r, then factored into
//   two REAL quadratics (w^2 + a w + B)(w^2 - a w + G) with a^2 = m, the largest root of the
//   resolvent cubic m^3 + 2p m^2 + (p^2 - 4r) m - q^2 (always >= 0 because the resolvent is
//   -q^2 <= 0 at m = 0), polished by one Newton step (with sqrt(m) and 1/m computed in parallel
//   with it and corrected to second order when the step is small). No discriminant of the quartic
//   is ever tested: Ferrari's case analysis is what drops clustered roots (see below).
//
// Conditioning analysis (why this is written the way it is)
// - A root of multiplicity k moves by O(eps^(1/k)) under a relative coefficient perturbation eps
//   (eps = 2.2e-16 for double): a double root is only good to ~1e-8, a triple to ~6e-6, a
//   quadruple to ~1.2e-4 relative to the root scale. No closed form (or any method working from
//   the rounded coefficients) can do better; what a solver can do is not LOSE such roots.
// - Losing them is the failure mode of the textbook formulas: a rounded double root becomes a
//   complex pair with |Im| ~ sqrt(eps) and a quadruple root two pairs with |Im| ~ eps^(1/4), so
//   any test "discriminant >= 0" or "|Im| == 0" returns nothing. This solver therefore keeps the
//   real part of a complex pair of a quadratic factor when |Im| <= tolerance * (1 + |Re|)
//   (QuarticOptions::near_real_tolerance, default 1e-3 > eps^(1/4) ~ 1.2e-4). That tolerance has
//   an absolute part, so roots must be O(1): CALLERS SHOULD SCALE THE VARIABLE so the roots of
//   interest have magnitude ~1 (signloc's P3P does, see p3p.hpp). A genuine complex pair closer to
//   the real axis than the tolerance is then reported as a (double) real root: callers that
//   need exactness must verify roots on their original equations (P3P refines and rejects).
// - The shift y = w - b/4 is exact in meaning but computes p, q, r from terms of size b^2, b^3,
//   b^4: if |b| >> root size the depressed coefficients lose ~log10(|b|/root) digits. Again,
//   scale and centre the variable so that b is O(1) or smaller (P3P's variable makes b = O(theta)).
// - The factorisation computes G - B either as q/a (accurate when a^2 is large) or as
//   sqrt((p + m)^2 - 4r) (accurate when a^2 is small); it picks the better of the two from their
//   error estimates (relative errors ~ eps*s/m and ~ eps*s^2/(G-B)^2, s = |p| + sqrt|r|).
// - One dominant root (monic |b| > 8 max(|c|^(1/2), |d|^(1/3), |e|^(1/4)): |y0| >~ 64x the
//   others) would make the -b/4
//   shift ruinous (the depressed constant carries an error ~ eps * (b/4)^4; measured: P3P's
//   scaled quartic with a root at -7471 lost its near-double pair at 0.80 to a 3e-3 error). That
//   root is found by Newton from -b + c/b, divided out from the constant end (backward deflation,
//   stable for the largest root) and the remaining cubic solved in closed form.
// - A leading coefficient below 1e-15 * max|coefficients| is treated as zero (the dropped root has
//   magnitude > ~1e15 relative to the others and is meaningless in double precision).
#pragma once

#include <array>

namespace signloc {

/// Real roots of a x^2 + b x + c (degree drops to linear when a == 0). Returns 0..2.
int solveQuadratic(double a, double b, double c, std::array<double, 2>& roots) noexcept;

/// Real roots of a x^3 + b x^2 + c x + d. Returns 0..3 (1 or 3 for a true cubic; a double root
/// is returned twice). A complex pair with |Im| <= near_real_tolerance * (1 + |Re|) is returned
/// as a double real root Re (a rounded double root; eps^(1/3) ~ 6e-6 < the default).
int solveCubic(double a, double b, double c, double d, std::array<double, 3>& roots,
               double near_real_tolerance = 1e-5) noexcept;

/// The largest real root of the monic cubic x^3 + b x^2 + c x + d (closed form + one Newton
/// step). A monic cubic always has one; the result is 0 for non-finite input. In the
/// three-real-roots case the factor cos(acos(c)/3) is evaluated by a degree-10 polynomial in
/// sqrt((1 + c)/2) (max error 7e-11, in which it is analytic) instead of libm's acos and cos; in
/// the one-real-root case Cardano takes w^(-1/3) by a bit estimate + three division-free Newton
/// steps (w^(1/3) = w z^2 and its reciprocal z both follow) instead of libm's cbrt; the Newton
/// step brings the root to rounding level. (The quartic uses the same closed form with its own
/// polish, see solveQuartic's comments in polynomial.cpp; it is the hot path of P3P.)
double largestRootOfMonicCubic(double b, double c, double d) noexcept;

struct QuarticOptions {
  /// Keep the real part of a complex pair when |Im| <= near_real_tolerance * (1 + |Re|).
  /// 0 keeps only exactly real pairs. See the conditioning analysis above.
  double near_real_tolerance = 1e-3;
  /// One guarded Newton step per root on the original quartic.
  bool polish = true;
};

/// Real (and near-real, see QuarticOptions) roots of a x^4 + b x^3 + c x^2 + d x + e.
/// Returns 0..4.
int solveQuartic(double a, double b, double c, double d, double e, std::array<double, 4>& roots,
                 const QuarticOptions& options = QuarticOptions()) noexcept;

}  // namespace signloc
