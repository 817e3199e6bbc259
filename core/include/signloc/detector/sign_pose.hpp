// Stage 4: the sign's pose from its corners (paper §3.2). The corners are undistorted into
// bearings with the camera model, P3P runs on p0, p1, p2 and keeps every solution; each solution
// is scored by the reprojection error of p3 (pixels, distorted image), which lets the caller
// disambiguate or verify. Poses map sign-frame points into the camera frame: X_cam = R X_E + t.
#pragma once

#include <array>

#include <Eigen/Core>

#include "signloc/detector/corners.hpp"
#include "signloc/detector/sign_spec.hpp"
#include "signloc/geometry/camera_model.hpp"
#include "signloc/image.hpp"
#include "signloc/limits.hpp"
#include "signloc/status.hpp"

namespace signloc {

/// Pinhole + plumb_bob (k1, k2, p1, p2, k3; OpenCV / ROS) camera parameters of the detector, a
/// plain aggregate for configuration. Pixels in the sign.md convention. The model itself (the
/// distortion, the undistortion and their validation) is the geometry module's CameraModel:
/// validate(), project() and bearing() go through model().
struct DetectorCamera {
  int width = 640;
  int height = 480;
  double fx = 500.0, fy = 500.0, cx = 319.5, cy = 239.5;
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;

  /// CameraModel::create's checks (errors name the field).
  [[nodiscard]] Status validate() const noexcept;
  /// The geometry module's camera model of these parameters (validate() first: invalid
  /// parameters give CameraModel's placeholder).
  CameraModel model() const noexcept;
  /// Camera-frame point (z > 0) -> distorted pixel; NaN when it is not in front of the camera.
  Eigen::Vector2d project(const Eigen::Vector3d& X_cam) const noexcept;
  /// Distorted pixel -> unit bearing (CameraModel's undistortion); NaN when it does not
  /// converge (beyond the distortion's fold) or the pixel is not finite.
  Eigen::Vector3d bearing(const Eigen::Vector2d& pixel) const noexcept;
};

struct PoseSolution {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< X_cam = R X_E + t
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  double p3_reprojection_px = 0.0;  ///< |project(R p3 + t) - measured p3|
};

struct PoseSolutions {
  std::array<PoseSolution, limits::kMaxP3PSolutions> solutions{};
  int count = 0;
};

/// True when this build has the P3P solver (signloc/geometry/p3p.hpp; always, since the merge).
bool poseSolverAvailable() noexcept;

/// Undistorts the corners, solves P3P on p0, p1, p2 and scores each solution with p3. Returns
/// kNotFound when P3P has no solution. With `image`, each solution is refined once more on the
/// four corners together with edge points of the white disc's rim (radius white_radius_m)
/// found along radial profiles around the solution's projected rim (docs/detector.md).
[[nodiscard]] Status solveSignPose(const SignSpec& spec, const DetectorCamera& camera,
                                   const Quad& corners, PoseSolutions& out,
                                   const GrayView* image = nullptr) noexcept;

}  // namespace signloc
