// The simulated ground-facing camera (the paper's visual-odometry camera): 8-bit mono frames of
// the ground under the robot, rendered from procedural textures with the statistics of real
// surfaces, with the robot's true motion, the camera's height bumping, exposure (motion) blur,
// slow lighting changes and sensor noise. Scenario section `ground_camera` (docs/recording.md,
// docs/visual-odometry.md); absent = no ground frames.
//
// Geometry (the same as odometry/ground_visual_odometry.hpp): optical axis straight down from
// (x_m, y_m) in {R} at height_m (+ bump); at yaw 0 the image's up is the robot's forward and its
// right the robot's right.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "signloc/image.hpp"
#include "signloc/types.hpp"

namespace signloc::sim {

struct GroundCameraSpec {
  bool enabled = false;
  int width = 160;
  int height = 120;
  double rate_hz = 30.0;
  double fx = 120.0, fy = 120.0, cx = 79.5, cy = 59.5;
  double x_m = 0.25, y_m = 0.0;  ///< optical centre in {R}
  double height_m = 0.2;         ///< nominal height above the ground
  double yaw_rad = 0.0;
  std::string surface = "asphalt";  ///< asphalt | concrete | paving | grass
  /// Height bumps: first-order Gauss-Markov process (std, correlation time) added to height_m.
  double bump_sigma_m = 0.004;
  double bump_tau_s = 0.3;
  double exposure_s = 0.004;  ///< shutter time: the motion during it blurs the frame
  /// Lighting: a gain on the albedo, 1 + Gauss-Markov (std, correlation time).
  double gain_sigma = 0.15;
  double gain_tau_s = 5.0;
  double noise_sigma = 2.0;  ///< sensor noise, gray levels (1 sigma)
};

/// A ground texture tile (1 mm texels, periodic) plus a coarse albedo modulation with an
/// incommensurate period, so the pattern does not repeat within tens of metres.
class GroundTexture {
 public:
  /// Builds the surface's texture from `seed`; false + *error for an unknown surface name.
  bool build(const std::string& surface, std::uint64_t seed, std::string* error);
  /// Albedo (0..255, before lighting) at a ground point in {M}, bilinear.
  double gray(double x_m, double y_m) const;

 private:
  static constexpr int kSide = 1024;         ///< fine tile: 1024 x 1 mm
  static constexpr double kTexel_m = 0.001;
  static constexpr int kCoarseSide = 128;    ///< coarse tile: 128 x 37 mm
  static constexpr double kCoarseTexel_m = 0.037;
  std::vector<float> fine_;
  std::vector<float> coarse_;
};

/// What one ground frame sees: the robot's true poses over the exposure, the true height, the
/// lighting gain.
struct GroundFrameSample {
  std::uint64_t stamp_ns = 0;
  std::vector<Pose2> exposure_poses;  ///< robot poses in {M} spread over [t - exposure, t]
  double height_m = 0.2;
  double gain = 1.0;
};

/// Renders one frame (out must be spec.width x spec.height). Deterministic for noise_seed.
void renderGroundFrame(const GroundCameraSpec& spec, const GroundTexture& texture,
                       const GroundFrameSample& sample, std::uint64_t noise_seed,
                       MutableGrayView out);

}  // namespace signloc::sim
