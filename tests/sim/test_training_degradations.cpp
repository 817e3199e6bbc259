// The degraded sign frames of the perceptron's training set (sim/training.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "signloc/sim/training.hpp"

using namespace signloc;

TEST(TrainingDegradations, BlurMostlyAlongTheImageAxesWithinTheRange) {
  const sim::TrainingDegradations d;
  std::mt19937_64 rng(11);
  constexpr int kDraws = 4000;
  int horizontal = 0, vertical = 0, dark = 0, defocused = 0;
  for (int i = 0; i < kDraws; ++i) {
    sim::RenderParams p;
    sim::degradeRenderParams(d, rng, p);
    ASSERT_GE(p.motion_length_px, d.motion_min_px);
    ASSERT_LE(p.motion_length_px, d.motion_max_px);
    ASSERT_GE(p.motion_angle_rad, 0.0);
    ASSERT_LE(p.motion_angle_rad, M_PI);
    horizontal += p.motion_angle_rad == 0.0;
    vertical += p.motion_angle_rad == 0.5 * M_PI;
    if (p.gain != 1.0) {
      ++dark;
      EXPECT_GE(p.gain, d.gain_min);
      EXPECT_LE(p.gain, 0.7);
      EXPECT_EQ(p.offset, 0.0);
    }
    if (p.defocus_radius_px > 0.0) {
      ++defocused;
      EXPECT_LE(p.defocus_radius_px, d.defocus_max_px);
    }
  }
  const double n = kDraws;
  EXPECT_NEAR(horizontal / n, 0.5 * d.axis_probability, 0.03);
  EXPECT_NEAR(vertical / n, 0.5 * d.axis_probability, 0.03);
  EXPECT_NEAR(dark / n, d.gain_probability, 0.03);
  EXPECT_NEAR(defocused / n, d.defocus_probability, 0.03);
}
