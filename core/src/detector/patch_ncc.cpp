#include "signloc/detector/patch_ncc.hpp"

#include <cmath>

namespace signloc {

namespace {
inline float keys(float x) noexcept {
  constexpr float a = -0.5f;
  x = std::fabs(x);
  if (x < 1.0f) return ((a + 2.0f) * x - (a + 3.0f)) * x * x + 1.0f;
  if (x < 2.0f) return ((a * x - 5.0f * a) * x + 8.0f * a) * x - 4.0f * a;
  return 0.0f;
}
inline int clampi(int x, int lo, int hi) noexcept {
  return x < lo ? lo : (x > hi ? hi : x);
}
inline float cross2(const Eigen::Vector2f& a, const Eigen::Vector2f& b) noexcept {
  return a.x() * b.y() - a.y() * b.x();
}

// The Keys weights of the four taps at offsets -1, 0, 1, 2 from floor(x); returns floor(x).
inline int bicubicTaps(float x, float w[4]) noexcept {
  const float f = std::floor(x);
  const float d = x - f;
  for (int k = 0; k < 4; ++k) w[k] = keys(d - static_cast<float>(k - 1));
  return static_cast<int>(f);
}

// sum_r wv[r] * sum_c wu[c] * px(r, c), in this order, over the 4 x 4 taps px(r, c).
template <typename Pixel>
inline float bicubicSum(const float wu[4], const float wv[4], Pixel px) noexcept {
  float acc = 0.0f;
  for (int r = 0; r < 4; ++r) {
    float racc = 0.0f;
    for (int c = 0; c < 4; ++c) racc += wu[c] * static_cast<float>(px(r, c));
    acc += wv[r] * racc;
  }
  return acc;
}

// sampleBicubic, inlined into resampleQuad: taps inside the image are read without clamping
// (the same pixels, so the same bits).
inline float sampleBicubicInline(const GrayView& image, float u, float v) noexcept {
  float wu[4], wv[4];
  const int iu = bicubicTaps(u, wu), iv = bicubicTaps(v, wv);
  if (iu >= 1 && iv >= 1 && iu + 2 < image.width && iv + 2 < image.height) {
    const std::uint8_t* p = image.row(iv - 1) + (iu - 1);
    const std::ptrdiff_t stride = image.stride;
    return bicubicSum(wu, wv, [p, stride](int r, int c) { return p[r * stride + c]; });
  }
  return bicubicSum(wu, wv, [&image, iu, iv](int r, int c) {
    return image.row(clampi(iv + r - 1, 0, image.height - 1))[clampi(iu + c - 1, 0,
                                                                         image.width - 1)];
  });
}
}  // namespace

float sampleBicubic(const GrayView& image, float u, float v) noexcept {
  return sampleBicubicInline(image, u, v);
}

namespace {
// Four samples at once: each lane performs exactly the scalar code's operations in its order
// (IEEE single precision, no contraction), so the patch has the same bits as sample by sample.
typedef float F4 __attribute__((vector_size(16)));
typedef std::int32_t I4 __attribute__((vector_size(16)));

// keys() per lane: |x| by clearing the sign bit, both polynomials, then the branch's choice.
inline F4 keys4(F4 x) noexcept {
  constexpr float a = -0.5f;
  x = reinterpret_cast<F4>(reinterpret_cast<I4>(x) & 0x7fffffff);
  const F4 near = ((a + 2.0f) * x - (a + 3.0f)) * x * x + 1.0f;
  const F4 far = ((a * x - 5.0f * a) * x + 8.0f * a) * x - 4.0f * a;
  const F4 zero = {0.0f, 0.0f, 0.0f, 0.0f};
  return x < 1.0f ? near : (x < 2.0f ? far : zero);
}

// bicubicTaps() per lane for |x| < 2^30: floor as truncation less one where it rounded up.
inline I4 bicubicTaps4(F4 x, F4 w[4]) noexcept {
  const I4 t = __builtin_convertvector(x, I4);
  F4 f = __builtin_convertvector(t, F4);
  const F4 one = {1.0f, 1.0f, 1.0f, 1.0f};
  f = f > x ? f - one : f;
  const F4 d = x - f;
  for (int k = 0; k < 4; ++k) w[k] = keys4(d - static_cast<float>(k - 1));
  return __builtin_convertvector(f, I4);
}
}  // namespace

void resampleQuad(const GrayView& image, const Quad& q, Patch& out) noexcept {
  constexpr int n = kPatchSide;
  static_assert(n % 4 == 0, "the patch side is a whole number of 4-sample groups");
  constexpr float inv = 1.0f / static_cast<float>(n - 1);
  constexpr float kLaneRange = 1073741824.0f;  // 2^30: bicubicTaps4's floor is exact below it
  // Vertical segments j: top_j -> bottom_j.
  Eigen::Vector2f top[n], vdir[n];
  for (int j = 0; j < n; ++j) {
    const float f = static_cast<float>(j) * inv;
    top[j] = q[0] + f * (q[1] - q[0]);
    const Eigen::Vector2f bottom = q[2] + f * (q[3] - q[2]);
    vdir[j] = bottom - top[j];
  }
  const std::ptrdiff_t stride = image.stride;
  for (int i = 0; i < n; ++i) {
    const float f = static_cast<float>(i) * inv;
    const Eigen::Vector2f left = q[0] + f * (q[2] - q[0]);
    const Eigen::Vector2f right = q[1] + f * (q[3] - q[1]);
    const Eigen::Vector2f hdir = right - left;
    float pu[n], pv[n];
    for (int j = 0; j < n; ++j) {
      // left + s * hdir = top_j + r * vdir_j  ->  s = cross(top_j - left, vdir_j) / cross(hdir,
      // vdir_j)
      const float den = cross2(hdir, vdir[j]);
      Eigen::Vector2f p;
      if (std::fabs(den) > 1e-9f) {
        const float s = cross2(top[j] - left, vdir[j]) / den;
        p = left + s * hdir;
      } else {
        p = left + static_cast<float>(j) * inv * hdir;  // degenerate quad: fall back
      }
      pu[j] = p.x();
      pv[j] = p.y();
    }
    float* const row = &out[static_cast<std::size_t>(i) * n];
    for (int j = 0; j < n; j += 4) {
      bool lanes = true;  // every lane inside the image's interior (no clamped taps)
      for (int l = 0; l < 4 && lanes; ++l)
        lanes = std::fabs(pu[j + l]) < kLaneRange && std::fabs(pv[j + l]) < kLaneRange;
      F4 wu[4], wv[4];
      I4 iu = {0, 0, 0, 0}, iv = {0, 0, 0, 0};
      if (lanes) {
        const F4 u = {pu[j], pu[j + 1], pu[j + 2], pu[j + 3]};
        const F4 v = {pv[j], pv[j + 1], pv[j + 2], pv[j + 3]};
        iu = bicubicTaps4(u, wu);
        iv = bicubicTaps4(v, wv);
        for (int l = 0; l < 4 && lanes; ++l)
          lanes = iu[l] >= 1 && iv[l] >= 1 && iu[l] + 2 < image.width && iv[l] + 2 < image.height;
      }
      if (!lanes) {
        for (int l = 0; l < 4; ++l) row[j + l] = sampleBicubicInline(image, pu[j + l], pv[j + l]);
        continue;
      }
      const std::uint8_t* p[4];
      for (int l = 0; l < 4; ++l) p[l] = image.row(iv[l] - 1) + (iu[l] - 1);
      F4 acc = {0.0f, 0.0f, 0.0f, 0.0f};
      for (int r = 0; r < 4; ++r) {
        F4 racc = {0.0f, 0.0f, 0.0f, 0.0f};
        for (int c = 0; c < 4; ++c) {
          const std::ptrdiff_t o = r * stride + c;
          const F4 px = {static_cast<float>(p[0][o]), static_cast<float>(p[1][o]),
                         static_cast<float>(p[2][o]), static_cast<float>(p[3][o])};
          racc += wu[c] * px;
        }
        acc += wv[r] * racc;
      }
      for (int l = 0; l < 4; ++l) row[j + l] = acc[l];
    }
  }
}

void renderTemplate(const SignSpec& spec, Patch& out) noexcept {
  constexpr int n = kPatchSide;
  constexpr int ss = 8;
  const double w = spec.e_width_m, h = spec.e_height_m;
  const double dx = w / (n - 1), dy = h / (n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double acc = 0.0;
      for (int a = 0; a < ss; ++a)
        for (int b = 0; b < ss; ++b) {
          const double x = -0.5 * w + dx * (j - 0.5 + (b + 0.5) / ss);
          const double y = 0.5 * h - dy * (i - 0.5 + (a + 0.5) / ss);
          acc += static_cast<double>(spec.insideE(x, y) ? grayOf(spec.black) : grayOf(spec.white));
        }
      out[static_cast<std::size_t>(i) * n + j] = static_cast<float>(acc / (ss * ss));
    }
}

namespace {

/// smearAlongRows() along lines of the patch: sample j of line i at i * line_stride + j * step.
void smearAlongLines(const Patch& in, float length, float outside_gray, std::size_t line_stride,
                     std::size_t step, Patch& out) noexcept {
  constexpr int n = kPatchSide;
  if (!(length > 0.01f)) {  // no smear (and no cancellation in a tiny box's mean)
    out = in;
    return;
  }
  const float half = 0.5f * length;
  for (int i = 0; i < n; ++i) {
    const std::size_t base = static_cast<std::size_t>(i) * line_stride;
    float line[n];
    for (int j = 0; j < n; ++j) line[j] = in[base + static_cast<std::size_t>(j) * step];
    float cum[n + 1];  // cum[j]: integral of the line from -0.5 to j - 0.5
    cum[0] = 0.0f;
    for (int j = 0; j < n; ++j) cum[j + 1] = cum[j] + line[j];
    auto integral = [&](float x) noexcept {  // from -0.5 to x
      const float s = x + 0.5f;
      if (s <= 0.0f) return outside_gray * s;
      if (s >= static_cast<float>(n))
        return cum[n] + outside_gray * (s - static_cast<float>(n));
      const int j = static_cast<int>(s);
      return cum[j] + line[j] * (s - static_cast<float>(j));
    };
    for (int j = 0; j < n; ++j) {
      const float x = static_cast<float>(j);
      out[base + static_cast<std::size_t>(j) * step] =
          (integral(x + half) - integral(x - half)) / (2.0f * half);
    }
  }
}

}  // namespace

void smearAlongRows(const Patch& in, float length_cols, float outside_gray, Patch& out) noexcept {
  smearAlongLines(in, length_cols, outside_gray, kPatchSide, 1, out);
}

void smearAlongColumns(const Patch& in, float length_rows, float outside_gray,
                       Patch& out) noexcept {
  smearAlongLines(in, length_rows, outside_gray, 1, kPatchSide, out);
}

float normalizedCrossCorrelation(const Patch& a, const Patch& b) noexcept {
  const std::size_t n = a.size();
  double ma = 0.0, mb = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    ma += static_cast<double>(a[i]);
    mb += static_cast<double>(b[i]);
  }
  ma /= static_cast<double>(n);
  mb /= static_cast<double>(n);
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double da = static_cast<double>(a[i]) - ma, db = static_cast<double>(b[i]) - mb;
    sab += da * db;
    saa += da * da;
    sbb += db * db;
  }
  if (saa <= 1e-12 || sbb <= 1e-12) return 0.0f;
  return static_cast<float>(sab / std::sqrt(saa * sbb));
}

