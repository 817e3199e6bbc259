#include "signloc/detector/sign_pose.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "signloc/geometry/p3p.hpp"
#include "signloc/math/deterministic_math.hpp"

namespace signloc {

namespace {

// Gauss-Newton on the reprojection error of all four corners (normalised undistorted image
// coordinates m_k = bearing_k.xy / bearing_k.z), starting from one P3P solution. Why: P3P uses
// three corners exactly, so their noise goes into the pose with no averaging, and it is singular
// where the camera is on the "danger cylinder" (the cylinder through p0, p1, p2 perpendicular to
// the sign: for the E's right triangle, radius 0.144 m about the midpoint of p1p2, e.g. 1.1 m
// away and 8 deg off frontal), where a 0.1 px corner error moved the P3P rotation by 20 deg.
// The fourth corner removes that singularity and averages the corner noise (docs/detector.md).
// Each P3P solution is refined in its own basin, so the set of hypotheses is kept.
// Pose update X_cam = exp([w]x) R X + t + dt; at most kMaxIterations steps; a step is kept only
// if it lowers the squared error. Returns false (pose unchanged) when nothing improved.
bool refinePoseOnFourCorners(const std::array<Eigen::Vector3d, 4>& X,
                             const std::array<Eigen::Vector2d, 4>& m, Eigen::Matrix3d& R,
                             Eigen::Vector3d& t) noexcept {
  constexpr int kMaxIterations = 6;
  auto cost = [&](const Eigen::Matrix3d& Rc, const Eigen::Vector3d& tc, bool& valid) {
    double c = 0.0;
    valid = true;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d Xc = Rc * X[static_cast<std::size_t>(k)] + tc;
      if (!(Xc.z() > 1e-9)) valid = false;
      c += (Xc.head<2>() / Xc.z() - m[static_cast<std::size_t>(k)]).squaredNorm();
    }
    return c;
  };
  bool valid = false;
  double c0 = cost(R, t, valid);
  if (!valid || !std::isfinite(c0)) return false;
  bool improved = false;
  for (int it = 0; it < kMaxIterations; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d RX = R * X[static_cast<std::size_t>(k)];
      const Eigen::Vector3d Xc = RX + t;
      const double iz = 1.0 / Xc.z();
      const Eigen::Vector2d r = Xc.head<2>() * iz - m[static_cast<std::size_t>(k)];
      Eigen::Matrix<double, 2, 3> dp;  // d(projection) / d(Xc)
      dp << iz, 0.0, -Xc.x() * iz * iz, 0.0, iz, -Xc.y() * iz * iz;
      Eigen::Matrix3d skew;  // d(Xc)/d(w) = -[RX]x
      skew << 0.0, RX.z(), -RX.y(), -RX.z(), 0.0, RX.x(), RX.y(), -RX.x(), 0.0;
      Eigen::Matrix<double, 2, 6> J;
      J.leftCols<3>() = dp * skew;
      J.rightCols<3>() = dp;
      H.noalias() += J.transpose() * J;
      g.noalias() += J.transpose() * r;
    }
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::Matrix<double, 6, 1> step = -ldlt.solve(g);
    if (!step.allFinite()) break;
    const Eigen::Vector3d w = step.head<3>();
    const double angle = w.norm();
    const Eigen::Matrix3d dR = angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                                           : Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d R1 = dR * R;
    const Eigen::Vector3d t1 = t + step.tail<3>();
    const double c1 = cost(R1, t1, valid);
    if (!valid || !(c1 < c0)) break;
    R = R1;
    t = t1;
    improved = true;
    const bool converged = c0 - c1 <= 1e-12 * c0;
    c0 = c1;
    if (converged) break;
  }
  return improved;
}

}  // namespace

