// NEON kernels of the SIFT scale space and extremum scan on 32-bit ARM (armhf-neon-release:
// ARMv7-A, NEON-VFPv4), private to core/src/features/sift.cpp. GCC does not vectorise float
// loops for ARMv7 NEON (its float lanes flush denormals to zero and so are not IEEE-complete),
// hence intrinsics. Every lane performs the operations of the portable loops in sift.cpp in the
// same order (separate multiply and add, never a fused vfma: the portable code is built with
// -ffp-contract=off), so the results are those of every other target bit for bit, provided no
// operand or result is subnormal; why none is:
// - blur: the samples are integers (8.8 levels, their pair sums) and the kernel weights are
//   >= 2^-63 (blurNeonExact; the blur takes the portable loops otherwise). A vertical-pass
//   value is 0 or >= 2^-63 (a sum of non-negative products of such numbers) and each product of
//   the horizontal pass is 0 or >= 2^-63 x 2^-63 = 2^-126, the smallest normal float.
// - DoG and the candidate mask: differences of integers below 2^16, exact; vmaxq / vminq equal
//   the portable selects here (no value is NaN, none is -0: x - x is +0). GCC lowers the float
//   vector compares of arm_neon.h (vcgtq_f32 & co.) lane by lane without -ffast-math, so the
//   tests compare integers: the DoG values converted exactly, against integer thresholds (for
//   an integer v, v > t exactly when v > floor(t), and v < t exactly when v < ceil(t)).
// Rounding is to nearest even in both the NEON and the VFP unit; the float-to-int conversion
// truncates like static_cast.
#pragma once

#if defined(__ARM_NEON) && !defined(__aarch64__)
#define SIGNLOC_SIFT_NEON 1
#include <arm_neon.h>

#include <cmath>
#include <cstdint>