float halvesNormalizedCrossCorrelation(const Patch& a, const Patch& b) noexcept {
  constexpr int n = kPatchSide, h = kPatchSide / 2;
  // Sums per quarter q = 2 * (row >= h) + (col >= h); halves are pairs of quarters.
  double sa[4] = {}, sb[4] = {}, sab[4] = {}, saa[4] = {}, sbb[4] = {};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int q = 2 * (i >= h ? 1 : 0) + (j >= h ? 1 : 0);
      const double x = static_cast<double>(a[static_cast<std::size_t>(i) * n + j]);
      const double y = static_cast<double>(b[static_cast<std::size_t>(i) * n + j]);
      sa[q] += x;
      sb[q] += y;
      sab[q] += x * y;
      saa[q] += x * x;
      sbb[q] += y * y;
    }
  const double count = 2.0 * h * h;  // pixels per half
  // NCC of the union of quarters q0, q1 and the template's variance there.
  const auto half = [&](int q0, int q1, double& var_b) {
    const double ma = (sa[q0] + sa[q1]) / count, mb = (sb[q0] + sb[q1]) / count;
    const double cab = sab[q0] + sab[q1] - count * ma * mb;
    const double caa = saa[q0] + saa[q1] - count * ma * ma;
    const double cbb = sbb[q0] + sbb[q1] - count * mb * mb;
    var_b = cbb > 0.0 ? cbb : 0.0;
    return caa > 1e-9 && cbb > 1e-9 ? cab / std::sqrt(caa * cbb) : 0.0;
  };
  const auto pair = [&](int q00, int q01, int q10, int q11) {
    double v0 = 0.0, v1 = 0.0;
    const double c0 = half(q00, q01, v0), c1 = half(q10, q11, v1);
    return v0 + v1 > 0.0 ? (v0 * c0 + v1 * c1) / (v0 + v1) : 0.0;
  };
  const double left_right = pair(0, 2, 1, 3), top_bottom = pair(0, 1, 2, 3);
  return static_cast<float>(left_right > top_bottom ? left_right : top_bottom);
}

}  // namespace signloc
