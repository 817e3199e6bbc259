// Pinhole camera with OpenCV / ROS "plumb_bob" distortion (k1, k2, p1, p2, k3).
//
// Conventions (../shared/spec/sign.md): pixel u = column, v = row, the CENTRE of the top-left
// pixel is (0, 0) (OpenCV's convention, also what ROS camera_info K and OpenCV calibration files
// use, so cx, cy are taken from them unchanged). Camera frame: x right, y down, z forward.
//
// Model, for a camera-frame point (X, Y, Z) with Z > 0:
//   x = X/Z, y = Y/Z, r^2 = x^2 + y^2
//   x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy.
// pixelToBearing inverts the distortion with a FIXED number of iterations (real-time: constant
// cost): one fixed-point step x = (x_d - tangential(x)) / radial(x) from x = x_d, then
// kUndistortNewtonSteps Newton steps on the 2x2 system distort(x) = x_d. It reports failure when
// the final residual exceeds kUndistortTolerance (the pixel lies where the polynomial model folds
// over, outside the calibrated field of view).
#pragma once

#include <Eigen/Core>

#include "signloc/status.hpp"

namespace signloc {

struct PinholeIntrinsics {
  double fx_px = 0.0;  ///< focal length in pixels along u
  double fy_px = 0.0;  ///< focal length in pixels along v
  double cx_px = 0.0;  ///< principal point u (top-left pixel centre = 0)
  double cy_px = 0.0;  ///< principal point v
};

/// Plumb-bob (Brown–Conrady) coefficients, OpenCV order (k1, k2, p1, p2, k3).
struct PlumbBobDistortion {
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
  double k3 = 0.0;
};

class CameraModel {
 public:
  /// Newton steps of the undistortion (after one fixed-point step).
  static constexpr int kUndistortNewtonSteps = 6;
  /// Largest accepted residual of the undistortion, in normalised image units (~1e-7 px at
  /// f = 500 px).
  static constexpr double kUndistortTolerance = 1e-10;

  /// A camera with fx = fy = 1, cx = cy = 0, no distortion, 1x1 image (placeholder for
  /// Expected<>; use create()).
  CameraModel() = default;

  /// Validates and builds a model: width/height > 0, focal lengths finite and > 0, principal
  /// point and coefficients finite. Errors name the offending field.
  static Expected<CameraModel> create(int width_px, int height_px,
                                      const PinholeIntrinsics& intrinsics,
                                      const PlumbBobDistortion& distortion) noexcept;

  int width() const noexcept { return width_px_; }
  int height() const noexcept { return height_px_; }
  const PinholeIntrinsics& intrinsics() const noexcept { return k_; }
  const PlumbBobDistortion& distortion() const noexcept { return d_; }

  /// Normalised undistorted (x, y) -> distorted (x_d, y_d).
  Eigen::Vector2d distortNormalized(const Eigen::Vector2d& xy) const noexcept;
  /// Distorted (x_d, y_d) -> undistorted (x, y); false when the iteration did not converge.
  bool undistortNormalized(const Eigen::Vector2d& xy_d, Eigen::Vector2d& xy) const noexcept;

  /// Pixel (u, v) -> unit bearing in the camera frame (z > 0). False (bearing untouched) for
  /// non-finite input or when the undistortion does not converge.
  bool pixelToBearing(double u_px, double v_px, Eigen::Vector3d& bearing) const noexcept;
  /// Camera-frame direction or point -> pixel. False when it is not in front of the camera
  /// (z <= 0) or the result is not finite.
  bool bearingToPixel(const Eigen::Vector3d& direction, double& u_px, double& v_px) const noexcept;

 private:
  int width_px_ = 1;
  int height_px_ = 1;
  PinholeIntrinsics k_{1.0, 1.0, 0.0, 0.0};
  PlumbBobDistortion d_{};
};

}  // namespace signloc
