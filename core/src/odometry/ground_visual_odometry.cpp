// Ground-camera visual odometry: phase correlation of two patches -> rigid motion -> (v, omega).
// See ground_visual_odometry.hpp for the method, the frames and the uncertainty model.
#include "signloc/odometry/ground_visual_odometry.hpp"

#include <algorithm>
#include <cmath>

namespace signloc::odometry {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kLog2N = [] {
  int l = 0;
  while ((1 << l) < GroundVisualOdometry::kN) ++l;
  return l;
}();
static_assert((1 << kLog2N) == GroundVisualOdometry::kN, "kGroundPatchSide must be a power of 2");

bool finitePositive(double x) { return std::isfinite(x) && x > 0.0; }

/// 2-D vector helpers (ground plane, metres).
struct Vec2 {
  double x = 0.0, y = 0.0;
};
Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
Vec2 rotate(Vec2 a, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return {c * a.x - s * a.y, s * a.x + c * a.y};
}

}  // namespace

const char* toString(GroundVoVerdict verdict) noexcept {
  switch (verdict) {
    case GroundVoVerdict::kOk:
      return "ok";
    case GroundVoVerdict::kFirstFrame:
      return "first frame";
    case GroundVoVerdict::kBadFrame:
      return "bad frame";
    case GroundVoVerdict::kGap:
      return "gap";
    case GroundVoVerdict::kTextureless:
      return "textureless";
    case GroundVoVerdict::kWeakPeak:
      return "weak peak";
    case GroundVoVerdict::kTooFast:
      return "too fast";
    case GroundVoVerdict::kInconsistent:
      return "inconsistent";
  }
  return "?";
}

