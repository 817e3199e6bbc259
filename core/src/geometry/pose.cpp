#include "signloc/geometry/pose.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace signloc {
namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

RigidTransform RigidTransform::inverse() const noexcept {
  RigidTransform out;
  out.R = R.transpose();
  out.t = -(out.R * t);
  return out;
}

RigidTransform RigidTransform::operator*(const RigidTransform& other) const noexcept {
  RigidTransform out;
  out.R = R * other.R;
  out.t = R * other.t + t;
  return out;
}

CameraExtrinsics CameraExtrinsics::fromMounting(double x_m, double y_m, double z_m, double yaw_rad,
                                                double pitch_rad, double roll_rad) noexcept {
  // Camera axes in {R} for zero angles: x_C = -y_R (right), y_C = -z_R (down), z_C = x_R.
  Eigen::Matrix3d forward;
  forward << 0.0, 0.0, 1.0,  //
      -1.0, 0.0, 0.0,        //
      0.0, -1.0, 0.0;
  CameraExtrinsics e;
  e.robot_from_camera.R = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                           Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()))
                              .toRotationMatrix() *
                          forward *
                          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  e.robot_from_camera.t = Eigen::Vector3d(x_m, y_m, z_m);
  return e;
}

RigidTransform SignPose::mapFromSign() const noexcept {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  RigidTransform T;
  // Columns: x_E = (-s, c, 0) (right as seen by a viewer facing the sign), y_E = up,
  // z_E = (c, s, 0) (the direction the sign faces).
  T.R << -s, 0.0, c,  //
      c, 0.0, s,      //
      0.0, 1.0, 0.0;
  T.t = Eigen::Vector3d(x_m, y_m, z_m);
  return T;
}

Pose2 SignPose::mapFromBeacon() const noexcept {
  return Pose2{x_m, y_m, wrapAngle(yaw_rad)};
}

double wrapAngle(double angle_rad) noexcept {
  // Already in (-pi, pi]: remainder's quotient rounds to 0 there (to even at exactly pi), so it
  // would return the angle itself; the common case skips the libm call.
  if (angle_rad > -kPi && angle_rad <= kPi) return angle_rad;
  if (!std::isfinite(angle_rad)) return angle_rad;
  double a = std::remainder(angle_rad, 2.0 * kPi);  // [-pi, pi]
  if (a <= -kPi) a += 2.0 * kPi;
  return a;
}

RigidTransform beaconFromSign(double height_m) noexcept {
  RigidTransform T;
  // Columns: x_E = y_B, y_E = z_B, z_E = x_B.
  T.R << 0.0, 0.0, 1.0,  //
      1.0, 0.0, 0.0,     //
      0.0, 1.0, 0.0;
  T.t = Eigen::Vector3d(0.0, 0.0, height_m);
  return T;
}

RobotInBeacon robotInBeacon(const CameraPose& camera_from_sign, double sign_height_m,
                            const CameraExtrinsics& extrinsics) noexcept {
  RigidTransform T_CE;
  T_CE.R = camera_from_sign.R;
  T_CE.t = camera_from_sign.t;
  const RigidTransform T_BR =
      beaconFromSign(sign_height_m) * T_CE.inverse() * extrinsics.robot_from_camera.inverse();
  RobotInBeacon out;
  out.pose.x_m = T_BR.t.x();
  out.pose.y_m = T_BR.t.y();
  out.pose.yaw_rad = wrapAngle(std::atan2(T_BR.R(1, 0), T_BR.R(0, 0)));
  out.height_m = T_BR.t.z();
  out.tilt_rad = std::atan2(std::hypot(T_BR.R(0, 2), T_BR.R(1, 2)), T_BR.R(2, 2));
  return out;
}

PolarPose toPolar(const Pose2& p) noexcept {
  PolarPose out;
  out.range_m = std::hypot(p.x_m, p.y_m);
  out.bearing_rad = std::atan2(p.y_m, p.x_m);
  out.heading_rad = wrapAngle(p.yaw_rad);
  return out;
}

Pose2 compose(const Pose2& a, const Pose2& b) noexcept {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return Pose2{a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m,
               wrapAngle(a.yaw_rad + b.yaw_rad)};
}

Pose2 inverse(const Pose2& a) noexcept {
  const double c = std::cos(a.yaw_rad), s = std::sin(a.yaw_rad);
  return Pose2{-(c * a.x_m + s * a.y_m), s * a.x_m - c * a.y_m, wrapAngle(-a.yaw_rad)};
}

RobotInBeacon robotInMap(const SignPose& sign, const CameraPose& camera_from_sign,
                         const CameraExtrinsics& extrinsics) noexcept {
  RobotInBeacon r = robotInBeacon(camera_from_sign, sign.z_m, extrinsics);
  r.pose = compose(sign.mapFromBeacon(), r.pose);
  return r;
}

PolarPose polarInSign(const SignPose& sign, const Pose2& robot_in_map) noexcept {
  return toPolar(compose(inverse(sign.mapFromBeacon()), robot_in_map));
}

}  // namespace signloc
