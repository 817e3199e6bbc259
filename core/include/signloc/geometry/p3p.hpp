// Perspective-three-point (P3P): camera poses from three bearings and three known points.
//
// Problem (the paper's §3.2; Grunert 1841, as formulated by Fischler & Bolles, "Random Sample
// Consensus", CACM 24(6), 1981): unit bearings f_i (camera frame) of three points P_i (sign or
// world frame) with known side lengths d_ij = |P_i - P_j|. The unknown depths s_i > 0 satisfy the
// law of cosines
//     s_i^2 + s_j^2 - 2 s_i s_j cos(theta_ij) = d_ij^2,   (ij) in {01, 02, 12},
// which is solved here in the equivalent cancellation-free form
//     (s_i - s_j)^2 + 2 delta_ij s_i s_j = d_ij^2,   delta_ij = 1 - cos(theta_ij) = |f_i -
//     f_j|^2/2.
// With Grunert's ratios u = s1/s0, v = s2/s0, eliminating s0 gives two conics in (u, v); their
// resultant in v is the Fischler–Bolles quartic, with up to four real roots (Wolf et al. 1991:
// usually two are physical). Each root gives u, then s0, the camera-frame points c_i = s_i f_i,
// and the rigid motion X_cam = R * X + t mapping the triangle P onto c.
//
// Why a textbook implementation fails on signs, and what is done instead (docs/p3p.md has the
// measurements): the E's three corners are seen from 2–30 m, so the bearings span only
// theta ~ 0.005–0.1 rad; the three depths are nearly equal, and the textbook quartic in v is close
// to -4 (v - 1)^4 with all four roots clustered at v = 1 + O(theta). Computing cos(theta) = f_i.f_j
// and then 1 - cos loses log10(1/theta^2) digits, the depressed coefficients after Ferrari's shift
// are O(theta^2..theta^4) but formed from O(1) terms, and discriminant tests drop the roots. Here:
//  1. delta_ij comes from |f_i - f_j|^2 / 2 (no 1 - cos cancellation), and the unknowns are the
//     SHIFTED, SCALED ratios  X = (u - 1)/eps,  Y = (v - 1)/eps,  eps = sqrt(2 max delta_ij),
//     with e_ij = delta_ij / max delta and distance ratios K1 = d01^2/d02^2, K2 = d12^2/d02^2.
//     The equations become  X^2 + e01 (1 + eps X) = K1 Q02,  (X - Y)^2 + e12 (1 + eps X)(1 + eps Y)
//     = K2 Q02,  Q02 = Y^2 + e02 (1 + eps Y): every coefficient is O(1) and accurate to rounding,
//     the roots are O(1) (they measure relative depth differences over the triangle size), and as
//     eps -> 0 the quartic tends to an EVEN quartic (the weak-perspective "Necker" pairs +-Y)
//     instead of a quadruple root. Tolerances are therefore scale-free.
//  2. The quartic is factored into two real quadratics from the largest resolvent-cubic root
//     (polynomial.hpp); complex pairs with |Im| <= 1e-2 (1 + |Re|) are kept as candidates (a
//     rounded double root), and nothing returns early.
//  3. X follows from the linear combination of the two conics; where that is ill-conditioned
//     (its coefficient vanishes, which happens exactly at the Necker pairs with v ~ 1, e.g. a sign
//     yawed but not pitched) both roots of the first conic are tried.
//  4. Every candidate is refined by Newton/Gauss–Newton on the three distance equations above
//     (closed-form 3x3 solve, <= 4 steps, skipped once the residual is at rounding level), then
//     rejected unless its residual is <= 1e-10 * sum d_ij^2, its depths positive and its points in
//     front of the camera; near-identical depth triples are merged.
//  5. R = [c1-c0, c2-c0, n_c] [P1-P0, P2-P0, n_P]^-1 (n = cross product of the two edges), the
//     inverse by adjugate; t = centroid(c) - R centroid(P).
//
// Conventions: bearings are direction vectors in the camera frame (x right, y down, z forward;
// they are normalised here) and must point in front of the camera (z > 0). X_cam = R * X + t.
// Degenerate input — non-finite values, a zero or backward (z <= 0) bearing, two bearings within
// ~1e-7 rad of each other, coincident or collinear points — gives 0 solutions. The solver never
// writes NaN, never allocates, and is safe to call from real-time code.
#pragma once

#include <Eigen/Core>
#include <array>

namespace signloc {

/// A camera pose: X_cam = R * X + t (X in the sign/world frame, X_cam in the camera frame).
struct CameraPose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

/// Solves P3P. `bearings`: unit vectors in the camera frame toward the three points; `points`: the
/// same three points in the sign/world frame. Writes every physically valid solution (positive
/// depths, in front of the camera, no duplicates) to solutions[0..n) and returns n (0..4).
int solveP3P(const std::array<Eigen::Vector3d, 3>& bearings,
             const std::array<Eigen::Vector3d, 3>& points, std::array<CameraPose, 4>& solutions);

}  // namespace signloc
