// Pose algebra of the localizer: camera <-> robot extrinsics, a sign's pose in the map, and the
// conversion of a P3P solution (sign {E} -> camera) to the robot's pose in the sign's planar
// frame {B}, to the paper's polar coordinates (Fig. 5) and to the map {M}.
//
// Frames (types.hpp and ../shared/spec/sign.md):
// - {M} map, z up.  {R} robot: x forward, y left, z up, on the ground.
// - {C} camera: x right, y down, z forward.
// - {E} sign: origin at the E's centre, x right as seen by a viewer facing the sign, y up, z out
//   of the face toward the viewer. Signs are vertical: y_E = z_M.
// - {B} planar beacon frame: origin on the ground below the {E} origin, x_B = z_E (the direction
//   the sign faces), y_B = x_E, z_B = z_M.
// Notation: T_AB maps B-coordinates to A-coordinates, X_A = R_AB X_B + t_AB. A P3P CameraPose is
// T_CE. All angles in radians, distances in metres.
#pragma once

#include <Eigen/Core>

#include "signloc/geometry/p3p.hpp"
#include "signloc/types.hpp"

namespace signloc {

/// A rigid transform X_A = R * X_B + t (T_AB).
struct RigidTransform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();

  RigidTransform inverse() const noexcept;
  /// (this * other): X_A = this(other(X_C)) for this = T_AB, other = T_BC.
  RigidTransform operator*(const RigidTransform& other) const noexcept;
};

/// The camera's mounting on the robot, T_RC.
struct CameraExtrinsics {
  RigidTransform robot_from_camera;

  /// A camera at (x_m, y_m, z_m) in {R}; with zero angles it looks along the robot's +x with its
  /// image x to the robot's right. yaw_rad turns it left about z_R; pitch_rad > 0 tilts it down;
  /// roll_rad turns it about its optical axis (clockwise in the image for > 0).
  static CameraExtrinsics fromMounting(double x_m, double y_m, double z_m, double yaw_rad,
                                       double pitch_rad, double roll_rad = 0.0) noexcept;
};

/// A sign placed in the map: position of its {E} origin (x_m, y_m, height above the ground
/// z_m) and yaw_rad, the direction its z_E axis faces, counter-clockwise from x_M.
struct SignPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.0;
  double yaw_rad = 0.0;

  /// T_ME.
  RigidTransform mapFromSign() const noexcept;
  /// T_MB (the ground-plane frame of the sign, as a planar pose).
  Pose2 mapFromBeacon() const noexcept;
};

/// A robot pose recovered from one P3P solution, in the sign's planar frame {B}, with how far
/// the 3-D solution is from the robot-on-flat-ground assumption (to reject wrong solutions).
struct RobotInBeacon {
  Pose2 pose;             ///< robot position and heading in {B}
  double height_m = 0.0;  ///< z of the robot origin in {B} (0 for a consistent solution)
  double tilt_rad = 0.0;  ///< angle between the robot's z axis and the vertical
};

/// Wraps an angle to (-pi, pi].
double wrapAngle(double angle_rad) noexcept;

/// T_BE for a sign whose centre is height_m above the ground.
RigidTransform beaconFromSign(double height_m) noexcept;

/// Robot pose in {B} from a P3P solution T_CE: T_BR = T_BE * T_CE^-1 * T_CR.
RobotInBeacon robotInBeacon(const CameraPose& camera_from_sign, double sign_height_m,
                            const CameraExtrinsics& extrinsics) noexcept;

/// The paper's polar coordinates of a robot pose in {B} (types.hpp: PolarPose).
PolarPose toPolar(const Pose2& robot_in_beacon) noexcept;

/// Planar composition a * b (b expressed in a's frame), yaw wrapped to (-pi, pi].
Pose2 compose(const Pose2& a, const Pose2& b) noexcept;
/// Planar inverse.
Pose2 inverse(const Pose2& a) noexcept;

/// Robot pose in the map from a sign pose and a P3P solution.
RobotInBeacon robotInMap(const SignPose& sign, const CameraPose& camera_from_sign,
                         const CameraExtrinsics& extrinsics) noexcept;

/// Polar coordinates of a robot (pose in the map, e.g. a particle) relative to a sign — what the
/// filter compares with toPolar(robotInBeacon(...).pose).
PolarPose polarInSign(const SignPose& sign, const Pose2& robot_in_map) noexcept;

}  // namespace signloc
