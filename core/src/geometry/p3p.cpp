// P3P in the shifted/scaled Grunert variables; see p3p.hpp for the formulation and docs/p3p.md
// for the measurements behind each choice.
#include "signloc/geometry/p3p.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>

#include "signloc/geometry/polynomial.hpp"
#include "target_clones.hpp"

namespace signloc {
namespace {

// Pair order used everywhere: k = 0 -> (0,1), 1 -> (0,2), 2 -> (1,2).
constexpr int kPairI[3] = {0, 0, 1};
constexpr int kPairJ[3] = {1, 2, 2};

// Smallest accepted delta = 1 - cos(angle) between two bearings (angle ~ 1.4e-7 rad).
constexpr double kMinDelta = 1e-14;
// Smallest accepted sin(angle) of the point triangle at P0 (collinear points are degenerate).
constexpr double kMinTriangleSine = 1e-9;
// Complex root pairs of the quartic kept as candidates (scaled variable, roots are O(1)).
constexpr double kNearRealTolerance = 1e-2;
// |D(Y)| below this (D = coefficient of X in the linear combination of the conics, O(1) in the
// scaled variables) makes X = -G/D unreliable: both roots of the first conic are tried instead.
constexpr double kLinearXThreshold = 1e-2;
// Newton on the distance equations: stop when the relative residual is at rounding level.
constexpr double kConvergedResidual = 1e-14;
constexpr int kMaxRefineSteps = 4;
// A refined candidate is a solution only when its relative residual is at most this.
constexpr double kAcceptResidual = 1e-10;
// Two solutions are the same when every depth agrees to this fraction of the triangle size.
constexpr double kDuplicateDepth = 1e-9;

// Three coordinates and a zero lane (GCC/Clang vector extension: SSE2/NEON pairs on the
// baseline targets, one AVX register in the x86-64-v3/v4 clones). Local variables only (never a
// parameter or return value, whose ABI would differ between the clones).
typedef double Vec4 __attribute__((vector_size(32)));

// Lane permutations (y, z, x, 0) and (z, x, y, 0) for the cross product: one shuffle each.
#if defined(__clang__)
#define SIGNLOC_YZX(v) __builtin_shufflevector(v, v, 1, 2, 0, 3)
#define SIGNLOC_ZXY(v) __builtin_shufflevector(v, v, 2, 0, 1, 3)
#else
typedef long long Vec4Index __attribute__((vector_size(32)));
#define SIGNLOC_YZX(v) __builtin_shuffle(v, Vec4Index{1, 2, 0, 3})
#define SIGNLOC_ZXY(v) __builtin_shuffle(v, Vec4Index{2, 0, 1, 3})
#endif

// CameraPose as stored by the pose loop: R's nine doubles column-major, then t.
constexpr std::size_t kPoseTOffset = 9 * sizeof(double);
static_assert(sizeof(CameraPose) == 12 * sizeof(double) && offsetof(CameraPose, R) == 0 &&
                  offsetof(CameraPose, t) == kPoseTOffset,
              "CameraPose must be 12 packed doubles");

struct Candidate {
  double s[3];
  double residual;
};

struct DistanceSystem {
  double delta[3];    // 1 - cos(theta_ij)
  double d2[3];       // |P_i - P_j|^2
  double inv_sum_d2;  // 1 / (d2[0] + d2[1] + d2[2])
};

// max_k |F_k| / sum(d2) with F_k = (s_i - s_j)^2 + 2 delta_k s_i s_j - d2_k (relative to the
// triangle's size; one division per call instead of three).
inline double residuals(const DistanceSystem& sys, const double s[3], double F[3]) noexcept {
  double worst = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double si = s[kPairI[k]], sj = s[kPairJ[k]];
    const double diff = si - sj;
    F[k] = diff * diff + 2.0 * sys.delta[k] * si * sj - sys.d2[k];
    worst = std::max(worst, std::fabs(F[k]));
  }
  return worst * sys.inv_sum_d2;
}

// Newton's method on the three distance equations (a square system, so Gauss–Newton = Newton),
// the 3x3 step solved by Cramer's rule. Stops at rounding level, when the residual stops
// decreasing, or after kMaxRefineSteps. Returns the final relative residual.
inline double refineDepths(const DistanceSystem& sys, double s[3]) noexcept {
  double F[3];
  double res = residuals(sys, s, F);
  for (int step = 0; step < kMaxRefineSteps && res > kConvergedResidual; ++step) {
    // Row k has nonzeros in columns i and j: dF/ds_i = 2(s_i - s_j) + 2 delta s_j,
    // dF/ds_j = -2(s_i - s_j) + 2 delta s_i.
    const double d01 = s[0] - s[1], d02 = s[0] - s[2], d12 = s[1] - s[2];
    const double j00 = 2.0 * (d01 + sys.delta[0] * s[1]);
    const double j01 = 2.0 * (-d01 + sys.delta[0] * s[0]);
    const double j10 = 2.0 * (d02 + sys.delta[1] * s[2]);
    const double j12 = 2.0 * (-d02 + sys.delta[1] * s[0]);
    const double j21 = 2.0 * (d12 + sys.delta[2] * s[2]);
    const double j22 = 2.0 * (-d12 + sys.delta[2] * s[1]);
    // J = [j00 j01 0; j10 0 j12; 0 j21 j22]
    const double det = j00 * (-j12 * j21) - j01 * (j10 * j22);
    if (!(std::fabs(det) > 0.0)) break;
    const double inv_det = 1.0 / det;
    // adj(J) * F
    const double x0 = ((-j12 * j21) * F[0] + (-j01 * j22) * F[1] + (j01 * j12) * F[2]) * inv_det;
    const double x1 = ((-j10 * j22) * F[0] + (j00 * j22) * F[1] + (-j00 * j12) * F[2]) * inv_det;
    const double x2 = ((j10 * j21) * F[0] + (-j00 * j21) * F[1] + (-j01 * j10) * F[2]) * inv_det;
    const double t[3] = {s[0] - x0, s[1] - x1, s[2] - x2};
    double Ft[3];
    const double res_t = residuals(sys, t, Ft);
    if (!(res_t < res)) break;
    s[0] = t[0], s[1] = t[1], s[2] = t[2];
    F[0] = Ft[0], F[1] = Ft[1], F[2] = Ft[2];
    res = res_t;
  }
  return res;
}

}  // namespace

