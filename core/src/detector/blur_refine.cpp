#include "signloc/detector/blur_refine.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace signloc {

namespace {

constexpr int kCorners = BlurRefineWorkspace::kCorners;
constexpr int kParams = kCorners + 1;  // p0..p3 (u, v), L
constexpr int kUnknowns = kParams + 2; // + gain, offset
constexpr int kMaxCols = BlurRefineWorkspace::kMaxCols;
constexpr int kMaxFine = BlurRefineWorkspace::kMaxFine;
constexpr float kFineStepPx = 0.5f;

using Params = Eigen::Matrix<float, kParams, 1>;
using Mat3 = Eigen::Matrix3d;

// H taking the unit box (s, t) (s along p0 -> p1, t along p0 -> p2) to the quad c (p0..p3 as
// (u, v)), inverted.
bool inverseHomography(const double* c, Mat3& inv) noexcept {
  // Unit square to quad (Heckbert): corners (0,0) p0, (1,0) p1, (1,1) p3, (0,1) p2.
  const double x0 = c[0], y0 = c[1], x1 = c[2], y1 = c[3], x2 = c[6], y2 = c[7], x3 = c[4],
               y3 = c[5];
  const double dx1 = x1 - x2, dx2 = x3 - x2, dx3 = x0 - x1 + x2 - x3;
  const double dy1 = y1 - y2, dy2 = y3 - y2, dy3 = y0 - y1 + y2 - y3;
  const double den = dx1 * dy2 - dx2 * dy1;
  if (!(std::fabs(den) > 1e-9)) return false;
  const double g = (dx3 * dy2 - dx2 * dy3) / den, h = (dx1 * dy3 - dx3 * dy1) / den;
  Mat3 m;
  m << x1 - x0 + g * x1, x3 - x0 + h * x3, x0, y1 - y0 + g * y1, y3 - y0 + h * y3, y0, g, h, 1.0;
  const double det = m.determinant();
  if (!(std::fabs(det) > 1e-12)) return false;
  inv = m.inverse();
  return true;
}

bool inverseHomography(const Params& p, Mat3& inv) noexcept {
  std::array<double, kCorners> c;
  for (int k = 0; k < kCorners; ++k) c[static_cast<std::size_t>(k)] = static_cast<double>(p[k]);
  return inverseHomography(c.data(), inv);
}

// H^-1 and its derivative by each corner coordinate (central differences in double: H^-1 is
// smooth in the corners; a 1e-3 px step leaves ~1e-7 of relative error).
bool inverseHomographyDerivatives(const Params& p, Mat3& inv,
                                  std::array<Mat3, kCorners>& dinv) noexcept {
  std::array<double, kCorners> c;
  for (int k = 0; k < kCorners; ++k) c[static_cast<std::size_t>(k)] = static_cast<double>(p[k]);
  if (!inverseHomography(c.data(), inv)) return false;
  constexpr double h = 1e-3;
  for (std::size_t k = 0; k < static_cast<std::size_t>(kCorners); ++k) {
    Mat3 plus, minus;
    const double ck = c[k];
    c[k] = ck + h;
    const bool ok = inverseHomography(c.data(), plus);
    c[k] = ck - h;
    const bool ok2 = inverseHomography(c.data(), minus);
    c[k] = ck;
    if (!ok || !ok2) return false;
    dinv[k] = (plus - minus) / (2.0 * h);
  }
  return true;
}

// T at (s, t) in the E's unit box, bilinear between cells; with `grad`, its derivatives by s and
// t (0 beyond the grid, where T is the constant ring gray).
float sampleTemplate(const BlurRefineTemplate& t, float s, float tt, float* grad) noexcept {
  constexpr int n = BlurRefineTemplate::kSide;
  constexpr float half = 0.5f * (n - 1);
  const float x = (s - 0.5f) * t.width_cells + half;
  const float y = (tt - 0.5f) * t.height_cells + half;
  if (!(x >= 0.0f && y >= 0.0f && x < n - 1 && y < n - 1)) {
    if (grad != nullptr) grad[0] = grad[1] = 0.0f;
    return t.gray[0];
  }
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float ax = x - static_cast<float>(ix), ay = y - static_cast<float>(iy);
  const float* r0 = t.gray.data() + static_cast<std::size_t>(iy) * n + ix;
  const float* r1 = r0 + n;
  const float top = (1.0f - ax) * r0[0] + ax * r0[1], bottom = (1.0f - ax) * r1[0] + ax * r1[1];
  if (grad != nullptr) {
    grad[0] = t.width_cells * ((1.0f - ay) * (r0[1] - r0[0]) + ay * (r1[1] - r1[0]));
    grad[1] = t.height_cells * (bottom - top);
  }
  return (1.0f - ay) * top + ay * bottom;
}

struct Roi {
  int u0 = 0, u1 = 0, v0 = 0, v1 = 0;
  float fine_u0 = 0.0f;  // first fine sample's u
  int fine_n = 0;
  float max_smear_px = 0.0f;
};

// The model's row v (without gain / offset) at params p into work.model[0 .. u1 - u0]; with
// `dinv` (dH^-1 / d corner) also its derivatives by the 8 corner coordinates and L into
// work.dmodel. The row's integral C(u) is the trapezoid sum over fine samples kFineStepPx apart,
// linear between them; M(u) = (C(u + L/2) - C(u - L/2)) / L, so
//   dM/dL = ((C'(u + L/2) + C'(u - L/2)) / 2 - M) / L,
// C' the slope of the piece the end lies on; d/d corner integrates T's gradient times
// d(s, t)/d corner = w (dq_xy - (s, t) dq_z), q = H^-1 (u, v, 1), w = 1 / q_z,
// dq = dH^-1 (u, v, 1).
bool modelRow(const BlurRefineTemplate& t, const Roi& roi, const Params& p, const Mat3& inv,
              const std::array<Mat3, kCorners>* dinv, int v, BlurRefineWorkspace& work) noexcept {
  // One value per corner coordinate: fixed-size Eigen arrays, so each line below is 2 SSE / NEON
  // operations for the 8.
  using Lanes = Eigen::Array<float, kCorners, 1>;
  using LanesMap = Eigen::Map<Lanes, Eigen::Unaligned>;
  // Fine samples k_begin .. k_end - 1: those the box at this L reaches (of the ROI's range,
  // laid out for the largest L).
  const float len = std::max(p[8], 0.25f), inv_len = 1.0f / len;
  const int k_begin = std::max(
      0, static_cast<int>(std::floor((static_cast<float>(roi.u0) - 0.5f * len - roi.fine_u0) /
                                     kFineStepPx)) - 1);
  const int k_end = std::min(
      roi.fine_n,
      static_cast<int>(std::ceil((static_cast<float>(roi.u1) + 0.5f * len - roi.fine_u0) /
                                 kFineStepPx)) + 2);
  const Eigen::Vector3d x0(
      static_cast<double>(roi.fine_u0) +
          static_cast<double>(k_begin) * static_cast<double>(kFineStepPx),
      static_cast<double>(v), 1.0);
  const Eigen::Vector3f step = (inv.col(0) * static_cast<double>(kFineStepPx)).cast<float>();
  Eigen::Vector3f q = (inv * x0).cast<float>();
  Lanes dqx, dqy, dqz, sx, sy, sz, dprev = Lanes::Zero();
  if (dinv != nullptr)
    for (int i = 0; i < kCorners; ++i) {
      const Mat3& d = (*dinv)[static_cast<std::size_t>(i)];
      const Eigen::Vector3d d0 = d * x0;
      const Eigen::Vector3d ds = d.col(0) * static_cast<double>(kFineStepPx);
      dqx[i] = static_cast<float>(d0.x()), dqy[i] = static_cast<float>(d0.y()),
      dqz[i] = static_cast<float>(d0.z());
      sx[i] = static_cast<float>(ds.x()), sy[i] = static_cast<float>(ds.y()),
      sz[i] = static_cast<float>(ds.z());
    }
  constexpr float half_step = 0.5f * kFineStepPx;
  float prev = 0.0f;
  Lanes dsum = Lanes::Zero();
  for (int k = k_begin; k < k_end; ++k) {
    const std::size_t ks = static_cast<std::size_t>(k);
    if (!(std::fabs(q.z()) > 1e-6f)) return false;
    const float w = 1.0f / q.z();
    const float s = q.x() * w, tt = q.y() * w;
    float grad[2];
    const float value = sampleTemplate(t, s, tt, dinv != nullptr ? grad : nullptr);
    work.cum[ks] = k > k_begin ? work.cum[ks - 1] + half_step * (prev + value) : 0.0f;
    prev = value;
    q += step;
    if (dinv == nullptr) continue;
    const float g0 = grad[0] * w, g1 = grad[1] * w, g2 = -(grad[0] * s + grad[1] * tt) * w;
    const Lanes d = g0 * dqx + g1 * dqy + g2 * dqz;
    if (k > k_begin) dsum += half_step * (dprev + d);
    LanesMap(work.dcum[ks].data()) = dsum;
    dprev = d;
    dqx += sx, dqy += sy, dqz += sz;
  }
  // The piece holding u: index i (cum[i] .. cum[i + 1]) and the fraction a along it.
  const float first = static_cast<float>(k_begin), last = static_cast<float>(k_end - 1) - 1e-3f;
  auto locate = [&](float u, std::size_t& i, float& a) {
    const float x = std::min(std::max((u - roi.fine_u0) / kFineStepPx, first), last);
    i = static_cast<std::size_t>(x);
    a = x - static_cast<float>(i);
  };
  const bool clamped = p[8] < 0.25f;
  for (int u = roi.u0; u <= roi.u1; ++u) {
    const std::size_t j = static_cast<std::size_t>(u - roi.u0);
    std::size_t ilo, ihi;
    float alo, ahi;
    locate(static_cast<float>(u) - 0.5f * len, ilo, alo);
    locate(static_cast<float>(u) + 0.5f * len, ihi, ahi);
    const float c_hi = work.cum[ihi] + ahi * (work.cum[ihi + 1] - work.cum[ihi]);
    const float c_lo = work.cum[ilo] + alo * (work.cum[ilo + 1] - work.cum[ilo]);
    const float m = (c_hi - c_lo) * inv_len;
    work.model[j] = m;
    if (dinv == nullptr) continue;
    const LanesMap h0(work.dcum[ihi].data()), h1(work.dcum[ihi + 1].data());
    const LanesMap l0(work.dcum[ilo].data()), l1(work.dcum[ilo + 1].data());
    const Lanes dm = ((h0 + ahi * (h1 - h0)) - (l0 + alo * (l1 - l0))) * inv_len;
    for (int i = 0; i < kCorners; ++i) work.dmodel[static_cast<std::size_t>(i)][j] = dm[i];
    const float slope_hi = (work.cum[ihi + 1] - work.cum[ihi]) / kFineStepPx;
    const float slope_lo = (work.cum[ilo + 1] - work.cum[ilo]) / kFineStepPx;
    work.dmodel[static_cast<std::size_t>(kCorners)][j] =
        clamped ? 0.0f : (0.5f * (slope_hi + slope_lo) - m) * inv_len;
  }
  return true;
}

// sum over j < n of x[j] y[j], in 8 float lanes (each holds at most kMaxCols / 8 = 20 terms;
// one vector op per 8 pixels), summed in double; rowSum: of x[j].
double rowDot(const float* x, const float* y, int n) noexcept {
  std::array<float, 8> acc{};
  int j = 0;
  for (; j + 8 <= n; j += 8)
    for (int l = 0; l < 8; ++l) acc[static_cast<std::size_t>(l)] += x[j + l] * y[j + l];
  double sum = 0.0;
  for (; j < n; ++j) sum += static_cast<double>(x[j] * y[j]);
  for (const float a : acc) sum += static_cast<double>(a);
  return sum;
}

double rowSum(const float* x, int n) noexcept {
  std::array<float, 8> acc{};
  int j = 0;
  for (; j + 8 <= n; j += 8)
    for (int l = 0; l < 8; ++l) acc[static_cast<std::size_t>(l)] += x[j + l];
  double sum = 0.0;
  for (; j < n; ++j) sum += static_cast<double>(x[j]);
  for (const float a : acc) sum += static_cast<double>(a);
  return sum;
}

using Normal = Eigen::Matrix<double, kUnknowns, kUnknowns>;
using Unknowns = Eigen::Matrix<double, kUnknowns, 1>;

// Sum of squared residuals of gain * model + offset against the image over the ROI, `cost`; with
// `jtj` / `jtr`, also the normal equations' lower triangle J^T J and J^T r from the model's
// exact derivatives (J's columns: gain dM / d(corners, L), M, 1).
bool evaluate(const GrayView& image, const BlurRefineTemplate& t, const Roi& roi, const Params& p,
              float gain, float offset, BlurRefineWorkspace& work, double& cost, Normal* jtj,
              Unknowns* jtr) noexcept {
  Mat3 inv;
  std::array<Mat3, kCorners> dinv;
  const bool jacobian = jtj != nullptr && jtr != nullptr;
  if (jacobian ? !inverseHomographyDerivatives(p, inv, dinv) : !inverseHomography(p, inv))
    return false;
  if (jacobian) jtj->setZero(), jtr->setZero();
  const int cols = roi.u1 - roi.u0 + 1;
  const double a = static_cast<double>(gain);
  auto column = [&](int k) {
    return k < kParams ? work.dmodel[static_cast<std::size_t>(k)].data() : work.model.data();
  };
  cost = 0.0;
  for (int v = roi.v0; v <= roi.v1; ++v) {
    if (!modelRow(t, roi, p, inv, jacobian ? &dinv : nullptr, v, work)) return false;
    const std::uint8_t* row = image.row(v);
    for (int u = roi.u0; u <= roi.u1; ++u) {
      const std::size_t j = static_cast<std::size_t>(u - roi.u0);
      const float r = gain * work.model[j] + offset - static_cast<float>(row[u]);
      work.residual[j] = r;
      cost += static_cast<double>(r) * static_cast<double>(r);
    }
    if (!jacobian) continue;
    for (int i = 0; i <= kParams; ++i) {
      const double scale_i = i < kParams ? a : 1.0;
      for (int k = 0; k <= i; ++k)
        (*jtj)(i, k) += scale_i * (k < kParams ? a : 1.0) * rowDot(column(i), column(k), cols);
      (*jtj)(kParams + 1, i) += scale_i * rowSum(column(i), cols);
      (*jtr)[i] += scale_i * rowDot(column(i), work.residual.data(), cols);
    }
    (*jtj)(kParams + 1, kParams + 1) += cols;
    (*jtr)[kParams + 1] += rowSum(work.residual.data(), cols);
  }
  return true;
}

// Solves m x = rhs for symmetric positive definite m (the damped normal equations) by Cholesky,
// written out: Eigen's triangular solver at this size keeps a heap fallback (free) in the object
// code, which core_has_no_heap_references forbids. False when a pivot is not positive.
bool solveSpd(Normal m, const Unknowns& rhs, Unknowns& x) noexcept {
  for (int j = 0; j < kUnknowns; ++j) {
    double d = m(j, j);
    for (int k = 0; k < j; ++k) d -= m(j, k) * m(j, k);
    if (!(d > 0.0)) return false;
    const double l = std::sqrt(d);
    m(j, j) = l;
    for (int i = j + 1; i < kUnknowns; ++i) {
      double t = m(i, j);
      for (int k = 0; k < j; ++k) t -= m(i, k) * m(j, k);
      m(i, j) = t / l;
    }
  }
  for (int i = 0; i < kUnknowns; ++i) {  // L y = rhs
    double t = rhs[i];
    for (int k = 0; k < i; ++k) t -= m(i, k) * x[k];
    x[i] = t / m(i, i);
  }
  for (int i = kUnknowns - 1; i >= 0; --i) {  // L^T x = y
    double t = x[i];
    for (int k = i + 1; k < kUnknowns; ++k) t -= m(k, i) * x[k];
    x[i] = t / m(i, i);
  }
  return true;
}

}  // namespace

