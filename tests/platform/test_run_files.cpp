// map.yaml / calib.yaml / robot.yaml / TUM / control-point CSV: round trips and clear errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <string>

#include "signloc/platform/run_files.hpp"
#include "temp_path.hpp"

namespace signloc::platform {
namespace {

std::string tempPath(const std::string& name) {
  return signloc::test::tempPath("runfiles", name);
}

void writeText(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(RunFiles, RoundTrips) {
  const std::string dir = tempPath("");
  SignMap map;
  map.signs = {{0, -3.0, 7.5, 0.9, 0.0}, {1, 18.0, 5.0, 0.9, M_PI}};
  ASSERT_EQ(writeSignMap(dir + "map.yaml", map), "");
  SignMap map2;
  ASSERT_EQ(loadSignMap(dir + "map.yaml", &map2), "");
  ASSERT_EQ(map2.signs.size(), 2u);
  EXPECT_EQ(map2.signs[1].id, 1);
  EXPECT_NEAR(map2.signs[1].yaw_rad, M_PI, 1e-10);
  EXPECT_DOUBLE_EQ(map2.signs[0].y_m, 7.5);

  CameraCalibration c;
  c.width = 640;
  c.height = 480;
  c.fx = 520.5;
  c.fy = 519.25;
  c.cx = 319.5;
  c.cy = 239.5;
  c.distortion = {-0.12, 0.05, 0.0005, -0.0003, 0.001};
  ASSERT_EQ(writeCameraCalibration(dir + "calib.yaml", c), "");
  CameraCalibration c2;
  ASSERT_EQ(loadCameraCalibration(dir + "calib.yaml", &c2), "");
  EXPECT_EQ(c2.width, 640);
  EXPECT_DOUBLE_EQ(c2.fy, 519.25);
  EXPECT_DOUBLE_EQ(c2.distortion[4], 0.001);

  RobotDescription r;
  r.wheel_radius_left_m = 0.1075;
  r.wheel_radius_right_m = 0.1074;
  r.track_width_m = 0.51;
  r.ticks_per_revolution = 2048;
  r.camera_pitch_rad = -0.0872664625997;
  r.initial_pose = Pose2{10.0, 5.0, M_PI / 2};
  ASSERT_EQ(writeRobotDescription(dir + "robot.yaml", r), "");
  RobotDescription r2;
  ASSERT_EQ(loadRobotDescription(dir + "robot.yaml", &r2), "");
  EXPECT_DOUBLE_EQ(r2.wheel_radius_right_m, 0.1074);
  EXPECT_EQ(r2.ticks_per_revolution, 2048);
  EXPECT_NEAR(r2.initial_pose.yaw_rad, M_PI / 2, 1e-10);

  std::vector<StampedPose> tum = {{0.0, {1.0, 2.0, 0.5}}, {0.02, {1.5, 2.5, -3.0}}};
  ASSERT_EQ(writeTum(dir + "t.tum", tum), "");
  std::vector<StampedPose> tum2;
  ASSERT_EQ(loadTum(dir + "t.tum", &tum2), "");
  ASSERT_EQ(tum2.size(), 2u);
  EXPECT_NEAR(tum2[1].pose.yaw_rad, -3.0, 1e-8);
  EXPECT_NEAR(tum2[1].t_s, 0.02, 1e-9);

  std::vector<ControlPointRecord> cps = {{"G", 1.0, 10.0, 5.0}, {"C", 13.5, 10.0, 10.0}};
  ASSERT_EQ(writeControlPoints(dir + "cp.csv", cps), "");
  std::vector<ControlPointRecord> cps2;
  ASSERT_EQ(loadControlPoints(dir + "cp.csv", &cps2), "");
  ASSERT_EQ(cps2.size(), 2u);
  EXPECT_EQ(cps2[1].name, "C");
  EXPECT_DOUBLE_EQ(cps2[1].t_s, 13.5);
}

TEST(RunFiles, MalformedFilesAreNamedWithTheField) {
  const std::string p = tempPath("bad.yaml");
  SignMap map;
  EXPECT_NE(loadSignMap("/nonexistent/map.yaml", &map).find("/nonexistent/map.yaml: cannot open"),
            std::string::npos);
  writeText(p, "signs:\n  - {id: 0, x_m: 1, y_m: 2, z_m: 0.9}\n");
  EXPECT_NE(loadSignMap(p, &map).find("signs[0].yaw_rad: missing"), std::string::npos)
      << loadSignMap(p, &map);
  writeText(p, "signs:\n  - {id: 0, x_m: one, y_m: 2, z_m: 0.9, yaw_rad: 0}\n");
  EXPECT_NE(loadSignMap(p, &map).find(":2: signs[0].x_m: expected a number, got 'one'"),
            std::string::npos)
      << loadSignMap(p, &map);
  writeText(p, "signs: [unclosed\n");
  EXPECT_NE(loadSignMap(p, &map).find("not valid YAML"), std::string::npos);

  CameraCalibration c;
  writeText(p, "image_width: 640\nimage_height: 480\ncamera_matrix: {data: [1, 0, 0]}\n");
  EXPECT_NE(loadCameraCalibration(p, &c).find("camera_matrix.data: expected a list of 9 numbers"),
            std::string::npos)
      << loadCameraCalibration(p, &c);
  writeText(p,
            "image_width: 640\nimage_height: 480\ncamera_matrix: {data: [500, 0, 320, 0, 500, "
            "240, 0, 0, 1]}\ndistortion_model: equidistant\ndistortion_coefficients: {data: "
            "[0, 0, 0, 0]}\n");
  EXPECT_NE(loadCameraCalibration(p, &c).find("only plumb_bob"), std::string::npos);

  RobotDescription r;
  writeText(p, "wheels: {radius_left_m: 0.1, radius_right_m: -0.1, track_width_m: 0.5}\n");
  EXPECT_NE(loadRobotDescription(p, &r).find("wheels.radius_right_m: must be > 0"),
            std::string::npos)
      << loadRobotDescription(p, &r);

  std::vector<StampedPose> tum;
  writeText(p, "# comment\n0.0 1 2 0 0 0 0 1\n0.1 1 nan\n");
  EXPECT_NE(loadTum(p, &tum).find(":3: expected 't x y z qx qy qz qw'"), std::string::npos)
      << loadTum(p, &tum);
  std::vector<ControlPointRecord> cps;
  writeText(p, "name,t,x,y\nG,1.0,2.0\n");
  EXPECT_NE(loadControlPoints(p, &cps).find(":2: expected 'name,t,x,y', got 'G,1.0,2.0'"),
            std::string::npos)
      << loadControlPoints(p, &cps);
  writeText(p, "t,x,y\n");
  EXPECT_NE(loadControlPoints(p, &cps).find(":1: expected the header"), std::string::npos);
}

}  // namespace
}  // namespace signloc::platform

namespace signloc::platform {
namespace {

TEST(RunFiles, SlamMapFieldsRoundTripAndAreChecked) {
  const std::string dir = tempPath("");
  SignMap map;
  MapSign s;
  s.x_m = 1.5;
  s.yaw_rad = 0.25;
  s.observations = 42;
  s.has_covariance = true;
  s.covariance = {0.01, 0.001, 0.0, 0.001, 0.02, 0.0, 0.0, 0.0, 0.0004};
  map.signs = {s, MapSign{}};
  ASSERT_EQ(writeSignMap(dir + "slam_map.yaml", map), "");
  SignMap back;
  ASSERT_EQ(loadSignMap(dir + "slam_map.yaml", &back), "");
  ASSERT_EQ(back.signs.size(), 2u);
  EXPECT_EQ(back.signs[0].observations, 42);
  EXPECT_TRUE(back.signs[0].has_covariance);
  EXPECT_DOUBLE_EQ(back.signs[0].covariance[4], 0.02);
  EXPECT_DOUBLE_EQ(back.signs[0].covariance[8], 0.0004);
  EXPECT_EQ(back.signs[1].observations, 0);  // a plain sign: neither field written
  EXPECT_FALSE(back.signs[1].has_covariance);

  const std::string p = tempPath("bad_slam_map.yaml");
  const std::string head = "signs:\n  - {id: 0, x_m: 1, y_m: 2, z_m: 0.9, yaw_rad: 0, ";
  writeText(p, head + "observations: -3}\n");
  EXPECT_NE(loadSignMap(p, &back).find("signs[0].observations: must be >= 0"), std::string::npos)
      << loadSignMap(p, &back);
  writeText(p, head + "covariance: [1, 0, 0]}\n");
  EXPECT_NE(loadSignMap(p, &back).find("signs[0].covariance: expected a list of 9 numbers"),
            std::string::npos)
      << loadSignMap(p, &back);
  writeText(p, head + "covariance: [1, 0, 0, 0, .nan, 0, 0, 0, 1]}\n");
  EXPECT_NE(loadSignMap(p, &back).find("signs[0].covariance[4]: must be finite"),
            std::string::npos)
      << loadSignMap(p, &back);
  writeText(p, head + "covariance: [1, 0, 0, 0, -1, 0, 0, 0, 1]}\n");
  EXPECT_NE(loadSignMap(p, &back).find("signs[0].covariance: the diagonal must be >= 0"),
            std::string::npos)
      << loadSignMap(p, &back);
}

}  // namespace
}  // namespace signloc::platform
