#include "signloc/detector/pose.hpp"

#include <cmath>

#include "signloc/geometry/p3p.hpp"

namespace signloc {

Status DetectorCamera::validate() const noexcept {
  const double v[] = {fx, fy, cx, cy, k1, k2, p1, p2, k3};
  for (double x : v)
    if (!std::isfinite(x))
      return Status(StatusCode::kInvalidArgument, "camera has a non-finite parameter");
  if (fx <= 0.0 || fy <= 0.0)
    return Status(StatusCode::kInvalidArgument, "camera focal length must be positive");
  if (width <= 0 || height <= 0)
    return Status(StatusCode::kInvalidArgument, "camera image size must be positive");
  return Status::ok();
}

Eigen::Vector2d DetectorCamera::project(const Eigen::Vector3d& X) const noexcept {
  const double x = X.x() / X.z(), y = X.y() / X.z();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  return Eigen::Vector2d(fx * xd + cx, fy * yd + cy);
}

Eigen::Vector3d DetectorCamera::bearing(const Eigen::Vector2d& px) const noexcept {
  const double xd = (px.x() - cx) / fx, yd = (px.y() - cy) / fy;
  double x = xd, y = yd;
  for (int i = 0; i < 20; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    x = (xd - dx) / radial;
    y = (yd - dy) / radial;
  }
  return Eigen::Vector3d(x, y, 1.0).normalized();
}

bool poseSolverAvailable() noexcept {
  return true;
}

Status solveSignPose(const SignSpec& spec, const DetectorCamera& camera, const Quad& corners,
                     PoseSolutions& out) noexcept {
  out.count = 0;
  const auto X = spec.corners();
  std::array<Eigen::Vector3d, 3> bearings;
  std::array<Eigen::Vector3d, 3> points;
  for (int i = 0; i < 3; ++i) {
    bearings[i] = camera.bearing(corners[i].cast<double>());
    points[i] = X[i];
  }
  std::array<CameraPose, 4> sols;
  const int n = solveP3P(bearings, points, sols);
  for (int i = 0; i < n && out.count < static_cast<int>(limits::kMaxP3PSolutions); ++i) {
    PoseSolution& s = out.solutions[static_cast<std::size_t>(out.count)];
    s.R = sols[static_cast<std::size_t>(i)].R;
    s.t = sols[static_cast<std::size_t>(i)].t;
    const Eigen::Vector3d X3 = s.R * X[3] + s.t;
    s.p3_reprojection_px =
        X3.z() > 0.0 ? (camera.project(X3) - corners[3].cast<double>()).norm() : 1e9;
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