Status BlurRefineConfig::validate() const noexcept {
  if (max_iterations < 0 || max_iterations > 50)
    return Status(StatusCode::kInvalidArgument, "blur_refine.max_iterations must be in [0, 50]");
  if (!(margin_px >= 0.0f && margin_px <= 16.0f))
    return Status(StatusCode::kInvalidArgument, "blur_refine.margin_px must be in [0, 16]");
  if (!(converged_px > 0.0f && converged_px <= 1.0f))
    return Status(StatusCode::kInvalidArgument, "blur_refine.converged_px must be in (0, 1]");
  if (!(min_r2 >= 0.0f && min_r2 <= 1.0f))
    return Status(StatusCode::kInvalidArgument, "blur_refine.min_r2 must be in [0, 1]");
  if (!(max_corner_move_per_height > 0.0f) || !std::isfinite(max_corner_move_per_height))
    return Status(StatusCode::kInvalidArgument,
                  "blur_refine.max_corner_move_per_height must be positive");
  if (!(ring_first_below_smear_px >= 0.0f) || !std::isfinite(ring_first_below_smear_px))
    return Status(StatusCode::kInvalidArgument,
                  "blur_refine.ring_first_below_smear_px must be finite and >= 0");
  if (!(min_seed_smear_px >= 0.0f) || !(min_seed_smear_ratio >= 1.0f) || !(min_smear_px >= 0.0f) ||
      !std::isfinite(min_seed_smear_px + min_seed_smear_ratio + min_smear_px))
    return Status(StatusCode::kInvalidArgument,
                  "blur_refine.min_seed_smear_px / min_smear_px must be >= 0, "
                  "min_seed_smear_ratio >= 1");
  if (max_rows < 4 || max_rows > BlurRefineWorkspace::kMaxRows)
    return Status(StatusCode::kInvalidArgument, "blur_refine.max_rows must be in [4, 128]");
  return Status::ok();
}

