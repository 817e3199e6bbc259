// Small value types shared by the geometry, the filter and the tools.
//
// Frames (see ../shared/spec/sign.md for the sign's 3-D frame {E}):
// - Map frame {M}: right-handed, z up, ground plane z = 0; metres and radians.
// - Planar beacon frame {B} of a sign: the ground-plane projection of {E}. Origin below the {E}
//   origin; x_B = the direction the sign faces (the horizontal part of E's +z axis, toward a
//   viewer); y_B = x_B turned +90 deg about the map's z (so {B} is right-handed with z up).
// - Robot frame {R}: x forward, y left, z up, on the ground below the wheel axle centre.
#pragma once

namespace signloc {

/// A pose in a plane: position (x_m, y_m) and heading yaw_rad (counter-clockwise from x).
struct Pose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

/// The paper's polar coordinates of a robot relative to a beacon (Fig. 5), in {B}:
/// range_m = distance from the beacon origin to the robot; bearing_rad = atan2(y, x) of the
/// robot's position in {B} (0 = straight in front of the sign); heading_rad = the robot's yaw in
/// {B}, wrapped to (-pi, pi].
struct PolarPose {
  double range_m = 0.0;
  double bearing_rad = 0.0;
  double heading_rad = 0.0;
};

}  // namespace signloc
