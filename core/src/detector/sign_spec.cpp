#include "signloc/detector/sign_spec.hpp"

#include <cmath>

namespace signloc {

Status SignSpec::validate() const noexcept {
  const double values[] = {disc_radius_m, white_radius_m, e_width_m,
                           e_height_m,    stroke_m,       middle_arm_length_m};
  for (double v : values) {
    if (!std::isfinite(v) || v <= 0.0)
      return Status(StatusCode::kInvalidArgument, "sign sizes must be finite and positive");
  }
  if (white_radius_m >= disc_radius_m)
    return Status(StatusCode::kInvalidArgument, "white radius must be smaller than disc radius");
  const double half_diag = 0.5 * std::sqrt(e_width_m * e_width_m + e_height_m * e_height_m);
  if (half_diag >= white_radius_m)
    return Status(StatusCode::kInvalidArgument, "the E does not fit inside the white disc");
  if (3.0 * stroke_m >= e_height_m || stroke_m >= e_width_m)
    return Status(StatusCode::kInvalidArgument, "E stroke too thick for its bounding box");
  if (middle_arm_length_m <= stroke_m || middle_arm_length_m > e_width_m)
    return Status(StatusCode::kInvalidArgument,
                  "middle arm must be longer than the stroke and at most the E width");
  return Status::ok();
}

bool SignSpec::insideE(double x_m, double y_m) const noexcept {
  const double hw = 0.5 * e_width_m;
  const double hh = 0.5 * e_height_m;
  if (x_m < -hw || x_m > hw || y_m < -hh || y_m > hh) return false;
  const double xl = x_m + hw;                                      // distance from the left edge
  if (xl <= stroke_m) return true;                                 // vertical stroke
  if (y_m >= hh - stroke_m || y_m <= -hh + stroke_m) return true;  // top / bottom arms
  if (std::fabs(y_m) <= 0.5 * stroke_m && xl <= middle_arm_length_m) return true;  // middle arm
  return false;
}

std::array<Eigen::Vector3d, 4> SignSpec::corners() const noexcept {
  const double hw = 0.5 * e_width_m;
  const double hh = 0.5 * e_height_m;
  return {Eigen::Vector3d(-hw, hh, 0.0), Eigen::Vector3d(hw, hh, 0.0),
          Eigen::Vector3d(-hw, -hh, 0.0), Eigen::Vector3d(hw, -hh, 0.0)};
}

float SignSpec::grayAt(double x_m, double y_m) const noexcept {
  const double r2 = x_m * x_m + y_m * y_m;
  if (r2 > disc_radius_m * disc_radius_m) return -1.0f;
  if (r2 > white_radius_m * white_radius_m) return grayOf(ring);
  return insideE(x_m, y_m) ? grayOf(black) : grayOf(white);
}

}  // namespace signloc