void renderBlurRefineTemplate(const SignSpec& spec, BlurRefineTemplate& out) noexcept {
  constexpr int n = BlurRefineTemplate::kSide, ss = 4;
  constexpr double cell = BlurRefineTemplate::kCellM, half = 0.5 * (n - 1);
  out.paper = grayOf(spec.white);
  out.width_cells = static_cast<float>(spec.e_width_m / cell);
  out.height_cells = static_cast<float>(spec.e_height_m / cell);
  const float outside = grayOf(spec.ring);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double acc = 0.0;
      for (int a = 0; a < ss; ++a)
        for (int b = 0; b < ss; ++b) {
          const double x = cell * (j - half - 0.5 + (b + 0.5) / ss);
          const double y = cell * (half - i + 0.5 - (a + 0.5) / ss);
          const float g = spec.grayAt(x, y);
          acc += static_cast<double>(g >= 0.0f ? g : outside);
        }
      out.gray[static_cast<std::size_t>(i) * n + j] = static_cast<float>(acc / (ss * ss));
    }
}

namespace {

// The fit on every row of `image` around `start` (its pixels), out's corners, L, r2 and
// iterations; refineQuadUnderBlur decides `kept`.
Status fitQuad(const GrayView& image, const BlurRefineTemplate& tmpl, const Quad& start,
               float smear_px, const BlurRefineConfig& config, BlurRefineWorkspace& work,
               BlurRefineResult& out) noexcept {
  Params p;
  for (int k = 0; k < 4; ++k) {
    p[2 * k] = start[static_cast<std::size_t>(k)].x();
    p[2 * k + 1] = start[static_cast<std::size_t>(k)].y();
  }
  p[8] = std::max(smear_px, 0.5f);
  if (!p.allFinite()) return Status(StatusCode::kNotFound, "blur refinement: corners not finite");
  Roi roi;
  roi.max_smear_px = 2.0f * p[8] + 4.0f;
  float umin = p[0], umax = p[0], vmin = p[1], vmax = p[1];
  for (int k = 1; k < 4; ++k) {
    umin = std::min(umin, p[2 * k]);
    umax = std::max(umax, p[2 * k]);
    vmin = std::min(vmin, p[2 * k + 1]);
    vmax = std::max(vmax, p[2 * k + 1]);
  }
  const float reach = 0.5f * p[8] + config.margin_px;
  roi.u0 = std::max(0, static_cast<int>(std::floor(umin - reach)));
  roi.u1 = std::min(image.width - 1, static_cast<int>(std::ceil(umax + reach)));
  roi.v0 = std::max(0, static_cast<int>(std::floor(vmin - config.margin_px)));
  roi.v1 = std::min(image.height - 1, static_cast<int>(std::ceil(vmax + config.margin_px)));
  const int cols = roi.u1 - roi.u0 + 1, rows = roi.v1 - roi.v0 + 1;
  if (cols < 8 || rows < 8 || cols > kMaxCols)
    return Status(StatusCode::kNotFound, "blur refinement: ROI degenerate or too wide");
  roi.fine_u0 = static_cast<float>(roi.u0) - 0.5f * roi.max_smear_px - 1.0f;
  roi.fine_n = static_cast<int>(std::ceil((static_cast<float>(cols) + roi.max_smear_px + 2.0f) /
                                          kFineStepPx)) + 2;
  if (roi.fine_n > kMaxFine)
    return Status(StatusCode::kNotFound, "blur refinement: smear too long for the row buffer");

  // Gain and offset from the start's model (least squares), and the ROI's variance.
  double sst = 0.0;
  int npx = 0;
  {
    Mat3 inv;
    if (!inverseHomography(p, inv)) return Status(StatusCode::kNotFound, "blur refinement: quad");
    double sm = 0, smm = 0, si = 0, sii = 0, smi = 0;
    for (int v = roi.v0; v <= roi.v1; ++v) {
      if (!modelRow(tmpl, roi, p, inv, nullptr, v, work))
        return Status(StatusCode::kNotFound, "blur refinement: quad");
      const std::uint8_t* row = image.row(v);
      for (int u = roi.u0; u <= roi.u1; ++u) {
        const double m = static_cast<double>(work.model[static_cast<std::size_t>(u - roi.u0)]),
                     i = row[u];
        sm += m, smm += m * m, si += i, sii += i * i, smi += m * i;
        ++npx;
      }
    }
    const double n = npx, var_m = smm - sm * sm / n;
    sst = sii - si * si / n;
    if (!(var_m > 1e-6) || !(sst > 1e-6))
      return Status(StatusCode::kNotFound, "blur refinement: flat ROI");
    const double gain = (smi - sm * si / n) / var_m;
    float a = static_cast<float>(gain), b = static_cast<float>((si - gain * sm) / n);
    // Levenberg–Marquardt; each trial point is evaluated with its normal equations, which the
    // next step uses when the trial is kept.
    double c = 0.0;
    Normal jtj;
    Unknowns jtr;
    if (!evaluate(image, tmpl, roi, p, a, b, work, c, &jtj, &jtr))
      return Status(StatusCode::kNotFound, "blur refinement");
    float lambda = 1e-3f;
    Normal trial_jtj;
    Unknowns trial_jtr;
    for (int it = 0; it < config.max_iterations; ++it) {
      out.iterations = it + 1;
      bool improved = false;
      for (int tries = 0; tries < 4 && !improved; ++tries) {
        Normal lhs = jtj;
        for (int k = 0; k < kUnknowns; ++k)
          lhs(k, k) += static_cast<double>(lambda) * (jtj(k, k) + 1e-9);
        Unknowns d;
        if (!solveSpd(lhs, -jtr, d) || !d.allFinite()) break;
        Params q = p;
        for (int k = 0; k < kParams; ++k) q[k] += static_cast<float>(d[k]);
        q[8] = std::min(std::max(q[8], 0.25f), roi.max_smear_px);
        const float qa = a + static_cast<float>(d[9]), qb = b + static_cast<float>(d[10]);
        const double max_step = d.head<kParams>().cwiseAbs().maxCoeff();
        const bool last = max_step < static_cast<double>(config.converged_px);
        double qc = 0.0;
        // The last step's normal equations are not needed.
        if (evaluate(image, tmpl, roi, q, qa, qb, work, qc, last ? nullptr : &trial_jtj,
                     last ? nullptr : &trial_jtr) &&
            qc < c) {
          p = q, a = qa, b = qb, c = qc;
          if (!last) jtj = trial_jtj, jtr = trial_jtr;
          lambda = std::max(lambda * 0.3f, 1e-6f);
          improved = true;
          if (last) it = config.max_iterations;  // converged
        } else {
          lambda *= 10.0f;
        }
      }
      if (!improved) break;
    }
    out.r2 = static_cast<float>(std::max(0.0, 1.0 - c / sst));
  }
  for (int k = 0; k < 4; ++k)
    out.corners[static_cast<std::size_t>(k)] = Eigen::Vector2f(p[2 * k], p[2 * k + 1]);
  out.smear_px = p[8];
  return Status::ok();
}

}  // namespace

