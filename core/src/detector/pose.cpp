#include "signloc/detector/pose.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>

#include "signloc/geometry/p3p.hpp"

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
                     PoseSolutions& out) noexcept {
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
