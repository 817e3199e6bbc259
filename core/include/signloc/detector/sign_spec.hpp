// The sign's geometry and colours (../shared/spec/sign.md), as one plain struct that every part
// of signloc agrees on: renderer, detector template, P3P and map. Units: metres; colours sRGB
// 8-bit. The file form is data/signs/parking-e.yaml (read by platform/sign_spec_file.hpp).
//
// Sign frame {E}: origin at the centre of the E's bounding box (= disc centre), x right as seen
// by a viewer facing the sign, y up, z out of the face toward the viewer.
#pragma once

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "signloc/status.hpp"

namespace signloc {

struct Rgb8 {
  std::uint8_t r = 0;
  std::uint8_t g = 0;
  std::uint8_t b = 0;
};

/// Gray level of an sRGB colour with the Rec.601 luma weights on the 8-bit values (what
/// OpenCV's cvtColor(..., COLOR_RGB2GRAY) does), in [0, 255].
inline float grayOf(const Rgb8& c) noexcept {
  return 0.299f * static_cast<float>(c.r) + 0.587f * static_cast<float>(c.g) +
         0.114f * static_cast<float>(c.b);
}

struct SignSpec {
  double disc_radius_m = 0.25;        ///< outer radius of the red ring
  double white_radius_m = 0.20;       ///< inner radius of the ring (white disc inside)
  double e_width_m = 0.16;            ///< E bounding box width
  double e_height_m = 0.24;           ///< E bounding box height
  double stroke_m = 0.045;            ///< width of the vertical stroke and thickness of the arms
  double middle_arm_length_m = 0.13;  ///< from the E's left edge
  Rgb8 ring{200, 30, 40};
  Rgb8 white{240, 240, 240};
  Rgb8 black{20, 20, 20};

  /// Checks the geometry is consistent (positive sizes, E inside the white disc, arms fit).
  [[nodiscard]] Status validate() const noexcept;

  /// True when the sign-frame point (x_m, y_m) lies on the black E (closed on the left/top/bottom
  /// edges, half-open conventions do not matter for area sampling).
  bool insideE(double x_m, double y_m) const noexcept;

  /// Corners p0..p3 of the E in {E} (top-left, top-right, bottom-left, bottom-right; z = 0).
  std::array<Eigen::Vector3d, 4> corners() const noexcept;

  /// Gray level of the sign surface at (x_m, y_m) in {E}, or -1 outside the disc.
  float grayAt(double x_m, double y_m) const noexcept;
};

}  // namespace signloc
