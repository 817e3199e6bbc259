// Random rendered scenes for training and evaluation: pose, distance, lighting, blur and
// background drawn from documented ranges, deterministic for a seed.
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "signloc/sim/renderer.hpp"

namespace signloc::sim {

struct SceneRanges {
  double e_height_min_px = 8.0;  ///< target E height, log-uniform in [min, max]
  double e_height_max_px = 120.0;
  double max_yaw_deg = 60.0;  ///< about the sign's vertical
  double max_pitch_deg = 15.0;
  double max_roll_deg = 15.0;  ///< in-plane
  double gain_min = 0.5, gain_max = 1.3;
  double offset_min = -20.0, offset_max = 40.0;
  double noise_max = 4.0;  ///< Gaussian sigma, uniform in [0, max]
  double defocus_probability = 0.3, defocus_max_px = 1.2;
  double motion_probability = 0.3, motion_max_px = 3.0;
  double photo_probability = 0.6;  ///< else procedural background
};

struct Scene {
  RenderParams params;
  Gray8Image background;
  std::string background_name;  ///< photo path or "procedural:<kind>"
};

class SceneSampler {
 public:
  /// `photos`: background photos (loaded once here); may be empty (procedural only).
  SceneSampler(const SimCamera& camera, const SceneRanges& ranges,
               const std::vector<std::string>& photos, std::uint64_t seed);
  /// Draws the next scene with a fully visible sign.
  Scene next();
  /// A background only (no sign), e.g. for false-positive training samples.
  Scene nextBackground();
  std::size_t photoCount() const { return photos_.size(); }

 private:
  Gray8Image background(std::string& name);
  SimCamera camera_;
  SceneRanges ranges_;
  std::vector<Gray8Image> photos_;
  std::vector<std::string> photo_names_;
  std::mt19937_64 rng_;
};

}  // namespace signloc::sim