namespace {
Expected<CameraModel> createModel(const DetectorCamera& c) noexcept {
  return CameraModel::create(c.width, c.height, PinholeIntrinsics{c.fx, c.fy, c.cx, c.cy},
                             PlumbBobDistortion{c.k1, c.k2, c.p1, c.p2, c.k3});
}
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::Vector2d projectWith(const CameraModel& m, const Eigen::Vector3d& X) noexcept {
  double u = kNaN, v = kNaN;
  if (!m.bearingToPixel(X, u, v)) return Eigen::Vector2d(kNaN, kNaN);
  return Eigen::Vector2d(u, v);
}

Eigen::Vector3d bearingWith(const CameraModel& m, const Eigen::Vector2d& px) noexcept {
  Eigen::Vector3d b;
  if (!m.pixelToBearing(px.x(), px.y(), b)) return Eigen::Vector3d(kNaN, kNaN, kNaN);
  return b;
}
constexpr int kRimProfiles = 48;
/// Rim points are kept within max(kRimMinTrimPx, kRimTrimMedians x median) px of the projected
/// rim (findRimEdges).
constexpr double kRimMinTrimPx = 1.0;
constexpr double kRimTrimMedians = 2.5;

float sampleBilinear(const GrayView& img, double x, double y) noexcept {
  if (!(x >= 0.0) || !(y >= 0.0) || !(x <= img.width - 1.001) || !(y <= img.height - 1.001))
    return -1.0f;
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float ax = static_cast<float>(x - ix), ay = static_cast<float>(y - iy);
  const float g00 = img.at(ix, iy), g10 = img.at(ix + 1, iy), g01 = img.at(ix, iy + 1),
              g11 = img.at(ix + 1, iy + 1);
  return (1.0f - ay) * ((1.0f - ax) * g00 + ax * g10) + ay * ((1.0f - ax) * g01 + ax * g11);
}

// Edge points of the white disc's rim (white -> red ring going outward), as undistorted
// normalised coordinates, searched along radial profiles within +-w px of the rim projected with
// (R, t). A post or person over the disc has the rim's signature too (white, then dark), at any
// offset: points farther from the projected rim than max(kRimMinTrimPx, kRimTrimMedians x the
// median offset) are dropped (bench_detector --defects, "occluder over the disc beside the E":
// pose ok 81.1 -> 98.8 %). Returns how many were kept.
int findRimEdges(const GrayView& img, const CameraModel& model, double radius,
                 const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                 std::array<Eigen::Vector2d, kRimProfiles>& out) noexcept {
  double cu = 0.0, cv = 0.0;
  if (!model.bearingToPixel(t, cu, cv)) return 0;
  int n = 0;
  std::array<double, kRimProfiles> offset{};  // |edge - projected rim|, px
  for (int k = 0; k < kRimProfiles; ++k) {
    const double phi = det::kTwoPi * k / kRimProfiles;
    const Eigen::Vector3d X =
        R * Eigen::Vector3d(radius * std::cos(phi), radius * std::sin(phi), 0.0) + t;
    double qu = 0.0, qv = 0.0;
    if (!model.bearingToPixel(X, qu, qv)) continue;
    Eigen::Vector2d d(qu - cu, qv - cv);
    const double rpx = d.norm();
    if (!(rpx > 4.0)) return 0;  // too small to sample
    d /= rpx;
    const double half = std::min(3.0, 0.25 * rpx);
    constexpr double kStep = 0.25;
    const int ns = static_cast<int>(2.0 * half / kStep);
    float g[32];
    if (ns + 1 > 32) continue;
    float hi = 0.0f, lo = 255.0f;
    bool inside = true;
    for (int i = 0; i <= ns; ++i) {
      const double off = -half + kStep * i;
      g[i] = sampleBilinear(img, qu + off * d.x(), qv + off * d.y());
      if (g[i] < 0.0f) inside = false;
      hi = std::max(hi, g[i]);
      lo = std::min(lo, g[i]);
    }
    if (!inside || hi - lo < 20.0f) continue;
    const float level = 0.5f * (hi + lo);
    double best = 1e9;
    for (int i = 0; i < ns; ++i) {
      if (g[i] >= level && g[i + 1] < level) {
        const double off =
            -half + kStep * (i + static_cast<double>((g[i] - level) / (g[i] - g[i + 1])));
        if (std::fabs(off) < std::fabs(best)) best = off;
      }
    }
    if (!(std::fabs(best) <= half)) continue;
    Eigen::Vector3d b;
    if (!model.pixelToBearing(qu + best * d.x(), qv + best * d.y(), b)) continue;
    offset[static_cast<std::size_t>(n)] = std::fabs(best);
    out[static_cast<std::size_t>(n++)] = b.head<2>() / b.z();
  }
  if (n == 0) return 0;
  std::array<double, kRimProfiles> sorted = offset;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.begin() + n);
  const double limit =
      std::max(kRimMinTrimPx, kRimTrimMedians * sorted[static_cast<std::size_t>(n / 2)]);
  int kept = 0;
  for (int i = 0; i < n; ++i)
    if (offset[static_cast<std::size_t>(i)] <= limit)
      out[static_cast<std::size_t>(kept++)] = out[static_cast<std::size_t>(i)];
  return kept;
}

