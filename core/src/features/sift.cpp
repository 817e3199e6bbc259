// DoG keypoints and SIFT descriptors; see signloc/features/sift.hpp for the contract.
//
// Gaussian levels are 8.8 fixed point (intensity x 256, see SiftDetector::Pixel); all arithmetic
// is float; thresholds given on the [0, 1] scale are multiplied by 255 x 256. Hot loops are plain
// row loops over restrict pointers so the compiler vectorises them; every element is computed by
// the same operations in the same order whatever the vector width, which keeps the result identical
// across targets.
#include "signloc/features/sift.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

#include "sift_kernels_neon.hpp"
#include "target_clones.hpp"

namespace signloc {

namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kTwoPi = 6.28318530717959f;
constexpr int kDescCells = 4;  // d
constexpr int kDescBins = 8;   // n
constexpr int kTableSize = 2 * SiftDetector::kMaxKernelRadius + 1;

/// atan2 in (-pi, pi], |error| < 1e-5 rad; the same float operations on every target (libm
/// atan2f differs between libcs and is slower).
inline float fastAtan2(float y, float x) noexcept {
  const float ax = std::fabs(x);
  const float ay = std::fabs(y);
  const float mx = ax > ay ? ax : ay;
  const float mn = ax > ay ? ay : ax;
  const float a = mn / (mx + 1e-30f);
  const float s = a * a;
  const float r0 = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  const float r1 = ay > ax ? 1.57079637f - r0 : r0;
  const float r2 = x < 0.0f ? kPi - r1 : r1;
  return y < 0.0f ? -r2 : r2;
}

/// Index of i in [0, n) under reflect-101 borders (OpenCV's default: ... 2 1 | 0 1 2 ... ).
inline int reflect101(int i, int n) noexcept {
  if (i >= 0 && i < n) return i;  // the common case, without the division below
  if (n == 1) return 0;
  if (i < 0 && i > -n) return -i;  // one reflection (the blur's borders)
  if (i >= n && i < 2 * n - 1) return 2 * n - 2 - i;
  const int period = 2 * (n - 1);
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - i;
}

inline int roundToInt(float x) noexcept {
  return static_cast<int>(std::floor(x + 0.5f));
}

/// Half of a normalised Gaussian kernel, k[0..r]; returns r.
int makeKernel(float sigma, float radius_sigmas, float* k) noexcept {
  int r = static_cast<int>(std::ceil(static_cast<double>(radius_sigmas * sigma)));
  if (r < 1) r = 1;
  if (r > SiftDetector::kMaxKernelRadius) r = SiftDetector::kMaxKernelRadius;
  double w[SiftDetector::kMaxKernelRadius + 1];
  double sum = 0.0;
  const double s2 = 2.0 * static_cast<double>(sigma) * static_cast<double>(sigma);
  for (int t = 0; t <= r; ++t) {
    w[t] = std::exp(-static_cast<double>(t * t) / s2);
    sum += t == 0 ? w[t] : 2.0 * w[t];
  }
  for (int t = 0; t <= r; ++t) k[t] = static_cast<float>(w[t] / sum);
  return r;
}

// On x86-64 the row kernels also get an AVX2 build chosen at load time (ifunc): twice the
// lanes of the SSE2 baseline; the kernels over whole image rows (blur, DoG, extremum
// pre-filter) also an AVX-512 build (x86-64-v4), which does not pay off on the short window rows
// of the orientation histogram. Same operations per element, so the same results.
// (SIGNLOC_ROW_KERNEL / SIGNLOC_IMAGE_KERNEL: core/src/target_clones.hpp.)

SIGNLOC_IMAGE_KERNEL void rowDiff(float* __restrict out, const std::uint16_t* __restrict a,
                                  const std::uint16_t* __restrict b, int n) noexcept {
#if SIGNLOC_SIFT_NEON
  sift_neon::rowDiffNeon(out, a, b, n);
#else
  for (int x = 0; x < n; ++x) out[x] = static_cast<float>(a[x]) - static_cast<float>(b[x]);
#endif
}

/// hx[x] = max(d[x - 1], d[x], d[x + 1]) and hn[x] = the minimum, for x in [0, n) (d[-1] and
/// d[n] readable): the horizontal half of the separable 3 x 3 maximum / minimum, computed once
/// per DoG row and reused by the three rows of which it is a neighbour (see candidateMask).
/// Only the first two rows of a layer come here (the scan computes the others itself), so it
/// has no target clones.
/// max and min of d[x - 1], d[x], d[x + 1] (one select per statement, so that it vectorises).
inline __attribute__((always_inline)) void extremes3At(const float* __restrict d, int x, float& hx,
                                                       float& hn) noexcept {
  const float a = d[x - 1] > d[x] ? d[x - 1] : d[x];
  const float b = d[x - 1] < d[x] ? d[x - 1] : d[x];
  hx = a > d[x + 1] ? a : d[x + 1];
  hn = b < d[x + 1] ? b : d[x + 1];
}

void rowExtremes3(float* __restrict hx, float* __restrict hn, const float* __restrict d,
                  int n) noexcept {
  for (int x = 0; x < n; ++x) extremes3At(d, x, hx[x], hn[x]);
}

/// m[x] = 1 where c[x] > t_max (< t_min) and >= (<=) its 8 neighbours in the rows above, at
/// and below. The 3 x 3 maximum (minimum) is separable: hx_up / hx_c (hn_up / hn_c) are the
/// 3-wide row maxima (minima) of the two upper rows from the previous calls (rowExtremes3),
/// those of the lower row dn are computed here and stored to hx_dn / hn_dn for the next two
/// rows. The 3 x 3 maximum includes c[x] itself, which changes nothing: c[x] >= max(8
/// neighbours, c[x]) exactly when c[x] >= max(8 neighbours); the maximum of a set is the same
/// whatever the order (DoG values are never NaN; -0 and +0 compare equal), so the mask is that
/// of the 8-neighbour test. 8 min / max per entry instead of 14. The pointers address x = 0 of
/// the range; dn[x - 1] and dn[x + 1] must be readable. Branch-free so that it vectorises.
SIGNLOC_IMAGE_KERNEL void candidateMask(std::uint8_t* __restrict m, const float* __restrict c,
                                        const float* __restrict dn, const float* __restrict hx_up,
                                        const float* __restrict hx_c, float* __restrict hx_dn,
                                        const float* __restrict hn_up, const float* __restrict hn_c,
                                        float* __restrict hn_dn, float t_max, float t_min,
                                        int n) noexcept {
  for (int x = 0; x < n; ++x) {
    float hx, hn;
    extremes3At(dn, x, hx, hn);
    hx_dn[x] = hx;
    hn_dn[x] = hn;
    float mx = hx_up[x] > hx_c[x] ? hx_up[x] : hx_c[x];
    mx = mx > hx ? mx : hx;
    float mn = hn_up[x] < hn_c[x] ? hn_up[x] : hn_c[x];
    mn = mn < hn ? mn : hn;
    const float v = c[x];
    const bool is_max = (v > t_max) & (v >= mx);
    const bool is_min = (v < t_min) & (v <= mn);
    m[x] = static_cast<std::uint8_t>(is_max | is_min);
  }
}

/// The rows of the extremum scan at one y: the DoG rows at y and y + 1 and the 3-wide row
/// maxima / minima (rowExtremes3) at y - 1, y (read) and y + 1 (written). All address x = 0 of
/// the searched range.
struct ScanRows {
  const float* c;
  const float* dn;
  const float* hx_up;
  const float* hx_c;
  float* hx_dn;
  const float* hn_up;
  const float* hn_c;
  float* hn_dn;
};

/// candidateMask over n entries without a scalar remainder where n >= 64: the vector loops
/// take 64 entries per step (byte output) in the AVX-512 build, and the remainder would run one
/// scalar entry at a time; instead the last 64 entries are redone as one block (mask and row
/// extremes are pure functions of the rows read, so the overlap writes the same values).
inline void candidateMaskRow(std::uint8_t* m, const ScanRows& r, float t_max, float t_min,
                             int n) noexcept {
#if SIGNLOC_SIFT_NEON
  if (n >= 16) {
    sift_neon::candidateMaskNeon(m, r.c, r.dn, r.hx_up, r.hx_c, r.hx_dn, r.hn_up, r.hn_c, r.hn_dn,
                                 t_max, t_min, n);
    return;
  }
#endif
  constexpr int kBlock = 64;
  const int head = n >= kBlock ? n - n % kBlock : n;
  candidateMask(m, r.c, r.dn, r.hx_up, r.hx_c, r.hx_dn, r.hn_up, r.hn_c, r.hn_dn, t_max, t_min,
                head);
  if (head < n) {
    const int at = n - kBlock;
    candidateMask(m + at, r.c + at, r.dn + at, r.hx_up + at, r.hx_c + at, r.hx_dn + at,
                  r.hn_up + at, r.hn_c + at, r.hn_dn + at, t_max, t_min, kBlock);
  }
}

// Blur kernels with the radius as a template parameter: the taps are unrolled inside the loop
// over x, so each output is summed in a register (one load per tap and no store per tap) and the
// loop over x vectorises. The operations and their order per element are those of the generic
// loops below (k0 * centre, then += k_t * (pair) for t = 1 .. r; the pair of uint16 samples is
// added as integers, which is exact and equals the float sum), so every radius and every vector
// width gives the same values.
template <int R>
inline __attribute__((always_inline)) void columnsFixed(float* __restrict acc,
                                                        const std::uint16_t* const* up,
                                                        const std::uint16_t* const* dn,
                                                        const float* k, int n) noexcept {
  const std::uint16_t* __restrict u[R + 1];
  const std::uint16_t* __restrict d[R + 1];
  float kk[R + 1];
  for (int t = 0; t <= R; ++t) {
    u[t] = up[t];
    d[t] = dn[t];
    kk[t] = k[t];
  }
  for (int x = 0; x < n; ++x) {
    float s = kk[0] * static_cast<float>(u[0][x]);
    for (int t = 1; t <= R; ++t)
      s += kk[t] * static_cast<float>(static_cast<int>(u[t][x]) + static_cast<int>(d[t][x]));
    acc[x] = s;
  }
}

// Four output rows y .. y + 3 at once from the 2R + 4 source rows p[0 .. 2R + 3] = y - R ..
// y + 3 + R: each source sample is loaded and converted to float once for all four
// (neighbouring outputs share 2R of their 2R + 1 taps); each output's operations and order are
// those of columnsFixed, except that the pair is added in float after the conversion: both are
// integers below 2^16, so the float sum is exact and equals the converted integer sum.
template <int R>
inline __attribute__((always_inline)) void columnsFixedQuad(
    float* __restrict a0, float* __restrict a1, float* __restrict a2, float* __restrict a3,
    const std::uint16_t* const* rows, const float* k, int n) noexcept {
  const std::uint16_t* __restrict p[2 * R + 4];
  float kk[R + 1];
  for (int i = 0; i < 2 * R + 4; ++i) p[i] = rows[i];
  for (int t = 0; t <= R; ++t) kk[t] = k[t];
  for (int x = 0; x < n; ++x) {
    // Tap t of output j: the pair of source rows y + j - t, y + j + t.
    const auto tap = [&](int t, int j) {
      return kk[t] * (static_cast<float>(p[R + j - t][x]) + static_cast<float>(p[R + j + t][x]));
    };
    float s0 = kk[0] * static_cast<float>(p[R][x]);
    float s1 = kk[0] * static_cast<float>(p[R + 1][x]);
    float s2 = kk[0] * static_cast<float>(p[R + 2][x]);
    float s3 = kk[0] * static_cast<float>(p[R + 3][x]);
    // Fully unrolled (GCC's own limit would stop short, and the loop over x then stays scalar).
#pragma GCC unroll 16
    for (int t = 1; t <= R; ++t) {
      s0 += tap(t, 0);
      s1 += tap(t, 1);
      s2 += tap(t, 2);
      s3 += tap(t, 3);
    }
    a0[x] = s0;
    a1[x] = s1;
    a2[x] = s2;
    a3[x] = s3;
  }
}

template <int R>
inline __attribute__((always_inline)) void rowFixed(std::uint16_t* __restrict out,
                                                    const float* __restrict acc, const float* k,
                                                    int n) noexcept {
  float kk[R + 1];
  for (int t = 0; t <= R; ++t) kk[t] = k[t];
  for (int x = 0; x < n; ++x) {
    float s = kk[0] * acc[x];
    for (int t = 1; t <= R; ++t) s += kk[t] * (acc[x - t] + acc[x + t]);
    out[x] = static_cast<std::uint16_t>(static_cast<int>(s + 0.5f));
  }
}

// Radii with an unrolled kernel (defaults: 4 .. 10); larger ones take the generic loops.
#define SIGNLOC_FIXED_RADII(X) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11) X(12)

/// Vertical pass: acc[x] = k0 * up[0][x] + sum_t k_t * (up[t][x] + dn[t][x]).
SIGNLOC_IMAGE_KERNEL void blurColumns(float* __restrict acc, const std::uint16_t* const* up,
                                      const std::uint16_t* const* dn, const float* k, int r,
                                      int n) noexcept {
  switch (r) {
#define SIGNLOC_CASE(R)                 \
  case R:                               \
    columnsFixed<R>(acc, up, dn, k, n); \
    return;
    SIGNLOC_FIXED_RADII(SIGNLOC_CASE)
#undef SIGNLOC_CASE
    default:
      break;
  }
  const std::uint16_t* __restrict c = up[0];
  for (int x = 0; x < n; ++x) acc[x] = k[0] * static_cast<float>(c[x]);
  for (int t = 1; t <= r; ++t) {
    const std::uint16_t* __restrict a = up[t];
    const std::uint16_t* __restrict b = dn[t];
    const float kt = k[t];
    for (int x = 0; x < n; ++x)
      acc[x] += kt * static_cast<float>(static_cast<int>(a[x]) + static_cast<int>(b[x]));
  }
}

/// Largest radius with an unrolled kernel (SIGNLOC_FIXED_RADII).
constexpr int kMaxFixedRadius = 12;

// Radii with a four-row kernel: the ones the default parameters use (initial blur 5, then 4, 5,
// 6, 8, 10). Each four-row instantiation is ~6 KB of code per target clone, and code is resident
// memory (`signloc features` has an 8 MiB peak-RSS target): all twelve radii in three clones
// added ~200 KB to the peak. Other radii take blurColumns row by row, with the same results.
#define SIGNLOC_QUAD_RADII(X) X(4) X(5) X(6) X(8) X(10)

/// Vertical pass of four rows (see columnsFixedQuad) into acc[0..3]; only for SIGNLOC_QUAD_RADII
/// (returns false for the others: the caller takes blurColumns row by row).
SIGNLOC_IMAGE_KERNEL bool blurColumnsQuad(float* const* acc, const std::uint16_t* const* rows,
                                          const float* k, int r, int n) noexcept {
  switch (r) {
#define SIGNLOC_CASE(R)                                              \
  case R:                                                            \
    columnsFixedQuad<R>(acc[0], acc[1], acc[2], acc[3], rows, k, n); \
    return true;
    SIGNLOC_QUAD_RADII(SIGNLOC_CASE)
#undef SIGNLOC_CASE
    default:
      return false;
  }
}

/// Horizontal pass for any radius: one pass per tap through the float scratch row (the same
/// operations and order per element as rowFixed).
inline __attribute__((always_inline)) void blurRowAnyRadius(std::uint16_t* __restrict out,
                                                            const float* __restrict acc,
                                                            float* __restrict scratch,
                                                            const float* k, int r, int n) noexcept {
  float* __restrict s = scratch;
  for (int x = 0; x < n; ++x) s[x] = k[0] * acc[x];
  for (int t = 1; t <= r; ++t) {
    const float kt = k[t];
    for (int x = 0; x < n; ++x) s[x] += kt * (acc[x - t] + acc[x + t]);
  }
  for (int x = 0; x < n; ++x) out[x] = static_cast<std::uint16_t>(static_cast<int>(s[x] + 0.5f));
}

// The unrolled radii of blurRow: KERNEL<R>(out, acc, k, n) and return, others fall through.
#define SIGNLOC_ROW_CASE(KERNEL, R) \
  case R:                           \
    KERNEL<R>(out, acc, k, n);      \
    return;
#define SIGNLOC_ROW_CASE_FIXED(R) SIGNLOC_ROW_CASE(rowFixed, R)
#define SIGNLOC_ROW_CASE_SHUFFLED(R) SIGNLOC_ROW_CASE(rowShuffled, R)
#define SIGNLOC_ROW_SWITCH(KERNEL)                 \
  switch (r) {                                     \
    SIGNLOC_FIXED_RADII(SIGNLOC_ROW_CASE_##KERNEL) \
    default:                                       \
      break;                                       \
  }

/// blurRow of the SSE2 / AVX2 builds and the other targets: unrolled taps for the fixed radii.
inline __attribute__((always_inline)) void blurRowPortable(std::uint16_t* __restrict out,
                                                           const float* __restrict acc,
                                                           float* __restrict scratch,
                                                           const float* k, int r, int n) noexcept {
  SIGNLOC_ROW_SWITCH(FIXED)
  blurRowAnyRadius(out, acc, scratch, k, r, n);
}

/// Horizontal pass over a padded float row (acc[-r] .. acc[n - 1 + r] valid, and readable,
/// though not necessarily initialised, up to acc[n + 22]: see rowShuffled), rounded to 8.8
/// fixed point (round half up; values never exceed 65280).
#define SIGNLOC_ROW_ARGS                                                                 \
  std::uint16_t *__restrict out, const float *__restrict acc, float *__restrict scratch, \
      const float *k, int r, int n
#if SIGNLOC_HAVE_TARGET_CLONES
// AVX-512 horizontal pass with one pair of unaligned loads per 16 outputs: the 2r + 1 shifted
// windows acc[x - r] .. acc[x + r] are cut out of the loaded registers with two-source lane
// shuffles (valignd / vpermt2ps) instead of 2r + 1 unaligned loads, most of which straddle two
// cache lines at 64 bytes each. Each lane's operations and order are those of rowFixed.
typedef float RowF16 __attribute__((vector_size(64)));
typedef float RowF16u __attribute__((vector_size(64), aligned(4), may_alias));
typedef std::int32_t RowI16 __attribute__((vector_size(64)));
typedef std::uint16_t RowU16 __attribute__((vector_size(32)));
typedef std::uint16_t RowU16u __attribute__((vector_size(32), aligned(2), may_alias));

/// Lanes D .. D + 15 of the concatenation a | b | c (D in [0, 32]).
template <int D>
__attribute__((target("arch=x86-64-v4"))) inline __attribute__((always_inline)) RowF16 rowWindow(
    RowF16 a, RowF16 b, RowF16 c) noexcept {
  if constexpr (D == 0) {
    return a;
  } else if constexpr (D >= 16) {
    return rowWindow<D - 16>(b, c, c);
  } else {
    typedef std::int32_t M16 __attribute__((vector_size(64)));
    constexpr M16 m = {D,     D + 1, D + 2,  D + 3,  D + 4,  D + 5,  D + 6,  D + 7,
                       D + 8, D + 9, D + 10, D + 11, D + 12, D + 13, D + 14, D + 15};
    return __builtin_shuffle(a, b, m);
  }
}

/// s += k_t * (acc[x - t] + acc[x + t]) for t = T .. R, in increasing t.
template <int R, int T>
__attribute__((target("arch=x86-64-v4"))) inline __attribute__((always_inline)) void rowTaps(
    RowF16& s, RowF16 a, RowF16 b, RowF16 c, const float* k) noexcept {
  if constexpr (T <= R) {
    s += (RowF16{} + k[T]) * (rowWindow<R - T>(a, b, c) + rowWindow<R + T>(a, b, c));
    rowTaps<R, T + 1>(s, a, b, c, k);
  }
}

/// Outputs x0 .. x0 + 15: reads acc[x0 - R .. x0 - R + 31] (+ 16 more for R > 8).
template <int R>
__attribute__((target("arch=x86-64-v4"))) inline __attribute__((always_inline)) void
rowShuffledBlock(std::uint16_t* out, const float* acc, const float* k, int x0) noexcept {
  const RowF16 a = *reinterpret_cast<const RowF16u*>(acc + x0 - R);
  const RowF16 b = *reinterpret_cast<const RowF16u*>(acc + x0 - R + 16);
  const RowF16 c = R > 8 ? *reinterpret_cast<const RowF16u*>(acc + x0 - R + 32) : b;
  RowF16 s = (RowF16{} + k[0]) * rowWindow<R>(a, b, c);
  rowTaps<R, 1>(s, a, b, c, k);
  const RowI16 i = __builtin_convertvector(s + 0.5f, RowI16);  // truncation, as static_cast
  *reinterpret_cast<RowU16u*>(out + x0) = __builtin_convertvector(i, RowU16);
}

/// n >= 16. The last block is redone at n - 16 (pure function of acc: the overlap writes the
/// same values); it reads up to acc[n - 16 - R + 47] <= acc[n + 22] (R >= 9), lanes beyond
/// acc[n - 1 + R] are loaded but never used.
template <int R>
__attribute__((target("arch=x86-64-v4"))) inline __attribute__((always_inline)) void rowShuffled(
    std::uint16_t* out, const float* acc, const float* k, int n) noexcept {
  int x0 = 0;
  for (; x0 + 16 <= n; x0 += 16) rowShuffledBlock<R>(out, acc, k, x0);
  if (x0 < n) rowShuffledBlock<R>(out, acc, k, n - 16);
}

__attribute__((target("arch=x86-64-v4"))) void blurRow(SIGNLOC_ROW_ARGS) noexcept {
  if (n >= 16) {
    SIGNLOC_ROW_SWITCH(SHUFFLED)
  }
  blurRowAnyRadius(out, acc, scratch, k, r, n);
}
__attribute__((target("avx2"))) void blurRow(SIGNLOC_ROW_ARGS) noexcept {
  blurRowPortable(out, acc, scratch, k, r, n);
}
__attribute__((target("default"))) void blurRow(SIGNLOC_ROW_ARGS) noexcept {
  blurRowPortable(out, acc, scratch, k, r, n);
}
#else
void blurRow(SIGNLOC_ROW_ARGS) noexcept {
  blurRowPortable(out, acc, scratch, k, r, n);
}
#endif
#undef SIGNLOC_ROW_ARGS
#undef SIGNLOC_ROW_SWITCH
#undef SIGNLOC_ROW_CASE_SHUFFLED
#undef SIGNLOC_ROW_CASE_FIXED
#undef SIGNLOC_ROW_CASE

/// Incremental blur from level i-1 to level i (Lowe; OpenCV's sig[]).
float incrementalSigma(const SiftParams& p, int i) noexcept {
  const double k = std::pow(2.0, 1.0 / p.intervals);
  const double prev = static_cast<double>(p.sigma0) * std::pow(k, i - 1);
  const double total = prev * k;
  return static_cast<float>(std::sqrt(total * total - prev * prev));
}
#undef SIGNLOC_FIXED_RADII

/// Gradients of `count` consecutive entries of a flattened patch with rows of `pw` entries
/// (p[-1], p[count] and one row above and below readable): magnitude, the two nearest of the 36
/// orientation bins and the fraction of the vote that goes to the second. Branch-free; one long
/// loop over the whole window, so it vectorises well.
SIGNLOC_IMAGE_KERNEL void orientationGradients(const std::uint16_t* __restrict p, std::ptrdiff_t pw,
                                               int count, float* __restrict mag,
                                               float* __restrict frac,
                                               std::int32_t* __restrict bin0,
                                               std::int32_t* __restrict bin1) noexcept {
  constexpr int n = SiftDetector::kOrientationBins;
  const float bins_per_rad = static_cast<float>(n) / kTwoPi;
  for (int m = 0; m < count; ++m) {
    const float gx = static_cast<float>(p[m + 1]) - static_cast<float>(p[m - 1]);
    const float gy = static_cast<float>(p[m + pw]) - static_cast<float>(p[m - pw]);
    mag[m] = std::sqrt(gx * gx + gy * gy);
    const float b = fastAtan2(gy, gx) * bins_per_rad;
    const float fb = b < 0.0f ? b + static_cast<float>(n) : b;
    std::int32_t b0 = static_cast<std::int32_t>(fb);
    frac[m] = fb - static_cast<float>(b0);
    b0 = b0 >= n ? b0 - n : b0;
    bin0[m] = b0;
    bin1[m] = b0 + 1 < n ? b0 + 1 : 0;
  }
}

/// Orientation votes of one window row of `count` pixels: Gaussian weight ei * wt[m]; linear
/// vote of magnitude x weight into the two nearest of 36 bins (less quantisation noise than
/// nearest-bin), pixel m into sub-histogram m % 4 (sub = 4 x 36 floats).
void orientationRowVotes(const float* __restrict mag, const float* __restrict frac,
                         const std::int32_t* __restrict bin0, const std::int32_t* __restrict bin1,
                         int count, float ei, const float* __restrict wt,
                         float* __restrict sub) noexcept {
  constexpr int n = SiftDetector::kOrientationBins;
  const auto vote = [&](int m, float* hh) {
    const float wm = ei * wt[m] * mag[m];
    const float w1 = wm * frac[m];
    hh[bin0[m]] += wm - w1;
    hh[bin1[m]] += w1;
  };
  int m = 0;
  for (; m + 4 <= count; m += 4) {
    vote(m, sub);
    vote(m + 1, sub + n);
    vote(m + 2, sub + 2 * n);
    vote(m + 3, sub + 3 * n);
  }
  for (int k = 0; m < count; ++m, ++k) vote(m, sub + k * n);
}

/// True when no DoG neighbour of the centre o in the layers below and above (3 x 3 each) is
/// beyond vi (greater for a maximum, vi > 0; smaller for a minimum, vi < 0): the 18 exact integer
/// differences of the 8.8 levels g[0..3], compared branch-free (one branch per candidate instead
/// of a data-dependent early exit). Reads the levels at x - 1 - shift .. x + 2 - shift of rows
/// y - 1 .. y + 1 (shift 0 or 1).
inline __attribute__((always_inline)) bool neighboursBelowAndAboveAgree(
    const std::uint16_t* const* g, std::ptrdiff_t o, std::ptrdiff_t w, int vi, int shift) noexcept {
  typedef std::uint16_t U4 __attribute__((vector_size(8)));
  typedef std::int32_t I4 __attribute__((vector_size(16)));
  // Maxima and minima as one test: sgn * d <= sgn * vi for every neighbour d (sgn = +-1; the
  // negation as (d ^ neg) - neg, neg = 0 or -1, cheaper than a multiply on SSE2).
  const std::int32_t neg = vi > 0 ? 0 : -1;
  I4 worst = {INT32_MIN, INT32_MIN, INT32_MIN, INT32_MIN};
  for (int l = 0; l < 3; l += 2)
    for (int dy = -1; dy <= 1; ++dy) {
      const std::ptrdiff_t at = o + dy * w - 1 - shift;
      U4 hi, lo;
      std::memcpy(&hi, g[l + 1] + at, sizeof hi);
      std::memcpy(&lo, g[l] + at, sizeof lo);
      const I4 d =
          ((__builtin_convertvector(hi, I4) - __builtin_convertvector(lo, I4)) ^ neg) - neg;
      worst = worst > d ? worst : d;
    }
  // Lanes shift .. shift + 2 are x - 1 .. x + 1; the fourth is not a neighbour.
  const std::int32_t edge = shift == 0 ? worst[0] : worst[3];
  std::int32_t m = worst[1] > worst[2] ? worst[1] : worst[2];
  m = m > edge ? m : edge;
  return m <= ((vi ^ neg) - neg);
}

/// Keeps, of the nc candidates xs[0 .. nc) of row offset `row` (x ascending), those that are
/// also extreme against the 18 neighbours in the layers below and above (in integers: DoG
/// values are differences of 8.8 fixed-point levels, exact in float too, so the same decisions
/// as in float); they overwrite the list in place, in the same order, branch-free (about one
/// candidate in nine is an extremum: a branch per candidate mispredicts). Returns their count.
/// Out of SiftDetector so that x86-64 gets an AVX2 build (SSE2 has no 32-bit max nor
/// zero-extension of 16-bit lanes, which the test is made of).
SIGNLOC_ROW_KERNEL int keepExtrema(std::uint16_t* xs, int nc, const std::uint16_t* const* g,
                                   std::ptrdiff_t row, std::ptrdiff_t w, int width) noexcept {
  int ne = 0;
  for (int k = 0; k < nc; ++k) {
    const int x = xs[k];
    const std::ptrdiff_t o = row + x;
    const int vi = static_cast<int>(g[2][o]) - static_cast<int>(g[1][o]);
    // Four pixels per row read from x - 1, or from x - 2 at the right edge (x + 2 is the
    // row's end there; x - 2 >= 1 since width >= 2 border + 3).
    const bool is_ext = neighboursBelowAndAboveAgree(g, o, w, vi, x + 2 < width ? 0 : 1);
    xs[ne] = static_cast<std::uint16_t>(x);
    ne += is_ext ? 1 : 0;
  }
  return ne;
}

}  // namespace

SiftDetector::SiftDetector(const SiftParams& params, PerfRegistry* perf) noexcept
    : params_(params) {
  initDescriptorTables();
  if (perf != nullptr) {
    clock_ = perf->clock();
    perf_total_ = perf->add("sift.total", PerfKind::kElapsed);
    perf_pyramid_ = perf->add("sift.pyramid", PerfKind::kElapsed);
    perf_extrema_ = perf->add("sift.extrema", PerfKind::kElapsed);
    perf_orientation_ = perf->add("sift.orientation", PerfKind::kElapsed);
    perf_descriptor_ = perf->add("sift.descriptor", PerfKind::kElapsed);
  }
}

std::int64_t SiftDetector::now() const noexcept {
  return clock_ != nullptr ? clock_() : 0;
}

Status SiftDetector::checkParams(const SiftParams& p) noexcept {
  const auto bad = [](const char* msg) { return Status(StatusCode::kInvalidArgument, msg); };
  if (p.intervals < 1 || p.intervals > 6) return bad("sift: intervals must be in [1, 6]");
  if (!(p.sigma0 > 0.0f && p.sigma0 <= 8.0f)) return bad("sift: sigma0 must be in (0, 8]");
  if (!(p.assumed_blur >= 0.0f && p.assumed_blur < p.sigma0))
    return bad("sift: assumed_blur must be in [0, sigma0)");
  if (p.max_octaves < 0 || p.max_octaves > 12) return bad("sift: max_octaves must be in [0, 12]");
  if (!(p.contrast_threshold >= 0.0f && p.contrast_threshold <= 1.0f))
    return bad("sift: contrast_threshold must be in [0, 1]");
  if (!(p.edge_threshold >= 1.0f && p.edge_threshold <= 1000.0f))
    return bad("sift: edge_threshold must be in [1, 1000]");
  if (p.max_refine_iterations < 1 || p.max_refine_iterations > 20)
    return bad("sift: max_refine_iterations must be in [1, 20]");
  if (p.border_px < 1 || p.border_px > 32) return bad("sift: border_px must be in [1, 32]");
  if (p.first_octave_extra_layers < 0 || p.first_octave_extra_layers > 2)
    return bad("sift: first_octave_extra_layers must be in [0, 2]");
  if (p.polarity < -1 || p.polarity > 1) return bad("sift: polarity must be -1, 0 or 1");
  if (!(p.orientation_sigma_factor > 0.0f && p.orientation_sigma_factor <= 4.0f))
    return bad("sift: orientation_sigma_factor must be in (0, 4]");
  if (p.descriptor_samples_per_cell != 2 && p.descriptor_samples_per_cell != 3)
    return bad("sift: descriptor_samples_per_cell must be 2 or 3");
  if (!(p.orientation_radius_sigmas >= 1.0f && p.orientation_radius_sigmas <= 4.0f))
    return bad("sift: orientation_radius_sigmas must be in [1, 4]");
  if (!(p.orientation_half_resolution_sigma > 0.0f &&
        p.orientation_half_resolution_sigma <= 100.0f))
    return bad("sift: orientation_half_resolution_sigma must be in (0, 100]");
  if (!(p.orientation_peak_ratio > 0.0f && p.orientation_peak_ratio <= 1.0f))
    return bad("sift: orientation_peak_ratio must be in (0, 1]");
  if (!(p.descriptor_magnification > 0.0f && p.descriptor_magnification <= 8.0f))
    return bad("sift: descriptor_magnification must be in (0, 8]");
  if (!(p.descriptor_clamp > 0.0f && p.descriptor_clamp <= 1.0f))
    return bad("sift: descriptor_clamp must be in (0, 1]");
  if (!(p.kernel_radius_sigmas >= 2.0f && p.kernel_radius_sigmas <= 6.0f))
    return bad("sift: kernel_radius_sigmas must be in [2, 6]");
  return Status::ok();
}

// Separable blur, both passes fused per output row: the vertical pass accumulates 2r+1 source
// rows into a padded row buffer (L1-resident; four output rows per pass for the unrolled radii),
// the horizontal pass reads that buffer. No full-size temporary image. Borders: reflect-101.
void SiftDetector::blur(const Pixel* src, Pixel* dst, int width, int height, float sigma) noexcept {
  float k[kMaxKernelRadius + 1];
  const int r = makeKernel(sigma, params_.kernel_radius_sigmas, k);
  float* acc = row_a_.data() + kMaxKernelRadius;
  const std::ptrdiff_t w = width;
  const std::uint16_t* up[kMaxKernelRadius + 1];
  const std::uint16_t* dn[kMaxKernelRadius + 1];
  const auto pad = [&](float* a) {
    for (int t = 1; t <= r; ++t) {
      a[-t] = a[reflect101(-t, width)];
      a[width - 1 + t] = a[reflect101(width - 1 + t, width)];
    }
  };
  const auto padAndRow = [&](float* a, int y) {
    pad(a);
    blurRow(dst + y * w, a, row_b_.data(), k, r, width);
  };
  const auto tapRows = [&](int y) {
    up[0] = dn[0] = src + y * w;
    for (int t = 1; t <= r; ++t) {
      up[t] = src + reflect101(y - t, height) * w;
      dn[t] = src + reflect101(y + t, height) * w;
    }
  };
#if SIGNLOC_SIFT_NEON
  // Row by row: the vertical NEON pass loads each tap pair once per output row as it is.
  if (width >= 8 && sift_neon::blurNeonExact(k, r)) {
    for (int y = 0; y < height; ++y) {
      tapRows(y);
      sift_neon::blurColumnsNeon(acc, up, dn, k, r, width);
      pad(acc);
      sift_neon::blurRowNeon(dst + y * w, acc, k, r, width);
    }
    return;
  }
#endif
  // Rows in fours where the radius is unrolled: two padded rows (radius <= kMaxFixedRadius) in
  // each of row_a_ and row_b_ (row_b_ is the generic radii's scratch, unused here).
  constexpr std::ptrdiff_t kQuadStride = limits::kMaxImageWidth + 2 * kMaxFixedRadius;
  static_assert(2 * kQuadStride <= static_cast<std::ptrdiff_t>(kRowScratch), "two rows per buffer");
  // blurRow may read (not use) up to 22 floats past a row's last entry (rowShuffled).
  static_assert(kMaxFixedRadius + kQuadStride + limits::kMaxImageWidth + 23 <=
                    static_cast<std::ptrdiff_t>(kRowScratch),
                "blurRow's over-read stays inside the row buffers");
  static_assert(
      kMaxKernelRadius + limits::kMaxImageWidth + 23 <= static_cast<std::ptrdiff_t>(kRowScratch),
      "blurRow's over-read stays inside row_a_");
  float* const quad[4] = {
      row_a_.data() + kMaxFixedRadius, row_a_.data() + kMaxFixedRadius + kQuadStride,
      row_b_.data() + kMaxFixedRadius, row_b_.data() + kMaxFixedRadius + kQuadStride};
  const std::uint16_t* rows[2 * kMaxFixedRadius + 4];
  int y = 0;
  if (r <= kMaxFixedRadius) {
    for (; y + 4 <= height; y += 4) {
      for (int i = 0; i < 2 * r + 4; ++i) rows[i] = src + reflect101(y - r + i, height) * w;
      if (!blurColumnsQuad(quad, rows, k, r, width)) break;
      for (int j = 0; j < 4; ++j) padAndRow(quad[j], y + j);
    }
  }
  for (; y < height; ++y) {
    tapRows(y);
    blurColumns(acc, up, dn, k, r, width);
    padAndRow(acc, y);
  }
}

Status SiftDetector::setBudget(const SiftBudget& budget) noexcept {
  if (budget.max_described < 0)
    return Status(StatusCode::kInvalidArgument, "sift: budget max_described is negative");
  if (budget.max_filtered < 0)
    return Status(StatusCode::kInvalidArgument, "sift: budget max_filtered is negative");
  budget_ = budget;
  return Status::ok();
}

bool SiftDetector::wouldKeep(float response, const IVector<Keypoint>& out) const noexcept {
  if (out.size() < budget(out)) return true;
  if (!heap_built_) return true;  // addKeypoint builds the heap first
  return response > out[heap_[0]].response;
}

std::size_t SiftDetector::budget(const IVector<Keypoint>& out) noexcept {
  return out.capacity() < limits::kMaxKeypoints ? out.capacity() : limits::kMaxKeypoints;
}

void SiftDetector::siftDown(std::size_t i, const IVector<Keypoint>& out) noexcept {
  const std::size_t n = out.size();
  for (;;) {
    const std::size_t l = 2 * i + 1;
    if (l >= n) return;
    std::size_t m = l;
    const std::size_t r = l + 1;
    if (r < n && out[heap_[r]].response < out[heap_[l]].response) m = r;
    if (!(out[heap_[m]].response < out[heap_[i]].response)) return;
    const std::uint32_t tmp = heap_[m];
    heap_[m] = heap_[i];
    heap_[i] = tmp;
    i = m;
  }
}

void SiftDetector::addKeypoint(const Keypoint& kp, IVector<Keypoint>& out) noexcept {
  const std::size_t cap = budget(out);
  if (out.size() < cap) {
    out.push_back(kp);
    return;
  }
  ++stats_.overflow;
  if (cap == 0) return;
  if (!heap_built_) {
    for (std::size_t i = 0; i < out.size(); ++i) heap_[i] = static_cast<std::uint32_t>(i);
    for (std::size_t i = out.size() / 2; i-- > 0;) siftDown(i, out);
    heap_built_ = true;
  }
  if (!(kp.response > out[heap_[0]].response)) return;  // the new one is the weakest
  out[heap_[0]] = kp;
  siftDown(0, out);
}

int SiftDetector::orientations(const Pixel* g, int width, int height, int px, int py,
                               float sigma_oct, float* angles_rad) noexcept {
  constexpr int n = kOrientationBins;
  // Patch sample (i, j) is level pixel (py + f i, px + f j): f = 1 is the level itself, f = 2
  // a [1 2 1] x [1 2 1] / 16 low-pass taken at every second pixel (large windows). Everything
  // below is in patch samples.
  const int f = sigma_oct >= params_.orientation_half_resolution_sigma ? 2 : 1;
  const float sigma_w = params_.orientation_sigma_factor * sigma_oct / static_cast<float>(f);
  // Every sample of the window: sampling every second pixel without the low-pass is 30 % faster
  // but makes orientations measurably less stable under rotation.
  int radius = roundToInt(params_.orientation_radius_sigmas * sigma_w);
  if (radius > kMaxKernelRadius) radius = kMaxKernelRadius;
  if (radius < 1) radius = 1;
  float e[kTableSize];
  const float inv2s2 = -1.0f / (2.0f * sigma_w * sigma_w);
  for (int t = 0; t <= radius; ++t)  // symmetric: one exp per |t|
    e[radius + t] = e[radius - t] = std::exp(static_cast<float>(t * t) * inv2s2);

  // The window, clipped to the samples whose two neighbours (and, for f = 2, their low-pass
  // taps) are inside the level: level pixels f i - f - (f - 1) .. f i + f + (f - 1).
  const std::ptrdiff_t w = width;
  const int margin = 2 * f - 1;
  int j0 = -radius;
  while (px + f * j0 < margin) ++j0;
  int j1 = radius;
  while (px + f * j1 > width - 1 - margin) --j1;
  int i0 = -radius;
  while (py + f * i0 < margin) ++i0;
  int i1 = radius;
  while (py + f * i1 > height - 1 - margin) --i1;
  if (j1 < j0 || i1 < i0) return 0;
  // Copy it with a one-sample border into a contiguous patch, then gradients of the whole
  // square in one vectorised pass (patch entry (r, c) -> mag / bin entry (r - 1) * pw + c).
  const int pw = j1 - j0 + 3;
  const int ph = i1 - i0 + 3;
  Pixel* patch = ori_patch_.data();
  if (f == 1) {
    // Rows of at least 8 pixels: 16-byte moves, the last one ending at the row's end (it may
    // overlap the one before and rewrites the same values), so there is no remainder loop,
    // whose variable count and exit would cost a branch per row; every move stays inside
    // the row. (A memcpy of the run-time row size is slow to start up.)
    constexpr int kMove = 16 / static_cast<int>(sizeof(Pixel));
    for (int r = 0; r < ph; ++r) {
      const Pixel* src = g + (py + i0 - 1 + r) * w + px + j0 - 1;
      Pixel* dst = patch + r * pw;
      if (pw >= kMove) {
        for (int c = 0; c < pw - kMove; c += kMove) std::memcpy(dst + c, src + c, 16);
        std::memcpy(dst + pw - kMove, src + pw - kMove, 16);
      } else {
        for (int c = 0; c < pw; ++c) dst[c] = src[c];
      }
    }
  } else {
    // Vertical [1 2 1] over the level columns the row needs (contiguous), then the horizontal
    // [1 2 1] at every second column; rounded, exact in integers (8.8 x 16 < 2^32).
    std::uint32_t col[4 * (kMaxKernelRadius + 2) + 4];
    const int n_col = 2 * (pw - 1) + 3;  // level columns x0 - 1 .. x0 + 2 (pw - 1) + 1
    for (int r = 0; r < ph; ++r) {
      const Pixel* mid = g + (py + 2 * (i0 - 1 + r)) * w + px + 2 * (j0 - 1) - 1;
      const Pixel* up = mid - w;
      const Pixel* dn = mid + w;
      for (int k = 0; k < n_col; ++k)
        col[k] = static_cast<std::uint32_t>(up[k]) + 2u * mid[k] + dn[k];
      Pixel* dst = patch + r * pw;
      for (int c = 0; c < pw; ++c)
        dst[c] = static_cast<Pixel>((col[2 * c] + 2u * col[2 * c + 1] + col[2 * c + 2] + 8u) >> 4);
    }
  }
  // Gradients of a multiple of 16 entries where the scratch has room, so that no vector width
  // leaves a scalar remainder: the extra entries (past the last window row, from a zeroed tail
  // of the patch) are never voted.
  int n_grad = (ph - 2) * pw;
  const int padded = (n_grad + 15) & ~15;
  if (static_cast<std::size_t>(ph * pw + 16) <= kOriPatch) {
    // Always 16 zero entries (two fixed 16-byte stores): a loop of 1..15 iterations, its
    // count changing from keypoint to keypoint, mispredicted its exit.
    const std::uint64_t zero[4] = {0, 0, 0, 0};
    std::memcpy(patch + ph * pw, zero, sizeof zero);
    n_grad = padded;
  }
  orientationGradients(patch + pw, pw, n_grad, ori_mag_.data(), ori_frac_.data(), ori_bin0_.data(),
                       ori_bin1_.data());
  // Four interleaved partial histograms (pixel m votes into sub[m % 4]): neighbouring pixels
  // usually fall into the same bin, and one histogram would chain every vote through a
  // store-to-load dependency. Summed in a fixed order afterwards.
  float sub[4][kOrientationBins] = {};
  const int r2 = radius * radius;
  // Half-widths of the circle's rows, floor(sqrt(r^2 - i^2)), by |i| (the rows are symmetric).
  int halves[kMaxKernelRadius + 1];
  for (int a = 0; a <= radius; ++a) {
    int hw = static_cast<int>(std::sqrt(static_cast<float>(r2 - a * a)));
    while ((hw + 1) * (hw + 1) <= r2 - a * a) ++hw;
    while (hw * hw > r2 - a * a) --hw;
    halves[a] = hw;
  }
  for (int i = i0; i <= i1; ++i) {
    // Circular window (VLFeat): the square's corners weigh < e^-4.5 of the centre.
    const int half = halves[i < 0 ? -i : i];
    const int ja = j0 > -half ? j0 : -half;
    const int jb = j1 < half ? j1 : half;
    if (jb < ja) continue;
    const int at = (i - i0) * pw + (ja - j0 + 1);
    orientationRowVotes(ori_mag_.data() + at, ori_frac_.data() + at, ori_bin0_.data() + at,
                        ori_bin1_.data() + at, jb - ja + 1, e[i + radius], e + (ja + radius),
                        &sub[0][0]);
  }
  alignas(16) float hist[n + 4];
  float* h = hist + 2;
  for (int b = 0; b < n; ++b) h[b] = (sub[0][b] + sub[1][b]) + (sub[2][b] + sub[3][b]);
  // Circular [1 4 6 4 1] / 16 smoothing (as OpenCV), four bins per vector: the same operations
  // per bin as one at a time (36 = 9 x 4, no remainder). The maximum (exact whatever the order:
  // the values are finite) over four lanes, so no serial compare chain.
  h[-1] = h[n - 1];
  h[-2] = h[n - 2];
  h[n] = h[0];
  h[n + 1] = h[1];
  typedef float V4 __attribute__((vector_size(16)));
  static_assert(n % 4 == 0, "smoothing in whole vectors");
  const auto ld = [](const float* q) {
    V4 v;
    std::memcpy(&v, q, sizeof v);
    return v;
  };
  // smooth[-1] and smooth[n] repeat the circular neighbours for the peak test.
  alignas(16) float smooth_ext[n + 8];
  float* smooth = smooth_ext + 4;
  V4 mx = {0.0f, 0.0f, 0.0f, 0.0f};
  for (int b = 0; b < n; b += 4) {
    const V4 v = (ld(h + b - 2) + ld(h + b + 2)) * (1.0f / 16.0f) +
                 (ld(h + b - 1) + ld(h + b + 1)) * (4.0f / 16.0f) + ld(h + b) * (6.0f / 16.0f);
    std::memcpy(smooth + b, &v, sizeof v);
    mx = v > mx ? v : mx;
  }
  float max_v = mx[0] > mx[1] ? mx[0] : mx[1];
  const float max_23 = mx[2] > mx[3] ? mx[2] : mx[3];
  max_v = max_v > max_23 ? max_v : max_23;
  if (!(max_v > 0.0f)) return 0;
  const float thr = max_v * params_.orientation_peak_ratio;
  smooth[-1] = smooth[n - 1];
  smooth[n] = smooth[0];
  // Peaks (above both circular neighbours and >= thr) as a bit mask, branch-free: the
  // short-circuit tests per bin mispredicted; then only the (one or two) peaks in ascending
  // order, as before.
  std::uint64_t peaks = 0;
  for (int b = 0; b < n; ++b) {
    const float c = smooth[b];
    const bool peak = (c > smooth[b - 1]) & (c > smooth[b + 1]) & (c >= thr);
    peaks |= static_cast<std::uint64_t>(peak) << b;
  }
  int count = 0;
  while (peaks != 0) {
    const int b = __builtin_ctzll(peaks);
    peaks &= peaks - 1;
    const float l = smooth[b - 1];
    const float r = smooth[b + 1];
    const float c = smooth[b];
    float bin = static_cast<float>(b) + 0.5f * (l - r) / (l - 2.0f * c + r);
    if (bin < 0.0f) bin += static_cast<float>(n);
    if (bin >= static_cast<float>(n)) bin -= static_cast<float>(n);
    float a = bin * (kTwoPi / static_cast<float>(n));
    if (a >= kPi) a -= kTwoPi;
    angles_rad[count++] = a;
  }
  return count;
}

// The descriptor samples the Gaussian level on a grid in the keypoint's frame: kSamplesPerCell
// samples per cell and axis over the (d + 1) x (d + 1) cells that reach the d x d histogram
// cells under trilinear interpolation (Lowe's window), bilinearly interpolated from the level.
// The level is blurred by sigma_oct and the spacing is sigma_oct (3 sigma cells / 3), so this
// loses nothing visible against sampling every pixel, while the cost no longer grows with the
// keypoint's scale (225 samples instead of 1 000 - 4 500). Gradients are taken in the rotated
// frame, so orientations come out relative to the keypoint's already.
//
// Accumulation without per-sample branches or scatter: each sample's weighted magnitude is
// spread over the 8 orientation bins by a circular tent (max(0, 1 - circular distance)), an
// 8-lane vector; trilinear interpolation in space is separable and, with 3 samples per cell,
// the same 6-tap tent {1/6, 1/2, 5/6, 5/6, 1/2, 1/6} for every cell (cell c gets grid samples
// 3c .. 3c + 5), applied along columns, then rows. Every loop has a fixed trip count and the
// same operations per element, so the compiler vectorises it and every target computes the
// same values.
void SiftDetector::initDescriptorTables() noexcept {
  constexpr int d = kDescCells;
  // An invalid value (detect() refuses it) must not overrun the tables.
  const int spc = params_.descriptor_samples_per_cell == 2 ? 2 : kMaxSamplesPerCell;
  const int grid = (d + 1) * spc;
  const int pg = grid + 2;
  const float c0 = 0.5f * static_cast<float>(grid - 1);
  for (int k = 0; k < pg; ++k)
    for (int l = 0; l < pg; ++l) {
      // Patch sample (k, l) is grid sample (k - 1, l - 1): offset in samples from the centre.
      desc_off_u_[static_cast<std::size_t>(k * pg + l)] = static_cast<float>(l - 1) - c0;
      desc_off_v_[static_cast<std::size_t>(k * pg + l)] = static_cast<float>(k - 1) - c0;
    }
  // Gaussian weight, sigma = d / 2 cells, at the centre of each grid sample (cells from the
  // descriptor centre); zero on the patch border (those entries only feed the differences).
  for (std::size_t i = 0; i < desc_weight_.size(); ++i) desc_weight_[i] = 0.0f;
  for (int k = 0; k < grid; ++k)
    for (int l = 0; l < grid; ++l) {
      const float r = (static_cast<float>(k) - c0) / static_cast<float>(spc);
      const float c = (static_cast<float>(l) - c0) / static_cast<float>(spc);
      desc_weight_[static_cast<std::size_t>((k + 1) * pg + l + 1)] =
          std::exp(-(r * r + c * c) / (2.0f * (0.5f * d) * (0.5f * d)));
    }
}

namespace {

// Layout of the descriptor patch for kSpc samples per cell and axis: the grid, a one-sample
// border for central differences, the gradient loop length of step 4 (the interior rounded up
// to whole 16-lane vectors) and the spare entries that loop reads past the patch.
template <int kSpc>
struct DescLayout {
  static constexpr int kGrid = (kDescCells + 1) * kSpc;
  static constexpr int kPatchSide = kGrid + 2;
  static constexpr int kPatchN = kPatchSide * kPatchSide;
  static constexpr int kGradN = (kPatchN - 2 * kPatchSide + 15) & ~15;
  static constexpr int kGradSpare =
      2 * kPatchSide + kGradN - kPatchN > 0 ? 2 * kPatchSide + kGradN - kPatchN : 1;
};
// Trilinear weight of grid sample t of a cell's 2 x kSpc samples (spanning from the cell
// before's centre to the cell after's): max(0, 1 - distance in cells); {1/6, 1/2, 5/6, 5/6,
// 1/2, 1/6} for 3 samples per cell, {1/4, 3/4, 3/4, 1/4} for 2.
template <int kSpc>
struct DescTent {
  float w[2 * kSpc];
  constexpr DescTent() : w{} {
    constexpr int spc = kSpc;
    for (int t = 0; t < 2 * spc; ++t) {  // (2 spc - |2t - 2 spc + 1|) / (2 spc), one rounding
      const int twice_d = 2 * t - 2 * spc + 1;
      w[t] = static_cast<float>(2 * spc - (twice_d < 0 ? -twice_d : twice_d)) /
             static_cast<float>(2 * spc);
    }
  }
  constexpr float operator[](int t) const { return w[t]; }
};

// Four, eight and sixteen float lanes (GCC/Clang vector extension): F4 an SSE2 / NEON register,
// F8 an AVX register (two halves on SSE2 / NEON), F16 an AVX-512 register; lowered to scalar
// code where the target has no vector unit (armhf's VFP). Lane-wise IEEE operations, so every
// target computes the same values. F8 / F16 are only used inside functions (never passed by
// value: that would change the ABI between clones).
typedef float F4 __attribute__((vector_size(16)));
typedef float F8 __attribute__((vector_size(32)));
typedef float F16 __attribute__((vector_size(64)));

inline F4 load4(const float* p) noexcept {
  F4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(float* p, F4 v) noexcept {
  std::memcpy(p, &v, sizeof v);
}
inline F4 splat4(float x) noexcept {
  return F4{x, x, x, x};
}

/// Unnormalised 4 x 4 x 8 descriptor histogram of the patch around (x, y) (steps 1-7 below).
/// `ou`, `ov`, `wt`: per patch sample offsets (samples) and Gaussian weights (0 on the border);
/// (ct, st) = (cos, sin) of the orientation times the sample spacing. V: the vector type of the
/// tents, 8 lanes per grid row (F8) or two grid rows per vector (F16, kRows = 2); the same
/// operations per lane either way.
template <typename V, int kRows, int kSpc>
inline __attribute__((always_inline)) void descriptorHistogramImpl(
    const std::uint16_t* __restrict g, int width, int height, float x, float y, float ct, float st,
    const float* __restrict ou, const float* __restrict ov, const float* __restrict wt,
    float* __restrict desc) noexcept {
  static_assert(sizeof(V) == kRows * 8 * sizeof(float), "8 lanes (one bin each) per grid row");
  using Layout = DescLayout<kSpc>;
  constexpr int kGrid = Layout::kGrid;
  constexpr int pg = Layout::kPatchSide;
  constexpr int np = Layout::kPatchN;
  constexpr int kGradN = Layout::kGradN;
  constexpr int kGradSpare = Layout::kGradSpare;
  const float xmax = static_cast<float>(width - 1) - 1e-3f;
  const float ymax = static_cast<float>(height - 1) - 1e-3f;
  const std::ptrdiff_t w = width;
  // 1. Sample positions (image = centre + R(theta) * offset), clamped inside the level.
  alignas(32) float fx[np];
  alignas(32) float fy[np];
  alignas(32) std::int32_t base[np];
  for (int i = 0; i < np; ++i) {
    const float sx = x + ou[i] * ct - ov[i] * st;
    const float sy = y + ou[i] * st + ov[i] * ct;
    // One select per statement: GCC if-converts (and so vectorises) these in every clone.
    float cx = sx < 0.0f ? 0.0f : sx;
    cx = cx > xmax ? xmax : cx;
    float cy = sy < 0.0f ? 0.0f : sy;
    cy = cy > ymax ? ymax : cy;
    const std::int32_t ix = static_cast<std::int32_t>(cx);
    const std::int32_t iy = static_cast<std::int32_t>(cy);
    fx[i] = cx - static_cast<float>(ix);
    fy[i] = cy - static_cast<float>(iy);
    base[i] = iy * static_cast<std::int32_t>(width) + ix;
  }
  // 2. Gather the 2 x 2 neighbourhoods (the only scalar loop): each pair of horizontal
  // neighbours as one 32-bit word (little-endian on every target: low half = left pixel),
  // 3. interpolate (vectorised).
  static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "pairs of pixels read as one word");
  alignas(32) std::uint32_t q0[np], q1[np];
  for (int i = 0; i < np; ++i) {
    const std::uint16_t* p0 = g + base[i];
    std::memcpy(&q0[i], p0, sizeof q0[i]);
    std::memcpy(&q1[i], p0 + w, sizeof q1[i]);
  }
  // Spare entries (0) after the patch: step 4 runs a multiple of 16 entries, past the interior.
  alignas(32) float patch[np + kGradSpare];
  for (int i = 0; i < np; ++i) {
    const float a00 = static_cast<float>(q0[i] & 0xffffu);
    const float a01 = static_cast<float>(q0[i] >> 16);
    const float a10 = static_cast<float>(q1[i] & 0xffffu);
    const float a11 = static_cast<float>(q1[i] >> 16);
    const float top = a00 + fx[i] * (a01 - a00);
    const float bot = a10 + fx[i] * (a11 - a10);
    patch[i] = top + fy[i] * (bot - top);
  }
  for (int i = np; i < np + kGradSpare; ++i) patch[i] = 0.0f;
  // 4. Gradients in the rotated frame over the flattened patch (border entries get weight 0),
  // magnitude x Gaussian weight, and orientation in bins [0, 8]. The interior is entries
  // pg .. np - pg - 1; the loop runs over kGradN, a multiple of 16, so that no vector width
  // leaves a scalar remainder (the extra entries, on the bottom border row, are re-zeroed below).
  const float bins_per_rad = static_cast<float>(kDescBins) / kTwoPi;
  static_assert(np - 2 * pg <= kGradN && pg + kGradN + pg <= np + kGradSpare,
                "gradient loop range");
  alignas(32) float mag[np + kGradSpare];
  alignas(32) float obin[np + kGradSpare];
  for (int i = pg; i < pg + kGradN; ++i) {
    const float gc = patch[i + 1] - patch[i - 1];
    const float gr = patch[i + pg] - patch[i - pg];
    mag[i] = std::sqrt(gc * gc + gr * gr) * wt[i];
    const float rel = fastAtan2(gr, gc);
    obin[i] = (rel < 0.0f ? rel + kTwoPi : rel) * bins_per_rad;
  }
  for (int i = 0; i < pg; ++i) mag[i] = obin[i] = mag[np - 1 - i] = obin[np - 1 - i] = 0.0f;
  // 5. Per-sample orientation vectors: magnitude x circular tent max(0, 1 - distance) over the
  // 8 bins, 6. spatial tent along columns: cell column j of grid row k gets samples
  // kSpc j .. kSpc j + kTaps - 1 with weights kTent. kRows grid rows (k, k + 1, ...) at a time,
  // 8 lanes each (with kRows = 2 one AVX-512 register). With kRows = 2 and an odd grid the last
  // pair's second row reads the patch's last row (magnitude 0) into a spare row of colh, never
  // used.
  static_assert(kDescBins == 8, "8 lanes per grid row");
  static_assert(kRows == 1 || kRows == 2, "one or two grid rows per vector");
  constexpr int kTaps = 2 * kSpc;
  constexpr DescTent<kSpc> kTent{};
  V bins;
  for (int i = 0; i < 8 * kRows; ++i) bins[i] = static_cast<float>(i % 8);
  const V zero = bins - bins;
  constexpr int kColStride = kDescCells * kDescBins;  // floats per grid row of colh
  alignas(64) float colh[(kGrid + kRows - 1) * kColStride];
  for (int k = 0; k < kGrid; k += kRows) {
    const int row = (k + 1) * pg + 1;
    const auto sampleVector = [&](int l, V& v) {  // by reference: no wide vector in the ABI
      const float o0 = obin[row + l];
      const float m0 = mag[row + l];
      V d, mg;
      if constexpr (kRows == 1) {
        d = o0 - bins;
      } else {
        const float o1 = obin[row + pg + l];
        const float m1 = mag[row + pg + l];
        const V ob = {o0, o0, o0, o0, o0, o0, o0, o0, o1, o1, o1, o1, o1, o1, o1, o1};
        mg = V{m0, m0, m0, m0, m0, m0, m0, m0, m1, m1, m1, m1, m1, m1, m1, m1};
        d = ob - bins;
      }
      d = d < 0.0f ? -d : d;
      const V wrapped = 8.0f - d;
      d = d < wrapped ? d : wrapped;
      V tent = 1.0f - d;
      tent = tent > 0.0f ? tent : zero;
      if constexpr (kRows == 1) {
        v = m0 * tent;
      } else {
        v = mg * tent;
      }
    };
    const auto store = [&](int j, const V& acc) {
      if constexpr (kRows == 1) {
        std::memcpy(colh + k * kColStride + j * kDescBins, &acc, sizeof acc);
      } else {
        float lanes[8 * kRows];
        std::memcpy(lanes, &acc, sizeof lanes);
        for (int r = 0; r < kRows; ++r)
          std::memcpy(colh + (k + r) * kColStride + j * kDescBins, lanes + 8 * r,
                      8 * sizeof(float));
      }
    };
    V v[kGrid];
    for (int l = 0; l < kGrid; ++l) sampleVector(l, v[l]);
    for (int j = 0; j < kDescCells; ++j) {
      V acc = zero;
      for (int t = 0; t < kTaps; ++t) acc += kTent[t] * v[kSpc * j + t];
      store(j, acc);
    }
  }
  // 7. Spatial tent along rows: cell row i gets grid rows kSpc i .. kSpc i + kTaps - 1; kRows
  // neighbouring cells (j, j + 1, ...: adjacent in colh and desc) per vector.
  for (int i = 0; i < kDescCells; ++i)
    for (int j = 0; j < kDescCells; j += kRows) {
      V acc = zero;
      for (int t = 0; t < kTaps; ++t) {
        V c;
        std::memcpy(&c, colh + (kSpc * i + t) * kColStride + j * kDescBins, sizeof c);
        acc += kTent[t] * c;
      }
      std::memcpy(desc + (i * kDescCells + j) * kDescBins, &acc, sizeof acc);
    }
}

// The AVX-512 build pairs two grid rows per 16-lane register; elsewhere 8 lanes per row (wider
// generic vectors than the target's registers are lowered lane by lane for the selects).
#define SIGNLOC_DESC_ARGS                                                                         \
  const std::uint16_t *__restrict g, int width, int height, float x, float y, float ct, float st, \
      const float *__restrict ou, const float *__restrict ov, const float *__restrict wt,         \
      float *__restrict desc, int samples_per_cell
#define SIGNLOC_DESC_CALL(V, ROWS)                                                            \
  samples_per_cell == 2                                                                       \
      ? descriptorHistogramImpl<V, ROWS, 2>(g, width, height, x, y, ct, st, ou, ov, wt, desc) \
      : descriptorHistogramImpl<V, ROWS, 3>(g, width, height, x, y, ct, st, ou, ov, wt, desc)
#if SIGNLOC_HAVE_TARGET_CLONES
__attribute__((target("arch=x86-64-v4"))) void descriptorHistogram(SIGNLOC_DESC_ARGS) noexcept {
  SIGNLOC_DESC_CALL(F16, 2);
}
__attribute__((target("avx2"))) void descriptorHistogram(SIGNLOC_DESC_ARGS) noexcept {
  SIGNLOC_DESC_CALL(F8, 1);
}
__attribute__((target("default"))) void descriptorHistogram(SIGNLOC_DESC_ARGS) noexcept {
  SIGNLOC_DESC_CALL(F8, 1);
}
#else
void descriptorHistogram(SIGNLOC_DESC_ARGS) noexcept {
  SIGNLOC_DESC_CALL(F8, 1);
}
#endif
#undef SIGNLOC_DESC_CALL
#undef SIGNLOC_DESC_ARGS

}  // namespace

void SiftDetector::describe(const Pixel* g, int width, int height, float x, float y,
                            float sigma_oct, Keypoint& kp) const noexcept {
  constexpr int d = kDescCells;
  constexpr int n = kDescBins;
  const float hist_width = params_.descriptor_magnification * sigma_oct;
  const int spc = params_.descriptor_samples_per_cell;
  const float step = hist_width / static_cast<float>(spc);
  const float ct = std::cos(kp.orientation_rad) * step;
  const float st = std::sin(kp.orientation_rad) * step;
  alignas(32) float desc[d * d * n];
  descriptorHistogram(g, width, height, x, y, ct, st, desc_off_u_.data(), desc_off_v_.data(),
                      desc_weight_.data(), desc, spc);
  // Squared norms in four interleaved partial sums (a fixed order; no serial add chain).
  const auto sumSquares = [&desc]() {
    F4 acc = splat4(0.0f);
    for (int k = 0; k < d * d * n; k += 4) {
      const F4 v = load4(desc + k);
      acc += v * v;
    }
    float lanes[4];
    store4(lanes, acc);
    return (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
  };
  float norm2 = sumSquares();
  const float thr = std::sqrt(norm2) * params_.descriptor_clamp;
  for (float& v : desc) v = v > thr ? thr : v;
  norm2 = sumSquares();
  const float scale = 512.0f / (std::sqrt(norm2) > 1e-7f ? std::sqrt(norm2) : 1e-7f);
  for (int k = 0; k < d * d * n; ++k) {
    const float q = desc[k] * scale + 0.5f;
    kp.descriptor[static_cast<std::size_t>(k)] =
        static_cast<std::uint8_t>(q >= 255.0f ? 255 : static_cast<int>(q));
  }
}

// The layer being searched, for refine().
struct SiftDetector::Layer {
  const Pixel* g[4];  ///< G_{layer-1} .. G_{layer+2}
  std::ptrdiff_t w;
  int width, height, octave, layer, border;
  float contrast, edge_ratio, octave_scale;
  float octave_offset;  ///< input pixel of octave pixel 0 (centred decimation)
  std::int64_t t_ori = 0;
  std::int64_t t_desc = 0;
};

// One 3x3x3 extremum at (x, y) with D = v: refinement, thresholds, orientations, descriptors.
// Kept out of line so that the scan loop in detectLayer stays in registers.
__attribute__((noinline)) void SiftDetector::refine(Layer& L, int x, int y, float v,
                                                    IVector<Keypoint>& out) noexcept {
  ++stats_.extrema;
  const SiftParams& p = params_;
  const int s = p.intervals;
  const int width = L.width;
  const int height = L.height;
  const int b = L.border;
  const int layer = L.layer;
  const int octave = L.octave;
  const float contrast = L.contrast;
  const float edge_ratio = L.edge_ratio;
  const float octave_scale = L.octave_scale;
  const float octave_offset = L.octave_offset;
  const Pixel* const* g = L.g;
  const std::ptrdiff_t w = L.w;
  // D_{layer-1+l}(x, y) for l = 0, 1, 2.
  const auto dog = [g, w](int l, int xx, int yy) {
    const std::ptrdiff_t o = yy * w + xx;
    return static_cast<float>(g[l + 1][o]) - static_cast<float>(g[l][o]);
  };
  // Quadratic refinement: re-centre spatially while the offset exceeds 0.6 px.
  int xi = x;
  int yi = y;
  float off[3] = {0.0f, 0.0f, 0.0f};
  float grad[3] = {0.0f, 0.0f, 0.0f};
  float dxx = 0.0f, dyy = 0.0f, dxy = 0.0f, vc = v;
  bool solved = false;
  for (int iter = 0; iter < p.max_refine_iterations; ++iter) {
    vc = dog(1, xi, yi);
    grad[0] = 0.5f * (dog(1, xi + 1, yi) - dog(1, xi - 1, yi));
    grad[1] = 0.5f * (dog(1, xi, yi + 1) - dog(1, xi, yi - 1));
    grad[2] = 0.5f * (dog(2, xi, yi) - dog(0, xi, yi));
    dxx = dog(1, xi + 1, yi) + dog(1, xi - 1, yi) - 2.0f * vc;
    dyy = dog(1, xi, yi + 1) + dog(1, xi, yi - 1) - 2.0f * vc;
    const float dss = dog(2, xi, yi) + dog(0, xi, yi) - 2.0f * vc;
    dxy = 0.25f * (dog(1, xi + 1, yi + 1) - dog(1, xi - 1, yi + 1) - dog(1, xi + 1, yi - 1) +
                   dog(1, xi - 1, yi - 1));
    const float dxs =
        0.25f * (dog(2, xi + 1, yi) - dog(2, xi - 1, yi) - dog(0, xi + 1, yi) + dog(0, xi - 1, yi));
    const float dys =
        0.25f * (dog(2, xi, yi + 1) - dog(2, xi, yi - 1) - dog(0, xi, yi + 1) + dog(0, xi, yi - 1));
    // Solve H * off = -grad by the adjugate (H symmetric).
    const float a00 = dyy * dss - dys * dys;
    const float a01 = dxs * dys - dxy * dss;
    const float a02 = dxy * dys - dxs * dyy;
    const float a11 = dxx * dss - dxs * dxs;
    const float a12 = dxs * dxy - dxx * dys;
    const float a22 = dxx * dyy - dxy * dxy;
    const float det = dxx * a00 + dxy * a01 + dxs * a02;
    if (!(std::fabs(det) > 1e-12f)) {
      solved = false;
      break;
    }
    const float inv = -1.0f / det;
    off[0] = inv * (a00 * grad[0] + a01 * grad[1] + a02 * grad[2]);
    off[1] = inv * (a01 * grad[0] + a11 * grad[1] + a12 * grad[2]);
    off[2] = inv * (a02 * grad[0] + a12 * grad[1] + a22 * grad[2]);
    solved = true;
    const int step_x = (off[0] > 0.6f && xi < width - b - 1) ? 1
                       : (off[0] < -0.6f && xi > b)          ? -1
                                                             : 0;
    const int step_y = (off[1] > 0.6f && yi < height - b - 1) ? 1
                       : (off[1] < -0.6f && yi > b)           ? -1
                                                              : 0;
    if (step_x == 0 && step_y == 0) break;
    xi += step_x;
    yi += step_y;
  }
  if (!solved ||
      !(std::fabs(off[0]) < 1.5f && std::fabs(off[1]) < 1.5f && std::fabs(off[2]) < 1.5f)) {
    ++stats_.rejected_unstable;
    return;
  }
  const float contr = vc + 0.5f * (grad[0] * off[0] + grad[1] * off[1] + grad[2] * off[2]);
  if (!(std::fabs(contr) >= contrast)) {
    ++stats_.rejected_contrast;
    return;
  }
  const float tr = dxx + dyy;
  const float det2 = dxx * dyy - dxy * dxy;
  if (!(det2 > 0.0f) || !(tr * tr < edge_ratio * det2)) {
    ++stats_.rejected_edge;
    return;
  }

  Keypoint kp;
  const float xo = static_cast<float>(xi) + off[0];
  const float yo = static_cast<float>(yi) + off[1];
  const float sub = static_cast<float>(layer) + off[2];
  const float sigma_oct = p.sigma0 * std::exp2(sub / static_cast<float>(s));
  kp.u = xo * octave_scale + octave_offset;
  kp.v = yo * octave_scale + octave_offset;
  kp.scale = sigma_oct * octave_scale;
  kp.response = std::fabs(contr) / (255.0f * kPixelScale);
  kp.octave = static_cast<std::int16_t>(octave);
  kp.layer = static_cast<std::int16_t>(layer);
  // With a describe budget the filter runs later, in order of promise (flushDeferred).
  const bool defer = budget_.max_described > 0;
  if (!defer && filter_ != nullptr && !filter_(filter_context_, kp)) {
    ++stats_.rejected_filter;
    return;
  }
  // Gaussian level nearest the refined scale: layer-1, layer or layer+1 (all in the ring).
  int gl = roundToInt(off[2]);
  if (gl < -1) gl = -1;
  if (gl > 1) gl = 1;
  const Pixel* gauss = g[1 + gl];
  int cx = roundToInt(xo);
  int cy = roundToInt(yo);
  if (cx < 1) cx = 1;
  if (cx > width - 2) cx = width - 2;
  if (cy < 1) cy = 1;
  if (cy > height - 2) cy = height - 2;
  if (defer) {
    // Filtered and described after the layer's search, the most promising first (flushDeferred).
    Deferred dk{kp.u, kp.v, kp.scale, kp.response, kp.octave, kp.layer, gauss, xo, yo,
                sigma_oct, cx, cy, false};
    if (!deferred_.push_back(dk)) ++stats_.budget_skipped_keypoints;
    return;
  }
  queuePending(L, kp, gauss, xo, yo, sigma_oct, cx, cy, out);
}

void SiftDetector::queuePending(Layer& L, const Keypoint& kp, const Pixel* gauss, float x,
                                float y, float sigma_oct, int cx, int cy,
                                IVector<Keypoint>& out) noexcept {
  Pending& q = pending_[static_cast<std::size_t>(n_pending_++)];
  q.kp = kp;
  q.gauss = gauss;
  q.x = x;
  q.y = y;
  q.sigma_oct = sigma_oct;
  q.cx = cx;
  q.cy = cy;
  if (n_pending_ == kPendingBatch) flushPending(L, out);
}

Keypoint SiftDetector::keypointOf(const Deferred& d) noexcept {
  Keypoint kp;
  kp.u = d.u;
  kp.v = d.v;
  kp.scale = d.scale;
  kp.response = d.response;
  kp.octave = d.octave;
  kp.layer = d.layer;
  return kp;
}

// The layer's deferred keypoints. Selection: each is filtered (setKeypointFilter) in order of
// promise, |response| descending (ties: the earlier found), until `quota` passed or
// `filter_quota` were filtered; the rest are skipped unfiltered. Then the selected are described
// in the order refine() found them. When nothing binds every keypoint is filtered and the
// passing ones are described with the same calls in the same order as without a budget (the
// filter reads only its arguments and the image), so the output is the unbudgeted one.
void SiftDetector::flushDeferred(Layer& L, std::size_t quota, std::size_t filter_quota,
                                 IVector<Keypoint>& out) noexcept {
  const std::size_t n = deferred_.size();
  if (n == 0) return;
  const bool filtered = filter_ != nullptr;
  const std::size_t tries = std::min(n, filtered ? filter_quota : quota);
  std::uint32_t* order = deferred_order_.data();
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
  // Promise order matters only when something binds; then it is built a chunk at a time (each
  // about twice what the K share still needs) by heap selection: no allocation, no recursion
  // (std::sort's introsort recurses, which the stack bound refuses).
  const bool ranked = tries < n || n > quota;
  const auto before = [this](std::uint32_t a, std::uint32_t b) {
    const float ra = deferred_[a].response, rb = deferred_[b].response;
    return ra > rb || (ra == rb && a < b);
  };
  std::size_t passed = 0, tried = 0, sorted = ranked ? 0 : n;
  for (; tried < tries && passed < quota; ++tried) {
    if (tried == sorted) {
      const std::size_t want = std::min(tries - sorted, 2 * (quota - passed) + kPendingBatch);
      std::partial_sort(order + sorted, order + sorted + want, order + n, before);
      sorted += want;
    }
    Deferred& d = deferred_[order[tried]];
    if (filtered && !filter_(filter_context_, keypointOf(d))) {
      ++stats_.rejected_filter;
      continue;
    }
    d.selected = true;
    ++passed;
  }
  filtered_ += tried;
  stats_.budget_skipped_keypoints += static_cast<std::uint32_t>(n - tried);
  std::size_t queued = 0;
  const bool timed = budget_.deadline_ns > 0 && clock_ != nullptr;
  bool late = false;
  for (std::size_t i = 0; i < n; ++i) {
    const Deferred& d = deferred_[i];
    if (!d.selected) continue;
    // Late: the rest of the layer's selection is skipped too (checked once per batch).
    if (timed && !late && queued % kPendingBatch == 0 && queued > 0)
      late = clock_() > budget_.deadline_ns;
    if (late) {
      ++stats_.budget_skipped_keypoints;
      continue;
    }
    ++queued;
    queuePending(L, keypointOf(d), d.gauss, d.x, d.y, d.sigma_oct, d.cx, d.cy, out);
    ++described_;
  }
  deferred_.clear();
}

// Orientations of the pending keypoints, then their descriptors, in the order refine() queued
// them: the same calls in the same order for each keypoint as one at a time (orientations()
// and describe() depend only on their arguments and the level), so the same output; the
// overflow heap sees the same sequence of addKeypoint calls.
void SiftDetector::flushPending(Layer& L, IVector<Keypoint>& out) noexcept {
  if (n_pending_ == 0) return;
  const std::int64_t t0 = now();
  stats_.described += static_cast<std::uint32_t>(n_pending_);
  for (int i = 0; i < n_pending_; ++i) {
    Pending& q = pending_[static_cast<std::size_t>(i)];
    q.n_ori = orientations(q.gauss, L.width, L.height, q.cx, q.cy, q.sigma_oct, q.angles);
  }
  const std::int64_t t1 = now();
  for (int i = 0; i < n_pending_; ++i) {
    Pending& q = pending_[static_cast<std::size_t>(i)];
    for (int a = 0; a < q.n_ori; ++a) {
      q.kp.orientation_rad = q.angles[a];
      if (!wouldKeep(q.kp.response, out)) {
        ++stats_.overflow;
        continue;
      }
      describe(q.gauss, L.width, L.height, q.x, q.y, q.sigma_oct, q.kp);
      addKeypoint(q.kp, out);
    }
  }
  L.t_ori += t1 - t0;
  L.t_desc += now() - t1;
  n_pending_ = 0;
}

void SiftDetector::detectLayer(int octave, int layer, int width, int height, int base_slot,
                               std::size_t quota, std::size_t filter_quota,
                               IVector<Keypoint>& out) noexcept {
  const std::int64_t t_start = now();
  const SiftParams& p = params_;
  const int s = p.intervals;
  Layer L;
  for (int l = 0; l < 4; ++l) L.g[l] = level((base_slot + layer - 1 + l) & (kLevels - 1));
  const Pixel* const* g = L.g;
  const std::ptrdiff_t w = width;
  L.w = w;
  L.width = width;
  L.height = height;
  L.octave = octave;
  L.layer = layer;
  L.border = p.border_px;
  // Thresholds in level units (intensity x 255 x kPixelScale).
  L.contrast = p.contrast_threshold / static_cast<float>(s) * 255.0f * kPixelScale;
  const float prelim = 0.5f * L.contrast;
  // Polarity filter: an unreachable threshold switches maxima (dark blobs) or minima off.
  constexpr float kOff = 1e30f;
  const float t_max = p.polarity < 0 ? kOff : prelim;
  const float t_min = p.polarity > 0 ? -kOff : -prelim;
  L.edge_ratio = (p.edge_threshold + 1.0f) * (p.edge_threshold + 1.0f) / p.edge_threshold;
  L.octave_scale = std::ldexp(1.0f, octave);  // octave pixel -> input pixel
  L.octave_offset = octave_offset_;
  const int b = p.border_px;

  // Rolling rows: D at y and y + 1 and the 3-wide row maxima / minima at y - 1 .. y + 1 (one
  // new row of each per step). The extremes live in the blur's row scratch (row_a_, row_b_:
  // two rows of kMaxImageWidth each, idle while a layer is scanned; reusing it adds no peak
  // memory) and in dog_rows_.
  static_assert(2 * static_cast<std::size_t>(limits::kMaxImageWidth) <= kRowScratch,
                "two scan rows per blur scratch row");
  float* d_c = dog_rows_[0].data();
  float* d_dn = dog_rows_[1].data();
  float* hx_up = dog_rows_[2].data() + b;
  float* hx_c = dog_rows_[3].data() + b;
  float* hx_dn = row_a_.data() + b;
  float* hn_up = row_a_.data() + limits::kMaxImageWidth + b;
  float* hn_c = row_b_.data() + b;
  float* hn_dn = row_b_.data() + limits::kMaxImageWidth + b;
  const int n = width - 2 * b;
  std::uint8_t* mask = mask_.data();
  // The mask is packed 64 entries at a time: the ones after the searched range stay zero.
  std::memset(mask + width - b, 0, 64);
  static_assert(limits::kMaxImageWidth <= 65535, "scan_x_ holds x as uint16");
  std::uint16_t* const xs = scan_x_.data();
  rowDiff(d_c, g[2] + (b - 1) * w, g[1] + (b - 1) * w, width);
  rowExtremes3(hx_c, hn_c, d_c + b, n);
  rowDiff(d_dn, g[2] + b * w, g[1] + b * w, width);
  rowExtremes3(hx_dn, hn_dn, d_dn + b, n);
  for (int y = b; y < height - b; ++y) {
    // Each ring moves down one row; the oldest row is recycled for the new one.
    std::swap(d_c, d_dn);
    std::swap(hx_up, hx_c);
    std::swap(hx_c, hx_dn);
    std::swap(hn_up, hn_c);
    std::swap(hn_c, hn_dn);
    rowDiff(d_dn, g[2] + (y + 1) * w, g[1] + (y + 1) * w, width);
    // Vectorised pre-filter: above threshold and extreme among the 8 same-layer neighbours.
    const ScanRows rows{d_c + b, d_dn + b, hx_up, hx_c, hx_dn, hn_up, hn_c, hn_dn};
    candidateMaskRow(mask + b, rows, t_max, t_min, n);
    // Candidates in ascending x. Eight mask bytes (0 / 1) per word become eight bits (the
    // multiply moves byte i's bit to bit 56 + i; the other partial products land at distinct
    // positions below bit 56 or beyond bit 63, so nothing carries into the top byte), 64 bits
    // per step: one data-dependent loop exit per 64 entries instead of a branch per 8.
    int nc = 0;
    for (int x0 = b; x0 < width - b; x0 += 64) {
#if SIGNLOC_SIFT_NEON
      std::uint64_t bits = sift_neon::candidateMaskBits64(mask + x0);
#else
      std::uint64_t bits = 0;
      for (int j = 0; j < 8; ++j) {
        std::uint64_t word;
        std::memcpy(&word, mask + x0 + 8 * j, sizeof word);
        bits |= ((word * 0x0102040810204080ull) >> 56) << (8 * j);
      }
#endif
      while (bits != 0) {
        xs[nc++] = static_cast<std::uint16_t>(x0 + __builtin_ctzll(bits));
        bits &= bits - 1;
      }
    }
    const int ne = keepExtrema(xs, nc, g, y * w, w, width);
    for (int k = 0; k < ne; ++k) refine(L, xs[k], y, d_c[xs[k]], out);
  }
  if (budget_.max_described > 0) flushDeferred(L, quota, filter_quota, out);
  flushPending(L, out);
  timers_.orientation_ns += L.t_ori;
  timers_.descriptor_ns += L.t_desc;
  timers_.extrema_ns += now() - t_start - L.t_ori - L.t_desc;
}

Status SiftDetector::detect(const GrayView& image, IVector<Keypoint>& out) noexcept {
  out.clear();
  stats_ = SiftStats{};
  timers_ = Timers{};
  n_pending_ = 0;
  heap_built_ = false;
  SIGNLOC_RETURN_IF_ERROR(checkParams(params_));
  SIGNLOC_RETURN_IF_ERROR(checkImage(image));
  if (image.width < 16 || image.height < 16)
    return Status(StatusCode::kInvalidArgument, "sift: image smaller than 16 x 16 px");
  const SiftParams& p = params_;
  if (p.upsample &&
      (2 * image.width > limits::kMaxImageWidth || 2 * image.height > limits::kMaxImageHeight))
    return Status(StatusCode::kCapacityExceeded,
                  "sift: upsampling needs the doubled image within the build's maximum size");
  const std::int64_t t_begin = now();

  // Octave base: the input as float (doubled with linear interpolation, sample 2m = pixel m).
  int width = image.width;
  int height = image.height;
  int first_octave = 0;
  Pixel* in = level(0);
  if (p.upsample) {
    first_octave = -1;
    const int w2 = 2 * width;
    for (int y = 0; y < height; ++y) {
      const std::uint8_t* r0 = image.row(y);
      const std::uint8_t* r1 = image.row(y + 1 < height ? y + 1 : y);
      Pixel* o0 = in + static_cast<std::ptrdiff_t>(2 * y) * w2;
      Pixel* o1 = o0 + w2;
      for (int x = 0; x < width; ++x) {  // exact in 8.8 fixed point
        const int x1 = x + 1 < width ? x + 1 : x;
        const int a = r0[x], bb = r0[x1], c = r1[x], dd = r1[x1];
        o0[2 * x] = static_cast<Pixel>(a << 8);
        o0[2 * x + 1] = static_cast<Pixel>((a + bb) << 7);
        o1[2 * x] = static_cast<Pixel>((a + c) << 7);
        o1[2 * x + 1] = static_cast<Pixel>((a + bb + c + dd) << 6);
      }
    }
    width = w2;
    height *= 2;
  } else {
    for (int y = 0; y < height; ++y) {
      const std::uint8_t* r = image.row(y);
      Pixel* o = in + static_cast<std::ptrdiff_t>(y) * width;
      for (int x = 0; x < width; ++x) o[x] = static_cast<Pixel>(r[x] << 8);
    }
  }
  const float prior = p.upsample ? 2.0f * p.assumed_blur : p.assumed_blur;
  const int s = p.intervals;
  // Optional finer layers in the first octave: its ladder starts at sigma0 * 2^(-extra / s)
  // (the input's own blur permitting), DoG layers 1 - extra .. s.
  const int extra = p.first_octave_extra_layers;
  const float sigma_first = static_cast<float>(static_cast<double>(p.sigma0) *
                                               std::pow(2.0, -static_cast<double>(extra) / s));
  const float sig_diff = std::sqrt(std::fmax(sigma_first * sigma_first - prior * prior, 0.01f));
  blur(level(0), level(1), width, height, sig_diff);
  int base_slot = (1 + extra) & (kLevels - 1);  // G_{-extra} is in slot 1
  const std::int64_t t_base = now();
  timers_.pyramid_ns += t_base - t_begin;

  const int min_dim = width < height ? width : height;
  int n_oct = static_cast<int>(std::lround(std::log2(static_cast<double>(min_dim)))) - 2;
  if (p.max_octaves > 0 && n_oct > p.max_octaves) n_oct = p.max_octaves;
  constexpr int kSigOffset = 4;  // sig_inc index of level 0 (levels from -2)
  float sig_inc[16];
  for (int i = 1 - extra; i <= s + 2; ++i) sig_inc[i + kSigOffset] = incrementalSigma(p, i);
  const auto slot = [&base_slot](int i) { return (base_slot + i) & (kLevels - 1); };
  // Centred decimation: the next base is the 2 x 2 box mean of G_{s-1} (blur 2 sigma0 / k in
  // this octave's pixels, sigma0 / k in the next one's), which the [1/2 1/2] box per axis
  // raises by variance 1/4 old = 1/16 new pixels^2; one small blur then brings it to exactly
  // sigma0, so every level of the next octave, G_0 included (it forms D_0), has its nominal
  // blur. (The box mean of G_s itself would leave G_0 at sqrt(sigma0^2 + 1/16): D_0 ~5 %
  // weaker, biasing the layer-1 extremum test and the scale fit.)
  float sig_box_to_base = 0.0f;
  if (p.centred_decimation) {
    const double s0 = static_cast<double>(p.sigma0);
    const double below = s0 / std::pow(2.0, 1.0 / s);
    sig_box_to_base = static_cast<float>(std::sqrt(s0 * s0 - below * below - 1.0 / 16.0));
  }
  // Input pixel of octave pixel 0: sample 0 of the doubled image is pixel 0; each centred
  // decimation moves it by half a pixel of the octave it decimates.
  octave_offset_ = 0.0f;

  // Describe budget: the layers' shares (SiftBudget::max_described).
  const std::size_t max_described = static_cast<std::size_t>(budget_.max_described);
  const int total_layers = n_oct * s + extra;
  // A layer may use what is left of a per-frame count minus a reserve of count / (2 x layers)
  // for each layer still to come (describe and filter budgets alike).
  const auto share = [total_layers](std::size_t count, std::size_t used, int layers_done) {
    if (count == 0 || total_layers <= 0) return count;
    const std::size_t reserve = count / (2 * static_cast<std::size_t>(total_layers));
    const std::size_t left = count > used ? count - used : 0;
    const std::size_t after = static_cast<std::size_t>(
        total_layers - layers_done - 1 > 0 ? total_layers - layers_done - 1 : 0);
    return left > reserve * after ? left - reserve * after : std::min(left, reserve);
  };
  const std::size_t max_filtered = budget_.max_filtered > 0
                                       ? static_cast<std::size_t>(budget_.max_filtered)
                                       : limits::kMaxKeypoints;
  int layers_done = 0;
  described_ = 0;
  filtered_ = 0;
  deferred_.clear();
  for (int o = 0; o < n_oct; ++o) {
    if (width < 2 * p.border_px + 3 || height < 2 * p.border_px + 3) break;
    if (o > 0 && budget_.deadline_ns > 0 && clock_ != nullptr && clock_() > budget_.deadline_ns) {
      stats_.budget_skipped_octaves = static_cast<std::uint32_t>(n_oct - o);
      break;
    }
    ++stats_.octaves;
    const int first_layer = o == 0 ? 1 - extra : 1;
    std::int64_t t0 = now();
    blur(level(slot(first_layer - 1)), level(slot(first_layer)), width, height,
         sig_inc[first_layer + kSigOffset]);
    blur(level(slot(first_layer)), level(slot(first_layer + 1)), width, height,
         sig_inc[first_layer + 1 + kSigOffset]);
    timers_.pyramid_ns += now() - t0;
    for (int i = first_layer; i <= s; ++i) {
      t0 = now();
      blur(level(slot(i + 1)), level(slot(i + 2)), width, height, sig_inc[i + 2 + kSigOffset]);
      timers_.pyramid_ns += now() - t0;
      const std::size_t quota = share(max_described, described_, layers_done);
      const std::size_t filter_quota =
          budget_.max_filtered > 0 ? share(max_filtered, filtered_, layers_done) : max_filtered;
      ++layers_done;
      detectLayer(o + first_octave, i, width, height, base_slot, quota, filter_quota, out);
    }
    if (o + 1 < n_oct) {
      t0 = now();
      const int nw = width / 2;
      const int nh = height / 2;
      if (p.centred_decimation) {
        // 2 x 2 block means of G_{s-1} (rounded, exact in integers) into G_{s+1}'s slot, then
        // blurred to sigma0 into G_{s+2}'s slot, the next octave's G_0; the other slots are
        // free for its G_1 .. G_3.
        const Pixel* src = level(slot(s - 1));
        Pixel* box = level(slot(s + 1));
        for (int y = 0; y < nh; ++y) {
          const Pixel* r0 = src + static_cast<std::ptrdiff_t>(2 * y) * width;
          const Pixel* r1 = r0 + width;
          Pixel* d = box + static_cast<std::ptrdiff_t>(y) * nw;
          for (int x = 0; x < nw; ++x) {
            const std::uint32_t sum =
                static_cast<std::uint32_t>(r0[2 * x]) + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1];
            d[x] = static_cast<Pixel>((sum + 2) >> 2);
          }
        }
        blur(box, level(slot(s + 2)), nw, nh, sig_box_to_base);
        base_slot = slot(s + 2);
        octave_offset_ += 0.5f * std::ldexp(1.0f, o + first_octave);
      } else {
        // G_s (blur 2 sigma0) taken every second pixel into the free slot of G_{s-1}.
        const Pixel* src = level(slot(s));
        Pixel* dst = level(slot(s - 1));
        for (int y = 0; y < nh; ++y) {
          const Pixel* r = src + static_cast<std::ptrdiff_t>(2 * y) * width;
          Pixel* d = dst + static_cast<std::ptrdiff_t>(y) * nw;
          for (int x = 0; x < nw; ++x) d[x] = r[2 * x];
        }
        base_slot = slot(s - 1);
      }
      width = nw;
      height = nh;
      timers_.pyramid_ns += now() - t0;
    }
  }
  stats_.keypoints = static_cast<std::uint32_t>(out.size());
  if (clock_ != nullptr) {
    const std::int64_t t_end = now();
    if (perf_total_ != nullptr) perf_total_->record(t_end - t_begin);
    if (perf_pyramid_ != nullptr) perf_pyramid_->record(timers_.pyramid_ns);
    if (perf_extrema_ != nullptr) perf_extrema_->record(timers_.extrema_ns);
    if (perf_orientation_ != nullptr) perf_orientation_->record(timers_.orientation_ns);
    if (perf_descriptor_ != nullptr) perf_descriptor_->record(timers_.descriptor_ns);
  }
  return Status::ok();
}

}  // namespace signloc