namespace signloc {
namespace sift_neon {

/// True when every kernel weight k[0..r] is at least 2^-63 (see the header comment): then the
/// NEON blur returns the bits of the portable one.
inline bool blurNeonExact(const float* k, int r) noexcept {
  constexpr float kMinWeight = 1.0842021724855044e-19f;  // 2^-63
  for (int t = 0; t <= r; ++t)
    if (!(k[t] >= kMinWeight)) return false;
  return true;
}

/// Eight uint16 as two float vectors (exact: below 2^24).
inline void toFloat8(uint16x8_t v, float32x4_t& lo, float32x4_t& hi) noexcept {
  lo = vcvtq_f32_u32(vmovl_u16(vget_low_u16(v)));
  hi = vcvtq_f32_u32(vmovl_u16(vget_high_u16(v)));
}

/// Vertical pass of the 8 x G entries at acc + x (G = 1, 2 or 4), as columnsFixed in sift.cpp:
/// acc[x] = k0 * up[0][x], then += k_t * (up[t][x] + dn[t][x]) for t = 1 .. r, the pair added
/// as integers.
template <int G>
inline __attribute__((always_inline)) void blurColumnsBlock(float* __restrict acc,
                                                            const std::uint16_t* const* up,
                                                            const std::uint16_t* const* dn,
                                                            const float* k, int r,
                                                            int x) noexcept {
  float32x4_t s[2 * G];
  const float32x4_t k0 = vdupq_n_f32(k[0]);
  for (int g = 0; g < G; ++g) {
    toFloat8(vld1q_u16(up[0] + x + 8 * g), s[2 * g], s[2 * g + 1]);
    s[2 * g] = vmulq_f32(k0, s[2 * g]);
    s[2 * g + 1] = vmulq_f32(k0, s[2 * g + 1]);
  }
  for (int t = 1; t <= r; ++t) {
    const std::uint16_t* a = up[t] + x;
    const std::uint16_t* b = dn[t] + x;
    const float32x4_t kt = vdupq_n_f32(k[t]);
    for (int g = 0; g < G; ++g) {
      const uint16x8_t ag = vld1q_u16(a + 8 * g);
      const uint16x8_t bg = vld1q_u16(b + 8 * g);
      const float32x4_t lo = vcvtq_f32_u32(vaddl_u16(vget_low_u16(ag), vget_low_u16(bg)));
      const float32x4_t hi = vcvtq_f32_u32(vaddl_u16(vget_high_u16(ag), vget_high_u16(bg)));
      s[2 * g] = vaddq_f32(s[2 * g], vmulq_f32(kt, lo));
      s[2 * g + 1] = vaddq_f32(s[2 * g + 1], vmulq_f32(kt, hi));
    }
  }
  for (int i = 0; i < 2 * G; ++i) vst1q_f32(acc + x + 4 * i, s[i]);
}

/// Horizontal pass of the 8 x G outputs at out + x (G = 1, 2 or 4), as rowFixed in sift.cpp:
/// out[x] = uint16(int(s + 0.5)) with s = k0 * acc[x], then += k_t * (acc[x - t] + acc[x + t])
/// for t = 1 .. r.
template <int G>
inline __attribute__((always_inline)) void blurRowBlock(std::uint16_t* __restrict out,
                                                        const float* __restrict acc,
                                                        const float* k, int r, int x) noexcept {
  float32x4_t s[2 * G];
  const float32x4_t k0 = vdupq_n_f32(k[0]);
  for (int i = 0; i < 2 * G; ++i) s[i] = vmulq_f32(k0, vld1q_f32(acc + x + 4 * i));
  for (int t = 1; t <= r; ++t) {
    const float* a = acc + x - t;
    const float* b = acc + x + t;
    const float32x4_t kt = vdupq_n_f32(k[t]);
    for (int i = 0; i < 2 * G; ++i)
      s[i] = vaddq_f32(s[i], vmulq_f32(kt, vaddq_f32(vld1q_f32(a + 4 * i), vld1q_f32(b + 4 * i))));
  }
  // Truncating conversion (static_cast<int>), then the low 16 bits (static_cast<uint16_t>).
  const float32x4_t half = vdupq_n_f32(0.5f);
  for (int g = 0; g < G; ++g) {
    const int32x4_t lo = vcvtq_s32_f32(vaddq_f32(s[2 * g], half));
    const int32x4_t hi = vcvtq_s32_f32(vaddq_f32(s[2 * g + 1], half));
    vst1q_u16(out + x + 8 * g,
              vreinterpretq_u16_s16(vcombine_s16(vmovn_s32(lo), vmovn_s32(hi))));
  }
}

/// Vertical pass of one row (blurColumnsBlock) over n >= 8 entries: 32 per step, then 16s, the
/// last 16 (or 8) redone as one block (a pure function of the sources).
inline void blurColumnsNeon(float* __restrict acc, const std::uint16_t* const* up,
                            const std::uint16_t* const* dn, const float* k, int r,
                            int n) noexcept {
  int x = 0;
  for (; x + 32 <= n; x += 32) blurColumnsBlock<4>(acc, up, dn, k, r, x);
  if (n >= 16) {
    for (; x + 16 <= n; x += 16) blurColumnsBlock<2>(acc, up, dn, k, r, x);
    if (x < n) blurColumnsBlock<2>(acc, up, dn, k, r, n - 16);
  } else {
    blurColumnsBlock<1>(acc, up, dn, k, r, 0);
    if (n > 8) blurColumnsBlock<1>(acc, up, dn, k, r, n - 8);
  }
}

/// Horizontal pass of one padded row (blurRowBlock; acc[-r] .. acc[n - 1 + r] valid) over
/// n >= 8 outputs, blocked as blurColumnsNeon.
inline void blurRowNeon(std::uint16_t* __restrict out, const float* __restrict acc,
                        const float* k, int r, int n) noexcept {
  int x = 0;
  for (; x + 32 <= n; x += 32) blurRowBlock<4>(out, acc, k, r, x);
  if (n >= 16) {
    for (; x + 16 <= n; x += 16) blurRowBlock<2>(out, acc, k, r, x);
    if (x < n) blurRowBlock<2>(out, acc, k, r, n - 16);
  } else {
    blurRowBlock<1>(out, acc, k, r, 0);
    if (n > 8) blurRowBlock<1>(out, acc, k, r, n - 8);
  }
}

/// out[x] = float(a[x]) - float(b[x]) (the DoG row), as rowDiff in sift.cpp.
inline void rowDiffNeon(float* __restrict out, const std::uint16_t* __restrict a,
                        const std::uint16_t* __restrict b, int n) noexcept {
  int x = 0;
  for (; x + 8 <= n; x += 8) {
    float32x4_t a_lo, a_hi, b_lo, b_hi;
    toFloat8(vld1q_u16(a + x), a_lo, a_hi);
    toFloat8(vld1q_u16(b + x), b_lo, b_hi);
    vst1q_f32(out + x, vsubq_f32(a_lo, b_lo));
    vst1q_f32(out + x + 4, vsubq_f32(a_hi, b_hi));
  }
  for (; x < n; ++x) out[x] = static_cast<float>(a[x]) - static_cast<float>(b[x]);
}

/// Four entries of candidateMask (sift.cpp) at x: the all-ones lanes are the candidates.
/// t_max = floor(t), t_min = ceil(t) of the float thresholds (see integerThreshold).
inline uint32x4_t candidateMask4(const float* __restrict c, const float* __restrict dn,
                                 const float* __restrict hx_up, const float* __restrict hx_c,
                                 float* __restrict hx_dn, const float* __restrict hn_up,
                                 const float* __restrict hn_c, float* __restrict hn_dn,
                                 int32x4_t t_max, int32x4_t t_min, int x) noexcept {
  const float32x4_t l = vld1q_f32(dn + x - 1);
  const float32x4_t m = vld1q_f32(dn + x);
  const float32x4_t r = vld1q_f32(dn + x + 1);
  const float32x4_t hx = vmaxq_f32(vmaxq_f32(l, m), r);
  const float32x4_t hn = vminq_f32(vminq_f32(l, m), r);
  vst1q_f32(hx_dn + x, hx);
  vst1q_f32(hn_dn + x, hn);
  const float32x4_t mx = vmaxq_f32(vmaxq_f32(vld1q_f32(hx_up + x), vld1q_f32(hx_c + x)), hx);
  const float32x4_t mn = vminq_f32(vminq_f32(vld1q_f32(hn_up + x), vld1q_f32(hn_c + x)), hn);
  const int32x4_t v = vcvtq_s32_f32(vld1q_f32(c + x));
  const int32x4_t mx_i = vcvtq_s32_f32(mx);
  const int32x4_t mn_i = vcvtq_s32_f32(mn);
  const uint32x4_t is_max = vandq_u32(vcgtq_s32(v, t_max), vcgeq_s32(v, mx_i));
  const uint32x4_t is_min = vandq_u32(vcltq_s32(v, t_min), vcleq_s32(v, mn_i));
  return vorrq_u32(is_max, is_min);
}

/// floor(t) (ceil(t) with up) as an int, t clamped to +-2^20, beyond every DoG value (|D| <
/// 2^16): for an integer v, v > t exactly when v > floor(t), v < t exactly when v < ceil(t).
inline std::int32_t integerThreshold(float t, bool up) noexcept {
  constexpr float kBeyond = 1048576.0f;  // 2^20
  const float c = t > kBeyond ? kBeyond : (t < -kBeyond ? -kBeyond : t);
  return static_cast<std::int32_t>(up ? std::ceil(c) : std::floor(c));
}

/// candidateMask of sift.cpp over n >= 16 entries (mask bytes 0 / 1, the row extremes of dn
/// stored), 16 per step; the last 16 are redone as one block (pure functions of the rows read).
inline void candidateMaskNeon(std::uint8_t* __restrict m, const float* __restrict c,
                              const float* __restrict dn, const float* __restrict hx_up,
                              const float* __restrict hx_c, float* __restrict hx_dn,
                              const float* __restrict hn_up, const float* __restrict hn_c,
                              float* __restrict hn_dn, float t_max, float t_min, int n) noexcept {
  const int32x4_t tx = vdupq_n_s32(integerThreshold(t_max, false));
  const int32x4_t tn = vdupq_n_s32(integerThreshold(t_min, true));
  const uint8x16_t one = vdupq_n_u8(1);
  const auto block = [&](int x) {
    uint32x4_t q[4];
    for (int j = 0; j < 4; ++j)
      q[j] = candidateMask4(c, dn, hx_up, hx_c, hx_dn, hn_up, hn_c, hn_dn, tx, tn, x + 4 * j);
    const uint16x8_t lo = vcombine_u16(vmovn_u32(q[0]), vmovn_u32(q[1]));
    const uint16x8_t hi = vcombine_u16(vmovn_u32(q[2]), vmovn_u32(q[3]));
    vst1q_u8(m + x, vandq_u8(vcombine_u8(vmovn_u16(lo), vmovn_u16(hi)), one));
  };
  int x = 0;
  for (; x + 16 <= n; x += 16) block(x);
  if (x < n) block(n - 16);
}

/// The 64 mask bytes (0 / 1) at m as 64 bits, bit i = m[i] (the scalar packing of detectLayer):
/// byte i shifted left by i % 8, then three rounds of pairwise adds sum each group of eight.
inline std::uint64_t candidateMaskBits64(const std::uint8_t* m) noexcept {
  const int8x8_t sh = vcreate_s8(0x0706050403020100ull);  // lane i: i
  uint8x8_t d[8];
  for (int j = 0; j < 8; ++j) d[j] = vshl_u8(vld1_u8(m + 8 * j), sh);
  const uint8x8_t p0 = vpadd_u8(d[0], d[1]);
  const uint8x8_t p1 = vpadd_u8(d[2], d[3]);
  const uint8x8_t p2 = vpadd_u8(d[4], d[5]);
  const uint8x8_t p3 = vpadd_u8(d[6], d[7]);
  const uint8x8_t bits = vpadd_u8(vpadd_u8(p0, p1), vpadd_u8(p2, p3));
  return vget_lane_u64(vreinterpret_u64_u8(bits), 0);
}

}  // namespace sift_neon
}  // namespace signloc
#else
#define SIGNLOC_SIFT_NEON 0
#endif
