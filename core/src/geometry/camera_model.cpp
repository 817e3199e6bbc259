#include "signloc/geometry/camera_model.hpp"

#include <cmath>

namespace signloc {

Expected<CameraModel> CameraModel::create(int width_px, int height_px,
                                          const PinholeIntrinsics& intrinsics,
                                          const PlumbBobDistortion& distortion) noexcept {
  if (width_px <= 0 || height_px <= 0)
    return Status(StatusCode::kInvalidArgument, "camera: image width and height must be > 0");
  if (!std::isfinite(intrinsics.fx_px) || !(intrinsics.fx_px > 0.0))
    return Status(StatusCode::kInvalidArgument, "camera: fx must be finite and > 0");
  if (!std::isfinite(intrinsics.fy_px) || !(intrinsics.fy_px > 0.0))
    return Status(StatusCode::kInvalidArgument, "camera: fy must be finite and > 0");
  if (!std::isfinite(intrinsics.cx_px) || !std::isfinite(intrinsics.cy_px))
    return Status(StatusCode::kInvalidArgument, "camera: principal point must be finite");
  if (!std::isfinite(distortion.k1) || !std::isfinite(distortion.k2) ||
      !std::isfinite(distortion.p1) || !std::isfinite(distortion.p2) ||
      !std::isfinite(distortion.k3))
    return Status(StatusCode::kInvalidArgument, "camera: distortion coefficients must be finite");
  CameraModel m;
  m.width_px_ = width_px;
  m.height_px_ = height_px;
  m.k_ = intrinsics;
  m.d_ = distortion;
  return m;
}

Eigen::Vector2d CameraModel::distortNormalized(const Eigen::Vector2d& xy) const noexcept {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + ((d_.k3 * r2 + d_.k2) * r2 + d_.k1) * r2;
  return Eigen::Vector2d(x * radial + 2.0 * d_.p1 * x * y + d_.p2 * (r2 + 2.0 * x * x),
                         y * radial + d_.p1 * (r2 + 2.0 * y * y) + 2.0 * d_.p2 * x * y);
}

bool CameraModel::undistortNormalized(const Eigen::Vector2d& xy_d,
                                      Eigen::Vector2d& xy) const noexcept {
  if (!xy_d.allFinite()) return false;
  const double xd = xy_d.x(), yd = xy_d.y();
  // Fixed-point step from the distorted point (OpenCV's iteration), a good start for Newton.
  double x = xd, y = yd;
  {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + ((d_.k3 * r2 + d_.k2) * r2 + d_.k1) * r2;
    const double tx = 2.0 * d_.p1 * x * y + d_.p2 * (r2 + 2.0 * x * x);
    const double ty = d_.p1 * (r2 + 2.0 * y * y) + 2.0 * d_.p2 * x * y;
    if (radial > 0.0) {
      x = (xd - tx) / radial;
      y = (yd - ty) / radial;
    }
  }
  for (int it = 0; it < kUndistortNewtonSteps; ++it) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + ((d_.k3 * r2 + d_.k2) * r2 + d_.k1) * r2;
    const double dradial = (3.0 * d_.k3 * r2 + 2.0 * d_.k2) * r2 + d_.k1;  // d radial / d r2
    const double fx = x * radial + 2.0 * d_.p1 * x * y + d_.p2 * (r2 + 2.0 * x * x) - xd;
    const double fy = y * radial + d_.p1 * (r2 + 2.0 * y * y) + 2.0 * d_.p2 * x * y - yd;
    const double jxx = radial + 2.0 * x * x * dradial + 2.0 * d_.p1 * y + 6.0 * d_.p2 * x;
    const double jxy = 2.0 * x * y * dradial + 2.0 * d_.p1 * x + 2.0 * d_.p2 * y;
    const double jyy = radial + 2.0 * y * y * dradial + 6.0 * d_.p1 * y + 2.0 * d_.p2 * x;
    const double det = jxx * jyy - jxy * jxy;  // the Jacobian is symmetric
    if (!(std::fabs(det) > 0.0)) break;
    x -= (jyy * fx - jxy * fy) / det;
    y -= (jxx * fy - jxy * fx) / det;
  }
  const Eigen::Vector2d out(x, y);
  if (!out.allFinite()) return false;
  if ((distortNormalized(out) - xy_d).norm() > kUndistortTolerance) return false;
  xy = out;
  return true;
}

bool CameraModel::pixelToBearing(double u_px, double v_px,
                                 Eigen::Vector3d& bearing) const noexcept {
  if (!std::isfinite(u_px) || !std::isfinite(v_px)) return false;
  const Eigen::Vector2d xy_d((u_px - k_.cx_px) / k_.fx_px, (v_px - k_.cy_px) / k_.fy_px);
  Eigen::Vector2d xy;
  if (!undistortNormalized(xy_d, xy)) return false;
  bearing = Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
  return true;
}

bool CameraModel::bearingToPixel(const Eigen::Vector3d& direction, double& u_px,
                                 double& v_px) const noexcept {
  if (!direction.allFinite() || !(direction.z() > 0.0)) return false;
  const Eigen::Vector2d xy(direction.x() / direction.z(), direction.y() / direction.z());
  const Eigen::Vector2d xy_d = distortNormalized(xy);
  const double u = k_.fx_px * xy_d.x() + k_.cx_px;
  const double v = k_.fy_px * xy_d.y() + k_.cy_px;
  if (!std::isfinite(u) || !std::isfinite(v)) return false;
  u_px = u;
  v_px = v;
  return true;
}

}  // namespace signloc