Status refineQuadUnderBlur(const GrayView& image, const BlurRefineTemplate& tmpl,
                           const Quad& start, float smear_px, const BlurRefineConfig& config,
                           BlurRefineWorkspace& work, BlurRefineResult& out) noexcept {
  out = BlurRefineResult{};
  out.corners = start;
  out.smear_px = smear_px;
  float umin = start[0].x(), umax = umin, vmin = start[0].y(), vmax = vmin;
  for (const Eigen::Vector2f& c : start) {
    if (!c.allFinite() || !std::isfinite(smear_px))
      return Status(StatusCode::kNotFound, "blur refinement: corners not finite");
    umin = std::min(umin, c.x()), umax = std::max(umax, c.x());
    vmin = std::min(vmin, c.y()), vmax = std::max(vmax, c.y());
  }
  // Taller than max_rows: fitted on k x k box means (each fit pixel k image pixels, k the least
  // that brings the rows within max_rows). Skipping rows instead leaves the E's horizontal edges
  // free to move within the skipped rows (0.36 px at k = 2).
  const int rows = static_cast<int>(std::ceil(vmax - vmin + 2.0f * config.margin_px)) + 1;
  const int k = std::max(1, (rows + config.max_rows - 1) / config.max_rows);
  Status status;
  if (k == 1) {
    status = fitQuad(image, tmpl, start, smear_px, config, work, out);
  } else {
    const float reach = static_cast<float>(k) * (config.margin_px + 1.0f) +
                        0.5f * std::max(smear_px, 0.5f);
    const int u0 = std::max(0, static_cast<int>(std::floor(umin - 2.0f * reach)));
    const int v0 = std::max(0, static_cast<int>(std::floor(vmin - reach)));
    const int u1 = std::min(image.width - 1, static_cast<int>(std::ceil(umax + 2.0f * reach)));
    const int v1 = std::min(image.height - 1, static_cast<int>(std::ceil(vmax + reach)));
    const int w = (u1 - u0 + 1) / k, h = (v1 - v0 + 1) / k;
    if (w < 8 || h < 8 || w > BlurRefineWorkspace::kMaxCols ||
        static_cast<std::size_t>(w) * static_cast<std::size_t>(h) > work.coarse.size())
      return Status(StatusCode::kNotFound, "blur refinement: ROI degenerate or too large");
    const int area = k * k;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        int sum = 0;
        for (int dv = 0; dv < k; ++dv) {
          const std::uint8_t* row = image.row(v0 + y * k + dv) + u0 + x * k;
          for (int du = 0; du < k; ++du) sum += row[du];
        }
        work.coarse[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) +
                    static_cast<std::size_t>(x)] =
            static_cast<std::uint8_t>((sum + area / 2) / area);
      }
    // Fit pixel (x, y) is the mean over image pixels u0 + k x .. u0 + k x + k - 1: centred at
    // u0 + k x + (k - 1) / 2.
    const float fk = static_cast<float>(k), centre = 0.5f * (fk - 1.0f);
    const Eigen::Vector2f origin(static_cast<float>(u0) + centre, static_cast<float>(v0) + centre);
    Quad coarse_start;
    for (std::size_t i = 0; i < 4; ++i) coarse_start[i] = (start[i] - origin) / fk;
    status = fitQuad(GrayView(work.coarse.data(), w, h), tmpl, coarse_start, smear_px / fk, config,
                     work, out);
    for (std::size_t i = 0; i < 4; ++i) out.corners[i] = origin + fk * out.corners[i];
    out.smear_px *= fk;
  }
  if (!status) {
    out.corners = start;
    out.smear_px = smear_px;
    return status;
  }
  const float e_height = 0.5f * ((start[0] - start[2]).norm() + (start[1] - start[3]).norm());
  float move = 0.0f;
  for (std::size_t i = 0; i < 4; ++i) move = std::max(move, (out.corners[i] - start[i]).norm());
  out.kept = out.r2 >= config.min_r2 && move <= config.max_corner_move_per_height * e_height;
  return Status::ok();
}

}  // namespace signloc
