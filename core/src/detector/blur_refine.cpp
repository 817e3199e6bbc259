#include "signloc/detector/blur_refine.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace signloc {

namespace {

constexpr int kParams = 9;        // p0..p3 (u, v), L
constexpr int kUnknowns = 11;     // + gain, offset
constexpr int kMaxCols = 160;     // ROI columns
constexpr int kMaxFine = 512;     // fine samples along a row
constexpr float kFineStepPx = 0.5f;

using Params = Eigen::Matrix<float, kParams, 1>;
using Mat3 = Eigen::Matrix3d;

// H taking the unit box (s, t) (s along p0 -> p1, t along p0 -> p2) to the quad, inverted.
bool inverseHomography(const Params& p, Mat3& inv) noexcept {
  // Unit square to quad (Heckbert): corners (0,0) p0, (1,0) p1, (1,1) p3, (0,1) p2.
  const Eigen::Matrix<double, kParams, 1> pd = p.cast<double>();
  const double x0 = pd[0], y0 = pd[1], x1 = pd[2], y1 = pd[3], x2 = pd[6], y2 = pd[7], x3 = pd[4],
               y3 = pd[5];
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

float sampleTemplate(const BlurRefineTemplate& t, float s, float tt) noexcept {
  constexpr int n = BlurRefineTemplate::kSide;
  constexpr float half = 0.5f * (n - 1);
  const float x = (s - 0.5f) * t.width_cells + half;
  const float y = (tt - 0.5f) * t.height_cells + half;
  if (!(x >= 0.0f && y >= 0.0f && x < n - 1 && y < n - 1)) return t.gray[0];
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float ax = x - static_cast<float>(ix), ay = y - static_cast<float>(iy);
  const float* r0 = t.gray.data() + static_cast<std::size_t>(iy) * n + ix;
  const float* r1 = r0 + n;
  return (1.0f - ay) * ((1.0f - ax) * r0[0] + ax * r0[1]) + ay * ((1.0f - ax) * r1[0] + ax * r1[1]);
}

struct Roi {
  int u0 = 0, u1 = 0, v0 = 0, v1 = 0, row_step = 1;
  float fine_u0 = 0.0f;  // first fine sample's u
  int fine_n = 0;
  float max_smear_px = 0.0f;
};

// The model's row v (without gain / offset) at params p into m[0 .. u1 - u0].
bool modelRow(const BlurRefineTemplate& t, const Roi& roi, const Params& p, const Mat3& inv,
              int v, float* m) noexcept {
  std::array<float, kMaxFine + 1> cum;  // integral from fine_u0 to each fine sample
  cum[0] = 0.0f;
  const Eigen::Vector3f step = (inv.col(0) * static_cast<double>(kFineStepPx)).cast<float>();
  const Eigen::Vector3d q0 = inv * Eigen::Vector3d(static_cast<double>(roi.fine_u0), static_cast<double>(v), 1.0);
  Eigen::Vector3f q = q0.cast<float>();
  float prev = 0.0f;
  for (int k = 0; k < roi.fine_n; ++k) {
    if (!(std::fabs(q.z()) > 1e-6f)) return false;
    const float w = 1.0f / q.z();
    const float s = sampleTemplate(t, q.x() * w, q.y() * w);
    if (k > 0) cum[static_cast<std::size_t>(k)] = cum[static_cast<std::size_t>(k) - 1] +
                                                  0.5f * kFineStepPx * (prev + s);
    prev = s;
    q += step;
  }
  auto at = [&](float u) {  // the integral up to u, linear between fine samples
    float x = (u - roi.fine_u0) / kFineStepPx;
    x = std::min(std::max(x, 0.0f), static_cast<float>(roi.fine_n - 1) - 1e-3f);
    const int i = static_cast<int>(x);
    const float a = x - static_cast<float>(i);
    return cum[static_cast<std::size_t>(i)] +
           a * (cum[static_cast<std::size_t>(i) + 1] - cum[static_cast<std::size_t>(i)]);
  };
  const float len = std::max(p[8], 0.25f);
  for (int u = roi.u0; u <= roi.u1; ++u) {
    const float uf = static_cast<float>(u);
    m[u - roi.u0] = (at(uf + 0.5f * len) - at(uf - 0.5f * len)) / len;
  }
  return true;
}

// Sum of squared residuals of gain * model + offset against the image over the ROI.
bool cost(const GrayView& image, const BlurRefineTemplate& t, const Roi& roi, const Params& p,
          float gain, float offset, double& out) noexcept {
  Mat3 inv;
  if (!inverseHomography(p, inv)) return false;
  std::array<float, kMaxCols> m;
  out = 0.0;
  for (int v = roi.v0; v <= roi.v1; v += roi.row_step) {
    if (!modelRow(t, roi, p, inv, v, m.data())) return false;
    const std::uint8_t* row = image.row(v);
    for (int u = roi.u0; u <= roi.u1; ++u) {
      const double r = static_cast<double>(gain * m[u - roi.u0] + offset - static_cast<float>(row[u]));
      out += r * r;
    }
  }
  return true;
}

using Normal = Eigen::Matrix<double, kUnknowns, kUnknowns>;
using Unknowns = Eigen::Matrix<double, kUnknowns, 1>;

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
  if (!(step_px > 0.0f && step_px <= 1.0f))
    return Status(StatusCode::kInvalidArgument, "blur_refine.step_px must be in (0, 1]");
  if (!(min_r2 >= 0.0f && min_r2 <= 1.0f))
    return Status(StatusCode::kInvalidArgument, "blur_refine.min_r2 must be in [0, 1]");
  if (!(max_corner_move_per_height > 0.0f) || !std::isfinite(max_corner_move_per_height))
    return Status(StatusCode::kInvalidArgument,
                  "blur_refine.max_corner_move_per_height must be positive");
  if (!(min_seed_smear_px >= 0.0f) || !(min_seed_smear_ratio >= 1.0f) || !(min_smear_px >= 0.0f) ||
      !std::isfinite(min_seed_smear_px + min_seed_smear_ratio + min_smear_px))
    return Status(StatusCode::kInvalidArgument,
                  "blur_refine.min_seed_smear_px / min_smear_px must be >= 0, "
                  "min_seed_smear_ratio >= 1");
  if (max_rows < 4 || max_rows > 256)
    return Status(StatusCode::kInvalidArgument, "blur_refine.max_rows must be in [4, 256]");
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

Status refineQuadUnderBlur(const GrayView& image, const BlurRefineTemplate& tmpl,
                           const Quad& start, float smear_px, const BlurRefineConfig& config,
                           BlurRefineResult& out) noexcept {
  out = BlurRefineResult{};
  out.corners = start;
  out.smear_px = smear_px;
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
  roi.row_step = (rows + config.max_rows - 1) / config.max_rows;
  roi.fine_u0 = static_cast<float>(roi.u0) - 0.5f * roi.max_smear_px - 1.0f;
  roi.fine_n = static_cast<int>(std::ceil((static_cast<float>(cols) + roi.max_smear_px + 2.0f) /
                                          kFineStepPx)) + 2;
  if (roi.fine_n > kMaxFine)
    return Status(StatusCode::kNotFound, "blur refinement: smear too long for the row buffer");

  // Gain and offset from the start's model (least squares), and the ROI's variance.
  std::array<float, kMaxCols> m0;
  std::array<std::array<float, kMaxCols>, kParams> mp;
  double sst = 0.0;
  int npx = 0;
  {
    Mat3 inv;
    if (!inverseHomography(p, inv)) return Status(StatusCode::kNotFound, "blur refinement: quad");
    double sm = 0, smm = 0, si = 0, sii = 0, smi = 0;
    for (int v = roi.v0; v <= roi.v1; v += roi.row_step) {
      if (!modelRow(tmpl, roi, p, inv, v, m0.data()))
        return Status(StatusCode::kNotFound, "blur refinement: quad");
      const std::uint8_t* row = image.row(v);
      for (int u = roi.u0; u <= roi.u1; ++u) {
        const double m = static_cast<double>(m0[u - roi.u0]), i = row[u];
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
    double c = 0.0;
    if (!cost(image, tmpl, roi, p, a, b, c)) return Status(StatusCode::kNotFound, "blur refinement");
    float lambda = 1e-3f;
    for (int it = 0; it < config.max_iterations; ++it) {
      out.iterations = it + 1;
      // Jacobian by forward differences on the 9 geometric parameters.
      Eigen::Matrix<double, kUnknowns, kUnknowns> jtj = Eigen::Matrix<double, kUnknowns, kUnknowns>::Zero();
      Eigen::Matrix<double, kUnknowns, 1> jtr = Eigen::Matrix<double, kUnknowns, 1>::Zero();
      Mat3 inv0;
      std::array<Mat3, kParams> invp;
      if (!inverseHomography(p, inv0)) break;
      bool ok = true;
      for (int k = 0; k < kParams && ok; ++k) {
        Params q = p;
        q[k] += config.step_px;
        ok = inverseHomography(q, invp[static_cast<std::size_t>(k)]);
      }
      if (!ok) break;
      for (int v = roi.v0; v <= roi.v1 && ok; v += roi.row_step) {
        ok = modelRow(tmpl, roi, p, inv0, v, m0.data());
        for (int k = 0; k < kParams && ok; ++k) {
          Params q = p;
          q[k] += config.step_px;
          ok = modelRow(tmpl, roi, q, invp[static_cast<std::size_t>(k)], v,
                        mp[static_cast<std::size_t>(k)].data());
        }
        const std::uint8_t* row = image.row(v);
        for (int u = roi.u0; u <= roi.u1 && ok; ++u) {
          const int j = u - roi.u0;
          Eigen::Matrix<double, kUnknowns, 1> g;
          for (int k = 0; k < kParams; ++k)
            g[k] = static_cast<double>(a * (mp[static_cast<std::size_t>(k)][j] - m0[j]) / config.step_px);
          g[9] = static_cast<double>(m0[j]);
          g[10] = 1.0;
          const double r = static_cast<double>(a * m0[j] + b) - static_cast<double>(row[u]);
          jtj.noalias() += g * g.transpose();
          jtr += g * r;
        }
      }
      if (!ok) break;
      bool improved = false;
      for (int tries = 0; tries < 4 && !improved; ++tries) {
        Eigen::Matrix<double, kUnknowns, kUnknowns> lhs = jtj;
        for (int k = 0; k < kUnknowns; ++k) lhs(k, k) += static_cast<double>(lambda) * (jtj(k, k) + 1e-9);
        Unknowns d;
        if (!solveSpd(lhs, -jtr, d) || !d.allFinite()) break;
        Params q = p;
        for (int k = 0; k < kParams; ++k) q[k] += static_cast<float>(d[k]);
        q[8] = std::min(std::max(q[8], 0.25f), roi.max_smear_px);
        const float qa = a + static_cast<float>(d[9]), qb = b + static_cast<float>(d[10]);
        double qc = 0.0;
        if (cost(image, tmpl, roi, q, qa, qb, qc) && qc < c) {
          const double max_step = d.head<kParams>().cwiseAbs().maxCoeff();
          p = q, a = qa, b = qb, c = qc;
          lambda = std::max(lambda * 0.3f, 1e-6f);
          improved = true;
          if (max_step < 0.01) it = config.max_iterations;  // converged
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
  const float e_height = 0.5f * ((start[0] - start[2]).norm() + (start[1] - start[3]).norm());
  float move = 0.0f;
  for (std::size_t k = 0; k < 4; ++k) move = std::max(move, (out.corners[k] - start[k]).norm());
  out.kept = out.r2 >= config.min_r2 && move <= config.max_corner_move_per_height * e_height;
  return Status::ok();
}

}  // namespace signloc