SIGNLOC_SCALAR_KERNEL int solveP3P(const std::array<Eigen::Vector3d, 3>& bearings,
                                   const std::array<Eigen::Vector3d, 3>& points,
                                   std::array<CameraPose, 4>& solutions) {
  // ---- Input checks and normalised bearings ------------------------------------------------
  // One finiteness test for all 18 inputs: x * 0 is 0 for finite x and NaN for NaN / Inf.
  double nonfinite = 0.0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d& b = bearings[static_cast<std::size_t>(i)];
    const Eigen::Vector3d& P = points[static_cast<std::size_t>(i)];
    nonfinite += (b.x() + b.y() + b.z() + P.x() + P.y() + P.z()) * 0.0;
  }
  if (!(nonfinite == 0.0)) return 0;
  Eigen::Vector3d f[3];
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector3d& b = bearings[static_cast<std::size_t>(i)];
    if (!(b.z() > 0.0)) return 0;  // behind the camera (or in its plane), or zero
    const double n2 = b.squaredNorm();
    // Unit bearings (the contract) are used as given; others are normalised.
    if (std::fabs(n2 - 1.0) <= 4e-16) {
      f[i] = b;
    } else {
      if (!(n2 > 0.0) || !std::isfinite(n2)) return 0;
      f[i] = b * (1.0 / std::sqrt(n2));
    }
  }
  DistanceSystem sys;
  double delta_max = 0.0;
  for (int k = 0; k < 3; ++k) {
    sys.delta[k] = 0.5 * (f[kPairI[k]] - f[kPairJ[k]]).squaredNorm();
    if (!(sys.delta[k] > kMinDelta)) return 0;  // coincident / parallel bearings
    delta_max = std::max(delta_max, sys.delta[k]);
    sys.d2[k] =
        (points[static_cast<std::size_t>(kPairI[k])] - points[static_cast<std::size_t>(kPairJ[k])])
            .squaredNorm();
    if (!(sys.d2[k] > 0.0)) return 0;  // coincident points
  }
  const double sum_d2 = sys.d2[0] + sys.d2[1] + sys.d2[2];
  const Eigen::Vector3d pa = points[1] - points[0];
  const Eigen::Vector3d pb = points[2] - points[0];
  const Eigen::Vector3d pn = pa.cross(pb);
  const double pn2 = pn.squaredNorm();
  if (!(pn2 > kMinTriangleSine * kMinTriangleSine * sys.d2[0] * sys.d2[1]) ||
      !std::isfinite(pn2 * sum_d2))
    return 0;  // collinear points (or coordinates so large that they overflow)
  // One division for three reciprocals: 1/sum_d2, 1/d2_02, 1/|pn|^2.
  const double inv_all = 1.0 / (sum_d2 * sys.d2[1] * pn2);
  if (!(inv_all > 0.0) || !std::isfinite(inv_all)) return 0;
  sys.inv_sum_d2 = sys.d2[1] * pn2 * inv_all;
  const double inv_d2_02 = sum_d2 * pn2 * inv_all;
  const double inv_pn2 = sum_d2 * sys.d2[1] * inv_all;

  // ---- Quartic in Y = (s2/s0 - 1)/eps ------------------------------------------------------
  // 1/eps = eps / (2 delta_max): the division runs in parallel with the square root instead of
  // after it (both are on the critical path of the solve).
  const double inv_dmax = 1.0 / delta_max;
  const double eps = std::sqrt(2.0 * delta_max);
  const double inv_eps = 0.5 * eps * inv_dmax;
  const double A = sys.delta[0] * inv_dmax;  // e01
  const double B = sys.delta[1] * inv_dmax;  // e02
  const double C = sys.delta[2] * inv_dmax;  // e12
  const double K1 = sys.d2[0] * inv_d2_02;
  const double K2 = sys.d2[2] * inv_d2_02;
  // Conic 1: X^2 + p1 X + g1(Y) = 0; conic 2: X^2 + p2(Y) X + g2(Y) = 0.
  const double p1 = A * eps;
  const double h2 = -K1, h1 = -K1 * B * eps, h0 = A - K1 * B;  // g1 = h2 Y^2 + h1 Y + h0
  // D = p2 - p1 = d1 Y + d0; G = g2 - g1 = G2 Y^2 + G1 Y + G0; X = -G / D.
  const double d1 = C * eps * eps - 2.0, d0 = (C - A) * eps;
  const double KB = B * (K1 - K2);
  const double G2 = 1.0 - K2 + K1, G1 = eps * (C + KB), G0 = C - A + KB;
  // Resultant: G^2 - p1 G D + g1 D^2 = 0.
  const double a4 = G2 * G2 + h2 * d1 * d1;
  const double a3 = 2.0 * G2 * G1 - p1 * G2 * d1 + h1 * d1 * d1 + 2.0 * h2 * d1 * d0;
  const double a2 = G1 * G1 + 2.0 * G2 * G0 - p1 * (G2 * d0 + G1 * d1) + h0 * d1 * d1 +
                    2.0 * h1 * d1 * d0 + h2 * d0 * d0;
  const double a1 = 2.0 * G1 * G0 - p1 * (G1 * d0 + G0 * d1) + 2.0 * h0 * d1 * d0 + h1 * d0 * d0;
  const double a0 = G0 * G0 - p1 * G0 * d0 + h0 * d0 * d0;
  std::array<double, 4> Y{};
  QuarticOptions qopt;
  qopt.near_real_tolerance = kNearRealTolerance;
  qopt.polish = false;  // the distance-equation refinement below polishes
  const int n_y = solveQuartic(a4, a3, a2, a1, a0, Y, qopt);

  // ---- Candidates: X from Y, then depths -------------------------------------------------
  // s0 follows from the sum of the three scaled equations: s0^2 eps^2 (Q01 + Q02 + Q12) =
  // sum d_ij^2. On the linear path X = -G/D is never formed: with N = (Q01 + Q02 + Q12) D^2,
  //   s0 = K |D| / sqrt(N),  s1 = s0 (1 + eps X) = K sgn(D) (D - eps G) / sqrt(N),  K =
  //   sqrt(sum)/eps,
  // one square root and one division per candidate.
  const double root_sum_d2 = std::sqrt(sum_d2);
  const double K = root_sum_d2 * inv_eps;
  Candidate cand[8];
  int n_seed = 0;
  for (int r = 0; r < n_y; ++r) {
    const double y = Y[static_cast<std::size_t>(r)];
    // An accepted complex pair arrives as two equal values: one pass with both X roots.
    if (r > 0 && y == Y[static_cast<std::size_t>(r - 1)]) continue;
    const bool pair_head = r + 1 < n_y && y == Y[static_cast<std::size_t>(r + 1)];
    const double v = 1.0 + eps * y;
    if (!(v > 0.0)) continue;
    const double Q02 = y * y + B * v;
    const double D = d1 * y + d0;
    if (!pair_head && std::fabs(D) > kLinearXThreshold * (1.0 + std::fabs(y))) {
      const double G = (G2 * y + G1) * y + G0;
      const double uD = D - eps * G;  // (1 + eps X) D
      const double GyD = G + y * D;   // -(X - Y) D
      // (A + C v) D is formed while G is still being evaluated: two multiplications fewer.
      const double N = (G * G + GyD * GyD) + Q02 * D * D + ((A + C * v) * D) * uD;
      if (!(N > 0.0)) continue;
      const double w = (K / N) * std::sqrt(N);  // = K / sqrt(N), division parallel to sqrt
      Candidate& c = cand[n_seed];
      c.s[0] = std::fabs(D) * w;
      c.s[1] = (D > 0.0 ? uD : -uD) * w;
      c.s[2] = c.s[0] * v;
      if (c.s[1] > 0.0) ++n_seed;
    } else {
      const double g1 = (h2 * y + h1) * y + h0;
      const double half = -0.5 * p1;
      const double root = std::sqrt(std::max(0.0, half * half - g1));
      for (const double x : {half + root, half - root}) {
        const double u = 1.0 + eps * x;
        if (!(u > 0.0)) continue;
        const double qsum = x * x + A * u + Q02 + (x - y) * (x - y) + C * u * v;
        if (!(qsum > 0.0)) continue;
        Candidate& c = cand[n_seed];
        c.s[0] = (K / qsum) * std::sqrt(qsum);
        c.s[1] = c.s[0] * u;
        c.s[2] = c.s[0] * v;
        ++n_seed;
      }
    }
  }
  // ---- Refinement on the distance equations ----------------------------------------------
  // Candidates stay where the seed loop wrote them; the later stages pass indices. (Copying a
  // Candidate moves 16 bytes at a time over fields just written by separate 8-byte stores,
  // which defeats store-to-load forwarding and stalls every copy.)
  int accepted[8];
  int n_cand = 0;
  for (int i = 0; i < n_seed; ++i) {
    Candidate& c = cand[i];
    c.residual = refineDepths(sys, c.s);
    if (!(c.residual <= kAcceptResidual)) continue;
    if (!(c.s[0] > 0.0 && c.s[1] > 0.0 && c.s[2] > 0.0)) continue;
    accepted[n_cand++] = i;
  }

  // ---- Merge duplicates (keep the smaller residual), at most four ------------------------
  const double dup_tol = kDuplicateDepth * root_sum_d2;
  int unique[8];
  int n_unique = 0;
  for (int i = 0; i < n_cand; ++i) {
    const Candidate& ci = cand[accepted[i]];
    bool merged = false;
    for (int j = 0; j < n_unique; ++j) {
      const Candidate& cj = cand[unique[j]];
      if (std::fabs(ci.s[0] - cj.s[0]) <= dup_tol && std::fabs(ci.s[1] - cj.s[1]) <= dup_tol &&
          std::fabs(ci.s[2] - cj.s[2]) <= dup_tol) {
        if (ci.residual < cj.residual) unique[j] = accepted[i];
        merged = true;
        break;
      }
    }
    if (!merged) unique[n_unique++] = accepted[i];
  }
  if (n_unique > 4) {  // more than four survivors cannot all be exact: keep the best residuals
    for (int i = 1; i < n_unique; ++i) {
      for (int j = i; j > 0 && cand[unique[j]].residual < cand[unique[j - 1]].residual; --j) {
        const int tmp = unique[j];
        unique[j] = unique[j - 1];
        unique[j - 1] = tmp;
      }
    }
    n_unique = 4;
  }

  // ---- Poses: R = [e1 e2 n_c] [pa pb pn]^-1, inverse by adjugate --------------------------
  const Eigen::Vector3d r0 = pb.cross(pn) * inv_pn2;
  const Eigen::Vector3d r1 = pn.cross(pa) * inv_pn2;
  const Eigen::Vector3d r2 = pn * inv_pn2;
  constexpr double kThird = 1.0 / 3.0;
  const Eigen::Vector3d p_mean = (points[0] + points[1] + points[2]) * kThird;
  // Every output is written once and never read back: with Eigen expressions the product went
  // through a stack temporary and t re-read pose.R, and those 16-byte loads of data just written
  // by 8-byte stores defeat store-to-load forwarding (measured: the poses cost ~50 ns per solve
  // that way). The arithmetic runs on the three coordinates at once (Vec4, lane 3 = 0): column b
  // of R is e1 rows[0][b] + e2 rows[1][b] + n_c rows[2][b], t = mean(c) - R p_mean. Each lane does
  // exactly the operations, in the same order, of the scalar formula for its coordinate, so the
  // result is bit-identical to scalar code on every target (-ffp-contract=off); the x86-64-v3/v4
  // clones do each step as one AVX instruction instead of three scalar ones.
  const double rows[3][3] = {
      {r0.x(), r0.y(), r0.z()}, {r1.x(), r1.y(), r1.z()}, {r2.x(), r2.y(), r2.z()}};
  const Vec4 fv[3] = {{f[0].x(), f[0].y(), f[0].z(), 0.0},
                      {f[1].x(), f[1].y(), f[1].z(), 0.0},
                      {f[2].x(), f[2].y(), f[2].z(), 0.0}};
  const double pmx = p_mean.x(), pmy = p_mean.y(), pmz = p_mean.z();
  int n_out = 0;
  for (int i = 0; i < n_unique; ++i) {
    const Candidate& ci = cand[unique[i]];
    const Vec4 c0 = fv[0] * ci.s[0], c1 = fv[1] * ci.s[1], c2 = fv[2] * ci.s[2];  // s_k f_k
    const Vec4 e1 = c1 - c0, e2 = c2 - c0;
    // n_c = e1 x e2 = e1.yzx e2.zxy - e1.zxy e2.yzx (lane 3: 0 * 0 - 0 * 0).
    const Vec4 nc = SIGNLOC_YZX(e1) * SIGNLOC_ZXY(e2) - SIGNLOC_ZXY(e1) * SIGNLOC_YZX(e2);
    Vec4 col[3];
    for (int b = 0; b < 3; ++b) col[b] = e1 * rows[0][b] + e2 * rows[1][b] + nc * rows[2][b];
    const Vec4 t = (c0 + c1 + c2) * kThird - ((col[0] * pmx + col[1] * pmy) + col[2] * pmz);
    // One finiteness test for the 12 entries (x * 0 is 0 for finite x, NaN otherwise).
    const Vec4 sum = (col[0] + col[1]) + (col[2] + t);
    if (!((sum[0] + sum[1] + sum[2]) * 0.0 == 0.0)) continue;
    // R (column-major) and t are 12 contiguous doubles: each column is stored as four lanes,
    // its zero lane overwritten by the next store (the last one by t), five stores instead of
    // twelve lane extractions.
    unsigned char* const out =
        reinterpret_cast<unsigned char*>(&solutions[static_cast<std::size_t>(n_out++)]);
    std::memcpy(out, &col[0], sizeof(Vec4));
    std::memcpy(out + 3 * sizeof(double), &col[1], sizeof(Vec4));
    std::memcpy(out + 6 * sizeof(double), &col[2], sizeof(Vec4));
    std::memcpy(out + kPoseTOffset, &t, 3 * sizeof(double));
  }
  return n_out;
}

}  // namespace signloc
