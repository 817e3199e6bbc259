#include "signloc/geometry/pose.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <vector>

#include "p3p_problems.hpp"
#include "signloc/geometry/p3p.hpp"

namespace signloc {
namespace {

constexpr double kPi = 3.14159265358979323846;

RigidTransform mapFromRobot(const Pose2& p) {
  RigidTransform T;
  T.R = Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.t = Eigen::Vector3d(p.x_m, p.y_m, 0.0);
  return T;
}

// T_CE for a robot at `robot` in the map looking at `sign` through `extr`.
CameraPose cameraFromSign(const SignPose& sign, const Pose2& robot, const CameraExtrinsics& extr) {
  const RigidTransform T_CE =
      (mapFromRobot(robot) * extr.robot_from_camera).inverse() * sign.mapFromSign();
  return CameraPose{T_CE.R, T_CE.t};
}

TEST(Pose, WrapAngle) {
  EXPECT_NEAR(wrapAngle(3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrapAngle(0.5), 0.5, 1e-15);
  EXPECT_NEAR(wrapAngle(-7.0), -7.0 + 2.0 * kPi, 1e-12);
}

// The same bits as the remainder definition, in the range it returns unchanged, at its ends and
// outside (wrapAngle skips the libm call for angles already in (-pi, pi]).
TEST(Pose, WrapAngleBitsEqualRemainder) {
  const auto reference = [](double a) {
    double r = std::remainder(a, 2.0 * kPi);
    if (r <= -kPi) r += 2.0 * kPi;
    return r;
  };
  const auto same = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  std::vector<double> angles = {0.0, -0.0, kPi, -kPi, 3.0 * kPi, -3.0 * kPi, 1e300, -1e-300};
  for (const double edge : {kPi, -kPi, 2.0 * kPi, -2.0 * kPi}) {
    angles.push_back(std::nextafter(edge, 0.0));
    angles.push_back(std::nextafter(edge, 2.0 * edge));
  }
  for (int i = -4000; i <= 4000; ++i) angles.push_back(i * 0.0031415926);
  for (const double a : angles) EXPECT_TRUE(same(wrapAngle(a), reference(a))) << a;
  EXPECT_TRUE(std::isnan(wrapAngle(std::nan(""))));
  EXPECT_EQ(wrapAngle(INFINITY), INFINITY);
}

TEST(Pose, RigidTransformInverseAndComposition) {
  RigidTransform a;
  a.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  a.t = Eigen::Vector3d(1, -2, 0.5);
  const RigidTransform id = a * a.inverse();
  EXPECT_LT((id.R - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_LT(id.t.norm(), 1e-15);
  const Eigen::Vector3d x(0.3, 0.2, -4.0);
  EXPECT_LT(((a * a).R * x + (a * a).t - (a.R * (a.R * x + a.t) + a.t)).norm(), 1e-14);
}

TEST(Pose, SignAxesFollowSignMd) {
  SignPose s{5.0, 3.0, 1.2, kPi / 2};  // facing +y of the map
  const RigidTransform T = s.mapFromSign();
  EXPECT_LT((T.R.col(2) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);   // z_E faces yaw
  EXPECT_LT((T.R.col(1) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-15);   // y_E up
  EXPECT_LT((T.R.col(0) - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-15);  // viewer's right
  EXPECT_NEAR(T.R.determinant(), 1.0, 1e-15);
  // T_MB * T_BE = T_ME.
  const Pose2 b = s.mapFromBeacon();
  RigidTransform T_MB;
  T_MB.R = Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_MB.t = Eigen::Vector3d(b.x_m, b.y_m, 0.0);
  const RigidTransform T_ME = T_MB * beaconFromSign(s.z_m);
  EXPECT_LT((T_ME.R - T.R).norm(), 1e-15);
  EXPECT_LT((T_ME.t - T.t).norm(), 1e-15);
}

TEST(Pose, ExtrinsicsLookForwardAndPitchDown) {
  const CameraExtrinsics e = CameraExtrinsics::fromMounting(0.2, 0.0, 0.5, 0.0, 0.0);
  const RigidTransform T_CR = e.robot_from_camera.inverse();
  // 3 m ahead at camera height: on the optical axis.
  const Eigen::Vector3d ahead = T_CR.R * Eigen::Vector3d(3.2, 0.0, 0.5) + T_CR.t;
  EXPECT_LT((ahead - Eigen::Vector3d(0, 0, 3.0)).norm(), 1e-15);
  // A point to the robot's left (+y_R) is on the image's left (x_C < 0); above is y_C < 0.
  EXPECT_LT((T_CR.R * Eigen::Vector3d(3.2, 1.0, 1.5) + T_CR.t - Eigen::Vector3d(-1, -1, 3)).norm(),
            1e-15);
  // Pitched down 30 deg: the ground point straight ahead on the new axis has x_C = y_C = 0.
  const CameraExtrinsics d = CameraExtrinsics::fromMounting(0.0, 0.0, 0.5, 0.0, kPi / 6);
  const RigidTransform T = d.robot_from_camera.inverse();
  const Eigen::Vector3d g = T.R * Eigen::Vector3d(0.5 / std::tan(kPi / 6), 0.0, 0.0) + T.t;
  EXPECT_NEAR(g.x(), 0.0, 1e-15);
  EXPECT_NEAR(g.y(), 0.0, 1e-15);
  EXPECT_NEAR(g.z(), 1.0, 1e-15);
}

TEST(Pose, PolarCoordinatesAndPlanarAlgebra) {
  const PolarPose p = toPolar(Pose2{3.0, 4.0, -kPi});
  EXPECT_DOUBLE_EQ(p.range_m, 5.0);
  EXPECT_NEAR(p.bearing_rad, std::atan2(4.0, 3.0), 1e-15);
  EXPECT_NEAR(p.heading_rad, kPi, 1e-15);
  const Pose2 a{1.0, 2.0, 0.3}, b{-0.5, 0.7, 2.9};
  const Pose2 ab = compose(a, b);
  const Pose2 back = compose(inverse(a), ab);
  EXPECT_NEAR(back.x_m, b.x_m, 1e-14);
  EXPECT_NEAR(back.y_m, b.y_m, 1e-14);
  EXPECT_NEAR(back.yaw_rad, b.yaw_rad, 1e-14);
  EXPECT_NEAR(ab.yaw_rad, wrapAngle(3.2), 1e-15);
}

TEST(Pose, RobotPoseFromGroundTruthCameraPose) {
  const SignPose sign{5.0, 3.0, 1.1, 2.5};
  const CameraExtrinsics extr = CameraExtrinsics::fromMounting(0.15, -0.05, 0.45, 0.1, 0.05);
  // A robot in front of the sign (2.5 rad faces roughly -x,+y), looking back at it.
  const Pose2 robot{1.0, 5.5, -0.5};
  const CameraPose T_CE = cameraFromSign(sign, robot, extr);
  const RobotInBeacon in_map = robotInMap(sign, T_CE, extr);
  EXPECT_NEAR(in_map.pose.x_m, robot.x_m, 1e-12);
  EXPECT_NEAR(in_map.pose.y_m, robot.y_m, 1e-12);
  EXPECT_NEAR(in_map.pose.yaw_rad, robot.yaw_rad, 1e-12);
  EXPECT_NEAR(in_map.height_m, 0.0, 1e-12);
  EXPECT_NEAR(in_map.tilt_rad, 0.0, 1e-12);
  const RobotInBeacon in_b = robotInBeacon(T_CE, sign.z_m, extr);
  const PolarPose polar = toPolar(in_b.pose);
  const PolarPose expect = polarInSign(sign, robot);
  EXPECT_NEAR(polar.range_m, expect.range_m, 1e-12);
  EXPECT_NEAR(polar.bearing_rad, expect.bearing_rad, 1e-12);
  EXPECT_NEAR(polar.heading_rad, expect.heading_rad, 1e-12);
  // In front of the sign: x_B > 0 and |bearing| < 90 deg.
  EXPECT_GT(in_b.pose.x_m, 0.0);
  EXPECT_LT(std::fabs(polar.bearing_rad), kPi / 2);
  // Range by hand: the robot's distance to the point below the sign.
  EXPECT_NEAR(polar.range_m, std::hypot(robot.x_m - sign.x_m, robot.y_m - sign.y_m), 1e-12);
}

TEST(Pose, EndToEndThroughP3P) {
  // Robot sees the sign; P3P on the exact bearings of p0, p1, p2; one of the solutions must give
  // back the robot pose, consistent (height ~ 0, tilt ~ 0).
  const SignPose sign{-2.0, 1.0, 1.3, -0.4};
  const CameraExtrinsics extr = CameraExtrinsics::fromMounting(0.2, 0.0, 0.6, 0.0, -0.1);
  const Pose2 robot{4.0, -1.5, 2.6};
  const CameraPose truth = cameraFromSign(sign, robot, extr);
  std::array<Eigen::Vector3d, 3> bearings;
  const auto corners = test::signCorners();
  for (int i = 0; i < 3; ++i)
    bearings[static_cast<std::size_t>(i)] =
        (truth.R * corners[static_cast<std::size_t>(i)] + truth.t).normalized();
  for (const auto& b : bearings) ASSERT_GT(b.z(), 0.0);
  std::array<CameraPose, 4> sols;
  const int n = solveP3P(bearings, corners, sols);
  ASSERT_GE(n, 1);
  int consistent = 0;
  for (int i = 0; i < n; ++i) {
    const RobotInBeacon r = robotInMap(sign, sols[static_cast<std::size_t>(i)], extr);
    if (std::fabs(r.pose.x_m - robot.x_m) < 1e-8 && std::fabs(r.pose.y_m - robot.y_m) < 1e-8 &&
        std::fabs(wrapAngle(r.pose.yaw_rad - robot.yaw_rad)) < 1e-8) {
      EXPECT_NEAR(r.height_m, 0.0, 1e-8);
      EXPECT_NEAR(r.tilt_rad, 0.0, 1e-8);
      ++consistent;
    }
  }
  EXPECT_EQ(consistent, 1);
}

}  // namespace
}  // namespace signloc