// Residuals in normalised image units: the four corners' reprojection errors (8) and, per rim
// point, (distance from the sign's centre of the rim ray's intersection with the sign plane -
// radius) / depth. False when a point is behind the camera or the plane.
bool jointResiduals(const std::array<Eigen::Vector3d, 4>& X,
                    const std::array<Eigen::Vector2d, 4>& m, const Eigen::Vector2d* rim, int n_rim,
                    double radius, const Eigen::Matrix3d& R, const Eigen::Vector3d& t,
                    double* r) noexcept {
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3d Xc = R * X[static_cast<std::size_t>(k)] + t;
    if (!(Xc.z() > 1e-9)) return false;
    r[2 * k] = Xc.x() / Xc.z() - m[static_cast<std::size_t>(k)].x();
    r[2 * k + 1] = Xc.y() / Xc.z() - m[static_cast<std::size_t>(k)].y();
  }
  const Eigen::Vector3d nrm = R.col(2);
  const double nt = nrm.dot(t);
  for (int j = 0; j < n_rim; ++j) {
    const Eigen::Vector3d b(rim[j].x(), rim[j].y(), 1.0);
    const double nb = nrm.dot(b);
    if (!(std::fabs(nb) > 1e-12)) return false;
    const double lambda = nt / nb;
    if (!(lambda > 0.0)) return false;
    const Eigen::Vector3d Xs = R.transpose() * (lambda * b - t);
    r[8 + j] = (Xs.head<2>().norm() - radius) / t.z();
  }
  return true;
}

// Gauss-Newton (numeric Jacobian) on jointResiduals; a step is kept only if it lowers the cost.
void refinePoseWithRim(const std::array<Eigen::Vector3d, 4>& X,
                       const std::array<Eigen::Vector2d, 4>& m, const Eigen::Vector2d* rim,
                       int n_rim, double radius, Eigen::Matrix3d& R, Eigen::Vector3d& t) noexcept {
  constexpr int kN = 8 + kRimProfiles;
  const int n = 8 + n_rim;
  double r0[kN], r1[kN], J[kN][6];
  auto cost = [&](const double* r) {
    double c = 0.0;
    for (int i = 0; i < n; ++i) c += r[i] * r[i];
    return c;
  };
  auto perturbed = [&](const Eigen::Matrix<double, 6, 1>& x, Eigen::Matrix3d& Rp,
                       Eigen::Vector3d& tp) {
    const Eigen::Vector3d w = x.head<3>();
    const double a = w.norm();
    Rp = (a > 0.0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity()) *
         R;
    tp = t + x.tail<3>();
  };
  if (!jointResiduals(X, m, rim, n_rim, radius, R, t, r0)) return;
  double c0 = cost(r0);
  for (int it = 0; it < 5; ++it) {
    const double h[6] = {1e-6, 1e-6, 1e-6, 1e-6 * t.norm(), 1e-6 * t.norm(), 1e-6 * t.norm()};
    bool ok = true;
    for (int p = 0; p < 6 && ok; ++p) {
      Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Zero();
      x[p] = h[p];
      Eigen::Matrix3d Rp;
      Eigen::Vector3d tp;
      perturbed(x, Rp, tp);
      ok = jointResiduals(X, m, rim, n_rim, radius, Rp, tp, r1);
      for (int i = 0; i < n && ok; ++i) J[i][p] = (r1[i] - r0[i]) / h[p];
    }
    if (!ok) return;
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i = 0; i < n; ++i) {
      const Eigen::Map<const Eigen::Matrix<double, 6, 1>> Ji(J[i]);
      H.noalias() += Ji * Ji.transpose();
      g.noalias() += Ji * r0[i];
    }
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
    if (ldlt.info() != Eigen::Success) return;
    const Eigen::Matrix<double, 6, 1> step = -ldlt.solve(g);
    if (!step.allFinite()) return;
    Eigen::Matrix3d R1;
    Eigen::Vector3d t1;
    perturbed(step, R1, t1);
    if (!jointResiduals(X, m, rim, n_rim, radius, R1, t1, r1)) return;
    const double c1 = cost(r1);
    if (!(c1 < c0)) return;
    R = R1;
    t = t1;
    for (int i = 0; i < n; ++i) r0[i] = r1[i];
    const bool converged = c0 - c1 <= 1e-12 * c0;
    c0 = c1;
    if (converged) return;
  }
}

}  // namespace