Status GroundVisualOdometry::configure(const GroundVoConfig& c) noexcept {
  configured_ = false;
  const GroundCameraModel& m = c.camera;
  if (m.width <= 0 || m.height <= 0 || m.width > limits::kMaxGroundImageWidth ||
      m.height > limits::kMaxGroundImageHeight)
    return Status(StatusCode::kOutOfRange,
                  "ground camera frame size outside 1..limits::kMaxGroundImageWidth/Height");
  if (m.width < 2 * kN || m.height < kN)
    return Status(StatusCode::kOutOfRange,
                  "ground camera frame too small for two kGroundPatchSide patches side by side");
  if (!finitePositive(m.fx_px) || !finitePositive(m.fy_px) || !std::isfinite(m.cx_px) ||
      !std::isfinite(m.cy_px) || !finitePositive(m.height_m) || !std::isfinite(m.x_m) ||
      !std::isfinite(m.y_m) || !std::isfinite(m.yaw_rad))
    return Status(StatusCode::kInvalidArgument,
                  "ground camera: focal lengths and height must be > 0, all values finite");
  if (!(std::isfinite(c.height_sigma_m) && c.height_sigma_m >= 0.0) ||
      !finitePositive(c.pixel_sigma_px) || !(c.min_peak > 0.0 && c.min_peak < 1.0) ||
      !(std::isfinite(c.min_texture_gray) && c.min_texture_gray >= 0.0) ||
      !(c.max_shift_px > 0.0 && c.max_shift_px < kN / 2) ||
      !finitePositive(c.max_rigidity_error_px) || !finitePositive(c.max_dt_s) ||
      !(std::isfinite(c.drop_factor) && c.drop_factor > 1.0) || !finitePositive(c.max_accel_mps2))
    return Status(StatusCode::kInvalidArgument,
                  "ground visual odometry: a threshold is out of its range (see GroundVoConfig)");
  config_ = c;
  // Two patches on the centre row, side by side (the rotation's lever arm), with equal margins
  // for the second, motion-compensated extraction (update()).
  const int margin = (m.width - 2 * kN) / 2;
  patch_u0_ = {margin, m.width - margin - kN};
  patch_v0_ = (m.height - kN) / 2;
  for (int i = 0; i < kN; ++i)
    window_[static_cast<std::size_t>(i)] =
        static_cast<float>(0.5 - 0.5 * std::cos(2.0 * kPi * (i + 0.5) / kN));
  for (int i = 0; i < kN / 2; ++i)
    twiddle_[static_cast<std::size_t>(i)] = Complex(static_cast<float>(std::cos(2.0 * kPi * i / kN)),
                                                    static_cast<float>(-std::sin(2.0 * kPi * i / kN)));
  for (int i = 0; i < kN; ++i) {
    int r = 0;
    for (int b = 0; b < kLog2N; ++b)
      if ((i >> b) & 1) r |= 1 << (kLog2N - 1 - b);
    bit_reverse_[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(r);
  }
  has_previous_ = false;
  last_dt_s_ = 0.0;
  last_rate_px_s_ = -1.0;
  counts_ = {};
  dropped_ = 0;
  configured_ = true;
  return Status::ok();
}

void GroundVisualOdometry::fftColumns(Grid* g, bool inverse) const noexcept {
  // Radix-2 decimation in time on all kN columns at once: every butterfly combines two whole
  // rows with one twiddle, so the inner loop runs over contiguous memory (vectorises).
  Complex* d = g->data();
  for (int i = 0; i < kN; ++i) {
    const int j = bit_reverse_[static_cast<std::size_t>(i)];
    if (j > i)
      for (int u = 0; u < kN; ++u) {
        const Complex t = d[i * kN + u];
        d[i * kN + u] = d[j * kN + u];
        d[j * kN + u] = t;
      }
  }
  float* f = reinterpret_cast<float*>(d);  // interleaved re, im (std::complex layout)
  for (int len = 2; len <= kN; len <<= 1) {
    const int half = len / 2;
    const int step = kN / len;
    for (int start = 0; start < kN; start += len) {
      for (int k = 0; k < half; ++k) {
        const Complex w = twiddle_[static_cast<std::size_t>(k * step)];
        const float wr = w.real(), wi = inverse ? -w.imag() : w.imag();
        float* a = f + 2 * (start + k) * kN;
        float* b = f + 2 * (start + k + half) * kN;
        for (int u = 0; u < 2 * kN; u += 2) {
          const float br = b[u] * wr - b[u + 1] * wi;
          const float bi = b[u] * wi + b[u + 1] * wr;
          b[u] = a[u] - br;
          b[u + 1] = a[u + 1] - bi;
          a[u] += br;
          a[u + 1] += bi;
        }
      }
    }
  }
}

void GroundVisualOdometry::fft2d(Grid* g, bool inverse) const noexcept {
  // Rows: transpose, transform the columns, transpose back; then the columns.
  const auto transpose = [](Grid* m) {
    for (int r = 0; r < kN; ++r)
      for (int c = r + 1; c < kN; ++c) {
        const Complex t = (*m)[static_cast<std::size_t>(r * kN + c)];
        (*m)[static_cast<std::size_t>(r * kN + c)] = (*m)[static_cast<std::size_t>(c * kN + r)];
        (*m)[static_cast<std::size_t>(c * kN + r)] = t;
      }
  };
  transpose(g);
  fftColumns(g, inverse);
  transpose(g);
  fftColumns(g, inverse);
}

void GroundVisualOdometry::transformPatches(GrayView image, const int (&offset_u)[2],
                                            const int (&offset_v)[2], Grid* spectrum,
                                            double* texture) const noexcept {
  double min_std = 1e300;
  for (int p = 0; p < 2; ++p) {
    const int u0 = patch_u0_[static_cast<std::size_t>(p)] + offset_u[p];
    const int v0 = patch_v0_ + offset_v[p];
    double sum = 0.0, sum2 = 0.0;
    for (int v = 0; v < kN; ++v) {
      const std::uint8_t* row = image.row(v0 + v) + u0;
      for (int u = 0; u < kN; ++u) {
        sum += row[u];
        sum2 += static_cast<double>(row[u]) * row[u];
      }
    }
    const double n = static_cast<double>(kN) * kN;
    const double mean = sum / n;
    min_std = std::fmin(min_std, std::sqrt(std::fmax(0.0, sum2 / n - mean * mean)));
    const float m = static_cast<float>(mean);
    for (int v = 0; v < kN; ++v) {
      const std::uint8_t* row = image.row(v0 + v) + u0;
      const float wv = window_[static_cast<std::size_t>(v)];
      Complex* out = spectrum->data() + v * kN;
      for (int u = 0; u < kN; ++u) {
        const float x = (static_cast<float>(row[u]) - m) * wv * window_[static_cast<std::size_t>(u)];
        out[u] = p == 0 ? Complex(x, 0.0f) : Complex(out[u].real(), x);
      }
    }
  }
  *texture = min_std;
  fft2d(spectrum, false);
}

void GroundVisualOdometry::warpPatches(GrayView image, const double (&du)[2],
                                       const double (&dv)[2], double alpha,
                                       Grid* spectrum) const noexcept {
  const double ca = std::cos(alpha), sa = std::sin(alpha);
  const double half = 0.5 * (kN - 1);
  const double max_u = image.width - 1.001, max_v = image.height - 1.001;
  for (int p = 0; p < 2; ++p) {
    const double cu = patch_u0_[static_cast<std::size_t>(p)] + half + du[p];
    const double cv = patch_v0_ + half + dv[p];
    float* values = patch_;
    double sum = 0.0;
    for (int v = 0; v < kN; ++v)
      for (int u = 0; u < kN; ++u) {
        // Bilinear sample at centre + R(alpha) (offset); the frame's border is repeated.
        const double ou = u - half, ov = v - half;
        const double x = std::fmin(max_u, std::fmax(0.0, cu + ca * ou - sa * ov));
        const double y = std::fmin(max_v, std::fmax(0.0, cv + sa * ou + ca * ov));
        const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
        const double fx = x - x0, fy = y - y0;
        const std::uint8_t* r0 = image.row(y0) + x0;
        const std::uint8_t* r1 = image.row(y0 + 1) + x0;
        const double g = (1.0 - fy) * ((1.0 - fx) * r0[0] + fx * r0[1]) +
                         fy * ((1.0 - fx) * r1[0] + fx * r1[1]);
        values[v * kN + u] = static_cast<float>(g);
        sum += g;
      }
    const float m = static_cast<float>(sum / (static_cast<double>(kN) * kN));
    for (int v = 0; v < kN; ++v) {
      const float wv = window_[static_cast<std::size_t>(v)];
      Complex* out = spectrum->data() + v * kN;
      for (int u = 0; u < kN; ++u) {
        const float x = (values[v * kN + u] - m) * wv * window_[static_cast<std::size_t>(u)];
        out[u] = p == 0 ? Complex(x, 0.0f) : Complex(out[u].real(), x);
      }
    }
  }
  fft2d(spectrum, false);
}

void GroundVisualOdometry::peak(const Grid& g, bool imag, double* du, double* dv,
                                double* strength) const noexcept {
  const auto at = [&](int u, int v) {
    const Complex& c = g[static_cast<std::size_t>(((v + kN) % kN) * kN + (u + kN) % kN)];
    return static_cast<double>(imag ? c.imag() : c.real());
  };
  int bu = 0, bv = 0;
  double best = -1e300;
  for (int v = 0; v < kN; ++v)
    for (int u = 0; u < kN; ++u) {
      const double x = at(u, v);
      if (x > best) {
        best = x;
        bu = u;
        bv = v;
      }
    }
  const double c = best / (static_cast<double>(kN) * kN);  // the inverse FFT is unscaled
  *du = bu >= kN / 2 ? bu - kN : bu;
  *dv = bv >= kN / 2 ? bv - kN : bv;
  *strength = c;
}

void GroundVisualOdometry::crossPower(const Grid& previous, const Grid& current, int band,
                                      bool pack) noexcept {
  // Unpack the two real patches' spectra from the packed one (P(k) = (Z(k) + conj Z(-k)) / 2,
  // Q(k) = (Z(k) - conj Z(-k)) / 2i) and form both normalised cross-power spectra
  // conj(previous) * current, for |f| < band; packed again as C_P + i C_Q (pack), one inverse
  // FFT gives both (real) correlation surfaces, in the real and the imaginary part.
  const auto unpack = [](const Grid& z, int k, int kneg, Complex* p, Complex* q) {
    const Complex a = z[static_cast<std::size_t>(k)];
    const Complex b = std::conj(z[static_cast<std::size_t>(kneg)]);
    *p = Complex(0.5f * (a.real() + b.real()), 0.5f * (a.imag() + b.imag()));
    // (a - b) / 2i = (im(a - b) - i re(a - b)) / 2
    *q = Complex(0.5f * (a.imag() - b.imag()), -0.5f * (a.real() - b.real()));
  };
  const auto normalised = [](Complex prev, Complex cur) {
    const float re = prev.real() * cur.real() + prev.imag() * cur.imag();
    const float im = prev.real() * cur.imag() - prev.imag() * cur.real();
    const float mag = std::sqrt(re * re + im * im);
    return mag > 1e-12f ? Complex(re / mag, im / mag) : Complex(0.0f, 0.0f);
  };
  const auto index = [](int f) { return f < 0 ? f + kN : f; };
  const int lo = std::max(-kN / 2, -band), hi = std::min(kN / 2 - 1, band);
  for (int fv = lo; fv <= hi; ++fv) {
    const int v = index(fv), vn = (kN - v) % kN;
    for (int fu = lo; fu <= hi; ++fu) {
      const int u = index(fu), un = (kN - u) % kN;
      const int k = v * kN + u, kneg = vn * kN + un;
      Complex p0, q0, p1, q1;
      unpack(previous, k, kneg, &p0, &q0);
      unpack(current, k, kneg, &p1, &q1);
      const Complex cp = normalised(p0, p1);
      const Complex cq = normalised(q0, q1);
      cross_[0][static_cast<std::size_t>(k)] = cp;
      cross_[1][static_cast<std::size_t>(k)] = cq;
      if (pack)
        work_[static_cast<std::size_t>(k)] = Complex(cp.real() - cq.imag(), cp.imag() + cq.real());
    }
  }
}

void GroundVisualOdometry::phaseSlope(const Grid& c, double* du, double* dv) const noexcept {
  // C(k) = exp(-2 pi i k.d / N) for a shift d: the product of neighbouring frequencies
  // C(k + e) conj C(k) = exp(-2 pi i d_e / N) for every k; summing over the low-pass band
  // (|f| <= N/4, where the texture dominates the noise) averages the noise out.
  constexpr int kBand = kN / 4;
  const auto index = [](int f) { return f < 0 ? f + kN : f; };
  double su_re = 0.0, su_im = 0.0, sv_re = 0.0, sv_im = 0.0;
  for (int fv = -kBand; fv <= kBand; ++fv)
    for (int fu = -kBand; fu <= kBand; ++fu) {
      const Complex ca = c[static_cast<std::size_t>(index(fv) * kN + index(fu))];
      const double ar = static_cast<double>(ca.real()), ai = static_cast<double>(ca.imag());
      if (fu < kBand) {
        const Complex b = c[static_cast<std::size_t>(index(fv) * kN + index(fu + 1))];
        const double br = static_cast<double>(b.real()), bi = static_cast<double>(b.imag());
        su_re += br * ar + bi * ai;
        su_im += bi * ar - br * ai;
      }
      if (fv < kBand) {
        const Complex b = c[static_cast<std::size_t>(index(fv + 1) * kN + index(fu))];
        const double br = static_cast<double>(b.real()), bi = static_cast<double>(b.imag());
        sv_re += br * ar + bi * ai;
        sv_im += bi * ar - br * ai;
      }
    }
  *du = -std::atan2(su_im, su_re) * kN / (2.0 * kPi);
  *dv = -std::atan2(sv_im, sv_re) * kN / (2.0 * kPi);
}

GroundVoEstimate GroundVisualOdometry::finish(GroundVoEstimate e, std::int64_t stamp_ns) noexcept {
  // A frame rejected for its content (texture, peak, shift, rigidity) does not become the
  // reference: the next frame is compared with the last good one (the motion over the rejected
  // interval is then not lost), until that is older than max_dt_s (kGap, restart).
  const bool keep_reference = e.verdict == GroundVoVerdict::kTextureless ||
                              e.verdict == GroundVoVerdict::kWeakPeak ||
                              e.verdict == GroundVoVerdict::kTooFast ||
                              e.verdict == GroundVoVerdict::kInconsistent;
  if (!keep_reference) {
    previous_.swap(current_);
    has_previous_ = true;
    previous_stamp_ns_ = stamp_ns;
  }
  if (e.ok()) {
    last_dt_s_ = e.dt_s;
    last_rate_px_s_ = e.max_shift_px / e.dt_s;
  } else if (!keep_reference) {
    last_rate_px_s_ = -1.0;  // a restart: the motion before it says nothing about the next one
  }
  ++counts_[static_cast<std::size_t>(e.verdict)];
  return e;
}

GroundVoEstimate GroundVisualOdometry::update(GrayView image, std::int64_t stamp_ns) noexcept {
  GroundVoEstimate e;
  e.velocity.stamp_ns = stamp_ns;
  const GroundCameraModel& m = config_.camera;
  if (!configured_ || !checkImage(image).isOk() || image.width != m.width ||
      image.height != m.height || (has_previous_ && stamp_ns <= previous_stamp_ns_)) {
    e.verdict = GroundVoVerdict::kBadFrame;
    ++counts_[static_cast<std::size_t>(e.verdict)];
    return e;  // the previous frame stays the reference
  }
  constexpr int kNoOffset[2] = {0, 0};
  transformPatches(image, kNoOffset, kNoOffset, &current_, &e.min_texture_gray);
  if (!has_previous_) {
    e.verdict = GroundVoVerdict::kFirstFrame;
    return finish(e, stamp_ns);
  }
  e.dt_s = static_cast<double>(stamp_ns - previous_stamp_ns_) * 1e-9;
  e.after_drop = last_dt_s_ > 0.0 && e.dt_s > config_.drop_factor * last_dt_s_;
  if (e.after_drop) ++dropped_;
  // The farthest the ground can have moved (bounded acceleration from the last shift rate):
  // at kN - max_shift_px it may alias into the accepted range, so the interval restarts.
  const double accel_px_s2 = config_.max_accel_mps2 * 0.5 * (m.fx_px + m.fy_px) / m.height_m;
  const double reach_px =
      last_rate_px_s_ >= 0.0 ? (last_rate_px_s_ + 0.5 * accel_px_s2 * e.dt_s) * e.dt_s : 0.0;
  if (e.dt_s > config_.max_dt_s || reach_px >= kN - config_.max_shift_px) {
    e.verdict = GroundVoVerdict::kGap;
    return finish(e, stamp_ns);
  }
  if (e.min_texture_gray < config_.min_texture_gray) {
    e.verdict = GroundVoVerdict::kTextureless;
    return finish(e, stamp_ns);
  }
  // Stage 1: phase correlation of the patches at the same place in both frames -> the integer
  // shift (robust: the highest peak) and the quality figure (its height).
  crossPower(previous_, current_, kN / 2, true);
  fft2d(&work_, true);
  double du[2], dv[2], strength[2];
  peak(work_, false, &du[0], &dv[0], &strength[0]);
  peak(work_, true, &du[1], &dv[1], &strength[1]);
  e.min_peak = std::fmin(strength[0], strength[1]);
  // Stage 2: the current frame's patches again, resampled where stage 1 (then the previous
  // refinement) puts them, rotated by the image rotation the two shifts imply: the residual is
  // then well below a pixel and nearly a pure shift, where the phase slope is unbiased. Without
  // it the Hann window, which does not move with the texture, pulls the slope toward zero (-3 %
  // at 2 px on the test textures), and a turn's rotation inside the patches adds ~0.1 px noise.
  const double baseline_px = patch_u0_[1] - patch_u0_[0];
  for (int it = 0; it < kRefinements; ++it) {
    // The centres move by whole pixels only: a sub-pixel resampling shift would low-pass the
    // patch with a phase error of its own (bilinear interpolation), biasing the slope.
    const double alpha = (dv[1] - dv[0]) / baseline_px;
    const double iu[2] = {std::round(du[0]), std::round(du[1])};
    const double iv[2] = {std::round(dv[0]), std::round(dv[1])};
    warpPatches(image, iu, iv, alpha, &work_);
    crossPower(previous_, work_, kN / 4 + 1, false);
    for (int p = 0; p < 2; ++p) {
      double fu = 0.0, fv = 0.0;
      phaseSlope(cross_[static_cast<std::size_t>(p)], &fu, &fv);
      // A residual above a pixel means the slope is ambiguous: the previous value is kept.
      if (std::fabs(fu) <= 1.0 && std::fabs(fv) <= 1.0) {
        du[p] = iu[p] + fu;
        dv[p] = iv[p] + fv;
      }
    }
  }
  e.max_shift_px = std::fmax(std::hypot(du[0], dv[0]), std::hypot(du[1], dv[1]));
  if (e.min_peak < config_.min_peak) {
    e.verdict = GroundVoVerdict::kWeakPeak;
    return finish(e, stamp_ns);
  }
  if (e.max_shift_px > config_.max_shift_px) {
    e.verdict = GroundVoVerdict::kTooFast;
    return finish(e, stamp_ns);
  }
  // Image point -> ground point in {R} at the nominal height (see the header's frames).
  const double h = m.height_m;
  const auto ground = [&](double u, double v) {
    const Vec2 q{-(v - m.cy_px) * h / m.fy_px, -(u - m.cx_px) * h / m.fx_px};
    const Vec2 r = rotate(q, m.yaw_rad);
    return Vec2{m.x_m + r.x, m.y_m + r.y};
  };
  Vec2 g[2], gc[2];
  for (int p = 0; p < 2; ++p) {
    const double u = patch_u0_[static_cast<std::size_t>(p)] + 0.5 * (kN - 1);
    const double v = patch_v0_ + 0.5 * (kN - 1);
    g[p] = ground(u, v);
    gc[p] = ground(u + du[p], v + dv[p]);
  }
  const Vec2 a = g[1] - g[0], b = gc[1] - gc[0];
  const double la = std::hypot(a.x, a.y), lb = std::hypot(b.x, b.y);
  e.rigidity_error_px = std::fabs(la - lb) * m.fx_px / h;
  if (e.rigidity_error_px > config_.max_rigidity_error_px) {
    e.verdict = GroundVoVerdict::kInconsistent;
    return finish(e, stamp_ns);
  }
  // a = R(phi) b; then t = g_k - R(phi) g'_k, averaged over both patches.
  const double phi_rigid = std::atan2(b.x * a.y - b.y * a.x, b.x * a.x + b.y * a.y);
  const auto translation = [&](double phi) {
    Vec2 t;
    for (int p = 0; p < 2; ++p) {
      const Vec2 back = rotate(gc[p], phi);
      t.x += 0.5 * (g[p].x - back.x);
      t.y += 0.5 * (g[p].y - back.y);
    }
    return t;
  };
  const Vec2 t_rigid = translation(phi_rigid);
  e.lateral_mps = t_rigid.y / e.dt_s;
  double phi = phi_rigid;
  if (config_.no_sideslip) {
    // No sideslip: the robot's own lateral motion is zero, so the rigid fit's t_y is the error
    // of its rotation times the lever arm of the patches' midpoint (dt_y / dphi = -x of the
    // midpoint): phi_ns = phi + t_y / x. Fused with the rigid rotation by inverse variances
    // (the patches' baseline la vs the lever arm: sigma ~ sqrt(2) s / la and s / (sqrt(2) x)).
    const double mid_x = 0.5 * (g[0].x + g[1].x);
    if (std::fabs(mid_x) > 1e-3) {
      const double phi_ns = phi_rigid + t_rigid.y / mid_x;
      const double w_rigid = la * la / 2.0, w_ns = 2.0 * mid_x * mid_x;
      phi = (w_rigid * phi_rigid + w_ns * phi_ns) / (w_rigid + w_ns);
    }
  }
  const Vec2 t = translation(phi);
  e.velocity.v_mps = t.x / e.dt_s;
  e.velocity.omega_radps = phi / e.dt_s;
  // Uncertainty: the scale error of the height bumps, plus the sub-pixel noise (grows as the
  // peak weakens); the rotation's lever arm is the patches' distance on the ground.
  const double f = 0.5 * (m.fx_px + m.fy_px);
  const double sigma_px = config_.pixel_sigma_px / std::fmax(e.min_peak, 1e-3);
  const double sigma_shift_m = sigma_px * h / f;
  const double rel_h = config_.height_sigma_m / h;
  e.v_sigma_mps = std::sqrt(e.velocity.v_mps * e.velocity.v_mps * rel_h * rel_h +
                            0.5 * sigma_shift_m * sigma_shift_m / (e.dt_s * e.dt_s));
  e.omega_sigma_radps = std::sqrt(2.0) * sigma_shift_m / (la * e.dt_s);
  e.verdict = GroundVoVerdict::kOk;
  return finish(e, stamp_ns);
}

}  // namespace signloc::odometry
