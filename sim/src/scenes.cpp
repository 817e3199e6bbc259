#include "signloc/sim/scenes.hpp"

#include <cmath>

namespace signloc::sim {

SceneSampler::SceneSampler(const SimCamera& camera, const SceneRanges& ranges,
                           const std::vector<std::string>& photos, std::uint64_t seed)
    : camera_(camera), ranges_(ranges), rng_(seed) {
  for (const std::string& path : photos) {
    Gray8Image img;
    std::string error;
    if (loadGrayImage(path, img, error) && img.width >= 64 && img.height >= 64) {
      photos_.push_back(std::move(img));
      photo_names_.push_back(path);
    }
  }
}

Gray8Image SceneSampler::background(std::string& name) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  if (!photos_.empty() && U(rng_) < ranges_.photo_probability) {
    const std::size_t i = static_cast<std::size_t>(rng_() % photos_.size());
    name = photo_names_[i];
    return photoBackground(photos_[i], camera_.width, camera_.height, rng_);
  }
  const int k = static_cast<int>(rng_() % 3);
  const BackgroundKind kind =
      k == 0 ? BackgroundKind::kFlat : (k == 1 ? BackgroundKind::kNoise : BackgroundKind::kStripes);
  name = k == 0 ? "procedural:flat" : (k == 1 ? "procedural:noise" : "procedural:stripes");
  return proceduralBackground(kind, camera_.width, camera_.height, rng_);
}

Scene SceneSampler::nextBackground() {
  Scene s;
  s.params.camera = camera_;
  s.background = background(s.background_name);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  RenderParams& p = s.params;
  p.t = Eigen::Vector3d(0.0, 0.0, -10.0);  // behind the camera: not drawn
  p.gain = ranges_.gain_min + (ranges_.gain_max - ranges_.gain_min) * U(rng_);
  p.offset = ranges_.offset_min + (ranges_.offset_max - ranges_.offset_min) * U(rng_);
  p.noise_sigma = ranges_.noise_max * U(rng_);
  p.seed = rng_();
  return s;
}

Scene SceneSampler::next() {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const double d2r = M_PI / 180.0;
  for (;;) {
    Scene s;
    RenderParams& p = s.params;
    p.camera = camera_;
    const double h = ranges_.e_height_min_px *
                     std::pow(ranges_.e_height_max_px / ranges_.e_height_min_px, U(rng_));
    const double z = camera_.fy * 0.24 / h;
    const double yaw = (2.0 * U(rng_) - 1.0) * ranges_.max_yaw_deg * d2r;
    const double pitch = (2.0 * U(rng_) - 1.0) * ranges_.max_pitch_deg * d2r;
    const double roll = (2.0 * U(rng_) - 1.0) * ranges_.max_roll_deg * d2r;
    p.R = signRotation(yaw, pitch, roll);
    const double u = 20.0 + (camera_.width - 40.0) * U(rng_);
    const double v = 20.0 + (camera_.height - 40.0) * U(rng_);
    p.t = Eigen::Vector3d((u - camera_.cx) / camera_.fx * z, (v - camera_.cy) / camera_.fy * z, z);
    p.gain = ranges_.gain_min + (ranges_.gain_max - ranges_.gain_min) * U(rng_);
    p.offset = ranges_.offset_min + (ranges_.offset_max - ranges_.offset_min) * U(rng_);
    p.noise_sigma = ranges_.noise_max * U(rng_);
    if (U(rng_) < ranges_.defocus_probability)
      p.defocus_radius_px = ranges_.defocus_max_px * U(rng_);
    if (U(rng_) < ranges_.motion_probability) {
      p.motion_length_px = ranges_.motion_max_px * U(rng_);
      p.motion_angle_rad = M_PI * U(rng_);
    }
    p.seed = rng_();
    // Keep the whole disc in the image (checked on the projected rim).
    bool visible = true;
    for (int k = 0; k < 32 && visible; ++k) {
      const double a = 2.0 * M_PI * k / 32.0;
      const Eigen::Vector3d X =
          p.R * Eigen::Vector3d(0.25 * std::cos(a), 0.25 * std::sin(a), 0.0) + p.t;
      const Eigen::Vector2d px = camera_.project(X);
      visible = X.z() > 0.1 && px.x() >= 2.0 && px.y() >= 2.0 && px.x() <= camera_.width - 3.0 &&
                px.y() <= camera_.height - 3.0;
    }
    if (!visible) continue;
    s.background = background(s.background_name);
    return s;
  }
}

}  // namespace signloc::sim