Status DetectorCamera::validate() const noexcept {
  return createModel(*this).status();
}

CameraModel DetectorCamera::model() const noexcept {
  const Expected<CameraModel> m = createModel(*this);
  return m ? m.value() : CameraModel();
}

Eigen::Vector2d DetectorCamera::project(const Eigen::Vector3d& X) const noexcept {
  return projectWith(model(), X);
}

Eigen::Vector3d DetectorCamera::bearing(const Eigen::Vector2d& px) const noexcept {
  return bearingWith(model(), px);
}

bool poseSolverAvailable() noexcept {
  return true;
}

Status solveSignPose(const SignSpec& spec, const DetectorCamera& camera, const Quad& corners,
                     PoseSolutions& out, const GrayView* image) noexcept {
  out.count = 0;
  const auto X = spec.corners();
  const CameraModel model = camera.model();
  std::array<Eigen::Vector3d, 3> bearings;
  std::array<Eigen::Vector3d, 3> points;
  std::array<Eigen::Vector2d, 4> normalised;  // undistorted, z = 1 (for the 4-corner refinement)
  std::array<Eigen::Vector3d, 4> X4;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3d b =
        bearingWith(model, corners[static_cast<std::size_t>(i)].cast<double>());
    normalised[static_cast<std::size_t>(i)] = b.head<2>() / b.z();
    X4[static_cast<std::size_t>(i)] = X[static_cast<std::size_t>(i)];
    if (i < 3) {
      bearings[static_cast<std::size_t>(i)] = b;
      points[static_cast<std::size_t>(i)] = X[static_cast<std::size_t>(i)];
    }
  }
  std::array<CameraPose, 4> sols;
  const int n = solveP3P(bearings, points, sols);
  for (int i = 0; i < n && out.count < static_cast<int>(limits::kMaxP3PSolutions); ++i) {
    PoseSolution& s = out.solutions[static_cast<std::size_t>(out.count)];
    s.R = sols[static_cast<std::size_t>(i)].R;
    s.t = sols[static_cast<std::size_t>(i)].t;
    (void)refinePoseOnFourCorners(X4, normalised, s.R, s.t);
    if (image != nullptr) {
      std::array<Eigen::Vector2d, kRimProfiles> rim;
      const int n_rim = findRimEdges(*image, model, spec.white_radius_m, s.R, s.t, rim);
      if (n_rim >= kRimProfiles / 2)
        refinePoseWithRim(X4, normalised, rim.data(), n_rim, spec.white_radius_m, s.R, s.t);
    }
    const Eigen::Vector3d X3 = s.R * X[3] + s.t;
    s.p3_reprojection_px =
        X3.z() > 0.0 ? (projectWith(model, X3) - corners[3].cast<double>()).norm() : 1e9;
    if (!std::isfinite(s.p3_reprojection_px)) s.p3_reprojection_px = 1e9;
    ++out.count;
  }
  if (out.count == 0) return Status(StatusCode::kNotFound, "P3P found no solution");
  // Best p3 agreement first.
  for (int i = 1; i < out.count; ++i)
    for (int j = i;
         j > 0 && out.solutions[j].p3_reprojection_px < out.solutions[j - 1].p3_reprojection_px;
         --j) {
      const PoseSolution tmp = out.solutions[j];
      out.solutions[j] = out.solutions[j - 1];
      out.solutions[j - 1] = tmp;
    }
  return Status::ok();
}

}  // namespace signloc
