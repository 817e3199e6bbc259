// Shared fixtures of the particle filter tests: exact polar poses of a robot relative to a
// beacon (libm; the filter computes its own with deterministic_math.hpp) and a small asymmetric
// map.
#pragma once

#include <cmath>
#include <memory>

#include "signloc/filter/particle_filter.hpp"
#include "signloc/types.hpp"

namespace signloc::test {

inline double wrap(double a) {
  a = std::remainder(a, 2.0 * M_PI);
  return a <= -M_PI ? a + 2.0 * M_PI : a;
}

/// PolarPose of `robot` in the planar frame {B} of `beacon` (types.hpp).
inline PolarPose polarOf(const Pose2& robot, const Pose2& beacon) {
  const double c = std::cos(beacon.yaw_rad);
  const double s = std::sin(beacon.yaw_rad);
  const double dx = robot.x_m - beacon.x_m;
  const double dy = robot.y_m - beacon.y_m;
  const double xb = c * dx + s * dy;
  const double yb = -s * dx + c * dy;
  return PolarPose{std::hypot(xb, yb), std::atan2(yb, xb), wrap(robot.yaw_rad - beacon.yaw_rad)};
}

/// The robot pose in {M} implied by a polar pose relative to `beacon` (inverse of polarOf).
inline Pose2 poseFromPolar(const PolarPose& p, const Pose2& beacon) {
  const double xb = p.range_m * std::cos(p.bearing_rad);
  const double yb = p.range_m * std::sin(p.bearing_rad);
  const double c = std::cos(beacon.yaw_rad);
  const double s = std::sin(beacon.yaw_rad);
  return Pose2{beacon.x_m + c * xb - s * yb, beacon.y_m + s * xb + c * yb,
               wrap(p.heading_rad + beacon.yaw_rad)};
}

/// The robot pose that looks straight at `beacon` from `range_m` along bearing `bearing_rad`.
inline Pose2 facing(const Pose2& beacon, double range_m, double bearing_rad) {
  return poseFromPolar(PolarPose{range_m, bearing_rad, wrap(bearing_rad + M_PI)}, beacon);
}

inline double dist(const Pose2& a, const Pose2& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

/// Normalised weight of the particles within radius_m of `p`.
inline double weightNear(const ParticleFilter& pf, const Pose2& p, double radius_m) {
  double w = 0.0;
  for (std::size_t i = 0; i < pf.size(); ++i)
    if (dist(pf.particle(i), p) < radius_m) w += pf.weight(i);
  return w;
}

}  // namespace signloc::test
