// The hook between the scenario simulator and an image renderer.
//
// The simulator knows where the camera is relative to every sign at each frame time; a
// FrameRenderer turns that into a gray image. `signloc simulate` uses whichever renderer it is
// given; FlatGrayRenderer (below) is a placeholder that draws no sign at all, so detections on
// its frames are impossible by construction -- the real sign renderer plugs in here.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "signloc/image.hpp"

namespace signloc::sim {

/// Pinhole + plumb_bob camera, OpenCV / ROS camera_info convention (pixel centre of the
/// top-left pixel = (0, 0)).
struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 500.0, fy = 500.0, cx = 319.5, cy = 239.5;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3
};

/// Camera-frame point (z > 0) -> distorted pixel (u, v).
Eigen::Vector2d projectPoint(const CameraIntrinsics& camera, const Eigen::Vector3d& X_cam);

/// One sign as the camera sees it: X_cam = R_cam_sign * X_E + t_cam_sign_m (sign.md's pose).
struct SignInCamera {
  int sign_index = 0;  ///< index in the scenario's / map's sign list
  Eigen::Matrix3d R_cam_sign = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_cam_sign_m = Eigen::Vector3d::Zero();
  double distance_m = 0.0;      ///< |t|
  double view_angle_rad = 0.0;  ///< between the sign's normal and the direction to the camera
};

struct FrameRequest {
  std::uint64_t stamp_ns = 0;
  std::uint64_t frame_index = 0;
  CameraIntrinsics camera;
  /// Signs in front of the camera, facing it, within range (possibly only partly in view).
  std::vector<SignInCamera> signs;
  std::uint64_t noise_seed = 0;  ///< per-frame seed: rendering is deterministic for a run seed
  double exposure_start_s = -1.0;  ///< true start of row 0's exposure (< 0: stamp_ns)
};

class FrameRenderer {
 public:
  virtual ~FrameRenderer() = default;
  /// Fills `out` (request.camera.width x height). Returns false with *error on failure.
  virtual bool render(const FrameRequest& request, MutableGrayView out, std::string* error) = 0;
  /// Short description for logs ("flat gray placeholder", ...).
  virtual const char* name() const = 0;
};

/// Placeholder: every pixel = `level`. Draws no sign.
class FlatGrayRenderer final : public FrameRenderer {
 public:
  explicit FlatGrayRenderer(std::uint8_t level = 128) : level_(level) {}
  bool render(const FrameRequest& request, MutableGrayView out, std::string* error) override;
  const char* name() const override { return "flat gray placeholder (draws no signs)"; }

 private:
  std::uint8_t level_;
};

}  // namespace signloc::sim
