// map.yaml / calib.yaml / robot.yaml / TUM / control-point CSV: round trips and clear errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <string>

#include "signloc/limits.hpp"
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
  r.odometry_v_sigma_mps = 0.02;  // noise sigmas must be > 0 (NoiseSigmasMustBePositive)
  r.odometry_omega_sigma_radps = 0.03;
  r.visual_odometry_v_sigma_mps = 0.02;
  r.visual_odometry_omega_sigma_radps = 0.02;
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

std::string robotYaml(const std::string& odometry) {
  return "wheels: {radius_left_m: 0.1, radius_right_m: 0.1, track_width_m: 0.5, "
         "ticks_per_revolution: 2048}\nodometry: " +
         odometry +
         "\nvisual_odometry: {v_sigma_mps: 0.02, omega_sigma_radps: 0.02}\n"
         "camera_extrinsics: {x_m: 0, y_m: 0, z_m: 0.4, roll_rad: 0, pitch_rad: 0, yaw_rad: 0}\n"
         "initial_pose: {x_m: 0, y_m: 0, yaw_rad: 0}\n";
}

TEST(RunFiles, NoiseSigmasMustBePositive) {
  const std::string p = tempPath("sigma.yaml");
  RobotDescription r;
  writeText(p, robotYaml("{v_sigma_mps: 0.02, omega_sigma_radps: 0.03}"));
  ASSERT_EQ(loadRobotDescription(p, &r), "");
  writeText(p, robotYaml("{v_sigma_mps: 0, omega_sigma_radps: 0.03}"));
  EXPECT_NE(loadRobotDescription(p, &r).find(p + ":2: odometry.v_sigma_mps: must be > 0, got 0"),
            std::string::npos)
      << loadRobotDescription(p, &r);
  writeText(p, robotYaml("{v_sigma_mps: 0.02, omega_sigma_radps: -0.5}"));
  EXPECT_NE(loadRobotDescription(p, &r).find("odometry.omega_sigma_radps: must be > 0, got -0.5"),
            std::string::npos)
      << loadRobotDescription(p, &r);
}

TEST(RunFiles, TickCounterBitsIsOptionalAndRangeChecked) {
  const std::string p = tempPath("bits.yaml");
  RobotDescription r;
  std::string text = robotYaml("{v_sigma_mps: 0.02, omega_sigma_radps: 0.03}");
  writeText(p, text);
  ASSERT_EQ(loadRobotDescription(p, &r), "");
  EXPECT_EQ(r.tick_counter_bits, 64);
  const std::string key = "ticks_per_revolution: 2048";
  text.replace(text.find(key), key.size(), key + ", tick_counter_bits: 32");
  writeText(p, text);
  ASSERT_EQ(loadRobotDescription(p, &r), "");
  EXPECT_EQ(r.tick_counter_bits, 32);
  text.replace(text.find("tick_counter_bits: 32"), 21, "tick_counter_bits: 65");
  writeText(p, text);
  EXPECT_NE(loadRobotDescription(p, &r).find("wheels.tick_counter_bits: must be in 2..64, got 65"),
            std::string::npos)
      << loadRobotDescription(p, &r);
}

TEST(RunFiles, MapWithMoreSignsThanTheCapacityIsRefused) {
  const std::string p = tempPath("big_map.yaml");
  auto text = [](std::size_t n) {
    std::string t = "signs:\n";
    for (std::size_t i = 0; i < n; ++i)
      t += "  - {x_m: " + std::to_string(i) + ", y_m: 0, z_m: 0.9, yaw_rad: 0}\n";
    return t;
  };
  SignMap map;
  writeText(p, text(limits::kMaxBeacons));
  ASSERT_EQ(loadSignMap(p, &map), "");
  EXPECT_EQ(map.signs.size(), limits::kMaxBeacons);
  writeText(p, text(limits::kMaxBeacons + 1));
  const std::string err = loadSignMap(p, &map);
  EXPECT_NE(
      err.find(p + ":2: signs: " + std::to_string(limits::kMaxBeacons + 1) +
               " signs, more than the build's capacity of " + std::to_string(limits::kMaxBeacons)),
      std::string::npos)
      << err;
  EXPECT_EQ(map.signs.size(), limits::kMaxBeacons);  // unchanged on error
}

TEST(RunFiles, TwoSignsAtOnePoseAreRefused) {
  const std::string p = tempPath("dup_map.yaml");
  SignMap map;
  // Back to back on one post: same place, opposite faces. Allowed.
  writeText(p,
            "signs:\n  - {x_m: 1, y_m: 2, z_m: 0.9, yaw_rad: 0}\n"
            "  - {x_m: 1, y_m: 2, z_m: 0.9, yaw_rad: 3.14159}\n");
  ASSERT_EQ(loadSignMap(p, &map), "");
  // The same pose, yaw given one turn apart.
  writeText(p,
            "signs:\n  - {x_m: 1, y_m: 2, z_m: 0.9, yaw_rad: 0.5}\n"
            "  - {x_m: 5, y_m: 2, z_m: 0.9, yaw_rad: 0}\n"
            "  - {x_m: 1.0001, y_m: 2, z_m: 0.9, yaw_rad: 6.78318530718}\n");
  const std::string err = loadSignMap(p, &map);
  EXPECT_NE(err.find(p + ":4: signs[2]: same pose as signs[0] (x_m 1.0001, y_m 2, z_m 0.9, "
                         "yaw_rad 6.78318531)"),
            std::string::npos)
      << err;
}

TEST(RunFiles, CalibrationLargerThanTheBuildsMaximumFrameIsRefused) {
  const std::string p = tempPath("big_calib.yaml");
  CameraCalibration c;
  const std::string size = "image_width: " + std::to_string(limits::kMaxImageWidth + 1) +
                           "\nimage_height: " + std::to_string(limits::kMaxImageHeight);
  writeText(p, size +
                   "\ncamera_matrix: {data: [500, 0, 320, 0, 500, 240, 0, 0, 1]}\n"
                   "distortion_coefficients: {data: [0, 0, 0, 0, 0]}\n");
  const std::string err = loadCameraCalibration(p, &c);
  EXPECT_NE(
      err.find(p + ":1: image_width/image_height: " + std::to_string(limits::kMaxImageWidth + 1) +
               "x" + std::to_string(limits::kMaxImageHeight) + " exceeds the build's maximum"),
      std::string::npos)
      << err;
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
