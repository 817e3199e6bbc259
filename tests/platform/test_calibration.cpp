#include "signloc/platform/calibration.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

namespace signloc::platform {
namespace {

const char* kRos = R"(image_width: 640
image_height: 480
camera_name: front
camera_matrix:
  rows: 3
  cols: 3
  data: [502.3, 0, 321.7, 0, 499.1, 236.4, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28, 0.07, 0.0012, -0.0006, 0.01]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [502.3, 0, 321.7, 0, 0, 499.1, 236.4, 0, 0, 0, 1, 0]
)";

// As samples/cpp/calibration.cpp writes it (OpenCV 4.6, Debian 12).
const char* kOpenCv = R"(%YAML:1.0
---
calibration_time: "Mon 14 Dec 2026 00:50:00 UTC"
nframes: 13
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5000000372529030e-02
aspectRatio: 1.
flags: 2
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,
       5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,
       1.7831947042852964e-03, -2.8122100441115472e-04,
       2.3839153080878486e-01 ]
avg_reprojection_error: 3.9259098975581364e-01
)";

std::string replaceOnce(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << "fixture does not contain: " << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "signloc_calib_" + name;
  std::ofstream(path) << text;
  return path;
}

// Asserts failure and that the message names the source and contains `needle`.
void expectError(const CalibrationResult& r, const std::string& source, const std::string& needle) {
  ASSERT_FALSE(r.ok);
  EXPECT_NE(r.error.find(source), std::string::npos) << r.error;
  EXPECT_NE(r.error.find(needle), std::string::npos) << r.error;
}

TEST(Calibration, RosCameraInfoValid) {
  const std::string path = writeTemp("ros.yaml", kRos);
  const CalibrationResult r = loadCalibration(path);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.calibration.format, CalibrationFormat::kRosCameraInfo);
  EXPECT_EQ(r.calibration.camera_name, "front");
  const CameraModel& m = r.calibration.camera;
  EXPECT_EQ(m.width(), 640);
  EXPECT_EQ(m.height(), 480);
  EXPECT_DOUBLE_EQ(m.intrinsics().fx_px, 502.3);
  EXPECT_DOUBLE_EQ(m.intrinsics().fy_px, 499.1);
  EXPECT_DOUBLE_EQ(m.intrinsics().cx_px, 321.7);
  EXPECT_DOUBLE_EQ(m.intrinsics().cy_px, 236.4);
  EXPECT_DOUBLE_EQ(m.distortion().k1, -0.28);
  EXPECT_DOUBLE_EQ(m.distortion().k2, 0.07);
  EXPECT_DOUBLE_EQ(m.distortion().p1, 0.0012);
  EXPECT_DOUBLE_EQ(m.distortion().p2, -0.0006);
  EXPECT_DOUBLE_EQ(m.distortion().k3, 0.01);
}

TEST(Calibration, OpenCvSampleFileValid) {
  const std::string path = writeTemp("cv.yml", kOpenCv);
  const CalibrationResult r = loadCalibration(path);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.calibration.format, CalibrationFormat::kOpenCvFileStorage);
  const CameraModel& m = r.calibration.camera;
  EXPECT_EQ(m.width(), 640);
  EXPECT_DOUBLE_EQ(m.intrinsics().fx_px, 5.3591573396163199e+02);
  EXPECT_DOUBLE_EQ(m.intrinsics().cx_px, 3.4228315473308373e+02);
  EXPECT_DOUBLE_EQ(m.intrinsics().cy_px, 2.3557082909788173e+02);
  EXPECT_DOUBLE_EQ(m.distortion().k1, -2.6637260909660682e-01);
  EXPECT_DOUBLE_EQ(m.distortion().k3, 2.3839153080878486e-01);
  // Without the %YAML:1.0 line, as a row vector, 4 coefficients, and 14 with zero extras.
  EXPECT_TRUE(parseOpenCvCalibration(replaceOnce(kOpenCv, "%YAML:1.0\n", ""), "s").ok);
  const std::string row = replaceOnce(kOpenCv, "rows: 5\n   cols: 1", "rows: 1\n   cols: 5");
  EXPECT_TRUE(parseOpenCvCalibration(row, "s").ok);
  const std::string four =
      replaceOnce(replaceOnce(kOpenCv, "rows: 5\n   cols: 1", "rows: 4\n   cols: 1"),
                  ",\n       2.3839153080878486e-01 ]", " ]");
  const CalibrationResult r4 = parseOpenCvCalibration(four, "s");
  ASSERT_TRUE(r4.ok) << r4.error;
  EXPECT_EQ(r4.calibration.camera.distortion().k3, 0.0);
  const std::string fourteen = replaceOnce(
      replaceOnce(kOpenCv, "rows: 5\n   cols: 1", "rows: 14\n   cols: 1"),
      "2.3839153080878486e-01 ]", "2.3839153080878486e-01, 0, 0, 0, 0, 0, 0, 0, 0, 0 ]");
  EXPECT_TRUE(parseOpenCvCalibration(fourteen, "s").ok);
}

TEST(Calibration, OpenCvDocSampleIfInstalled) {
  // The file OpenCV ships as calibration-sample output (opencv-doc); skipped when absent.
  const std::string path = "/usr/share/doc/opencv-doc/examples/data/left_intrinsics.yml";
  if (!std::ifstream(path)) GTEST_SKIP() << path << " not installed";
  const CalibrationResult r = loadCalibration(path);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.calibration.camera.width(), 640);
  EXPECT_GT(r.calibration.camera.intrinsics().fx_px, 100.0);
}

TEST(Calibration, FileMissing) {
  const std::string path = ::testing::TempDir() + "signloc_calib_does_not_exist.yaml";
  expectError(loadCalibration(path), path, "cannot open file");
  expectError(loadCalibration(path, CalibrationFormat::kOpenCvFileStorage), path,
              "cannot open file");
}

TEST(Calibration, YamlSyntaxErrorAndNotAMapping) {
  expectError(parseRosCameraInfo("image_width: [640\nimage_height: 480\n", "bad.yaml"), "bad.yaml",
              "YAML syntax error at line");
  expectError(parseRosCameraInfo("", "empty.yaml"), "empty.yaml", "not a YAML mapping");
  expectError(parseOpenCvCalibration("%YAML:1.0\n- 1\n- 2\n", "list.yml"), "list.yml",
              "not a YAML mapping");
}

TEST(Calibration, MissingKey) {
  expectError(parseRosCameraInfo(replaceOnce(kRos, "image_width: 640\n", ""), "r.yaml"), "r.yaml",
              "image_width: missing");
  expectError(parseRosCameraInfo(replaceOnce(kRos, "distortion_model: plumb_bob\n", ""), "r.yaml"),
              "r.yaml", "distortion_model: missing");
  expectError(
      parseRosCameraInfo(
          replaceOnce(kRos, "  data: [502.3, 0, 321.7, 0, 499.1, 236.4, 0, 0, 1]\n", ""), "r.yaml"),
      "r.yaml", "camera_matrix.data: missing");
  expectError(parseOpenCvCalibration(replaceOnce(kOpenCv, "image_height: 480\n", ""), "c.yml"),
              "c.yml", "image_height: missing");
  expectError(parseOpenCvCalibration(replaceOnce(kOpenCv, "   dt: d\n", ""), "c.yml"), "c.yml",
              "camera_matrix.dt: missing");
  expectError(
      parseOpenCvCalibration(replaceOnce(kOpenCv, "distortion_coefficients: !!opencv-matrix",
                                         "other: !!opencv-matrix"),
                             "c.yml"),
      "c.yml", "distortion_coefficients: missing");
}

TEST(Calibration, WrongMatrixSize) {
  expectError(
      parseRosCameraInfo(replaceOnce(kRos, "data: [502.3, 0, 321.7, 0, 499.1, 236.4, 0, 0, 1]",
                                     "data: [502.3, 0, 321.7, 0, 499.1, 236.4, 0, 0]"),
                         "r.yaml"),
      "r.yaml", "camera_matrix.data: has 8 numbers but 3 x 3 needs 9");
  expectError(parseRosCameraInfo(replaceOnce(kRos, "rows: 3\n  cols: 3\n  data: [502.3",
                                             "rows: 1\n  cols: 9\n  data: [502.3"),
                                 "r.yaml"),
              "r.yaml", "camera_matrix: must be 3 x 3 (got 1 x 9)");
  expectError(
      parseRosCameraInfo(replaceOnce(kRos, "cols: 5\n  data: [-0.28, 0.07, 0.0012, -0.0006, 0.01]",
                                     "cols: 4\n  data: [-0.28, 0.07, 0.0012, -0.0006]"),
                         "r.yaml"),
      "r.yaml", "distortion_coefficients: plumb_bob needs 5 coefficients");
  expectError(
      parseRosCameraInfo(replaceOnce(kRos, "rows: 3\n  cols: 4", "rows: 3\n  cols: 3"), "r.yaml"),
      "r.yaml", "projection_matrix.data: has 12 numbers but 3 x 3 needs 9");
  expectError(parseOpenCvCalibration(
                  replaceOnce(kOpenCv, "rows: 5\n   cols: 1", "rows: 6\n   cols: 1"), "c.yml"),
              "c.yml", "distortion_coefficients.data: has 5 numbers but 6 x 1 needs 6");
  expectError(parseOpenCvCalibration(
                  replaceOnce(kOpenCv, "rows: 5\n   cols: 1", "rows: 0\n   cols: 1"), "c.yml"),
              "c.yml", "rows and cols must be > 0");
}

TEST(Calibration, NonNumeric) {
  expectError(parseRosCameraInfo(replaceOnce(kRos, "0, 499.1,", "0, abc,"), "r.yaml"), "r.yaml",
              "camera_matrix.data[4]: not a number: 'abc'");
  expectError(
      parseRosCameraInfo(replaceOnce(kRos, "image_height: 480", "image_height: 480.5"), "r.yaml"),
      "r.yaml", "image_height: not an integer: '480.5'");
  expectError(parseOpenCvCalibration(replaceOnce(kOpenCv, "-3.8588898922304653e-02", "x"), "c.yml"),
              "c.yml", "distortion_coefficients.data[1]: not a number: 'x'");
  expectError(parseOpenCvCalibration(replaceOnce(kOpenCv, "   dt: d\n", "   dt: i\n"), "c.yml"),
              "c.yml", "camera_matrix.dt: element type must be 'd' or 'f'");
  expectError(parseRosCameraInfo(
                  replaceOnce(kRos, "data: [502.3, 0, 321.7, 0, 499.1, 236.4, 0, 0, 1]", "data: 7"),
                  "r.yaml"),
              "r.yaml", "camera_matrix.data: must be a list of numbers");
}

TEST(Calibration, NaNAndInfinity) {
  expectError(parseRosCameraInfo(replaceOnce(kRos, "321.7, 0", ".nan, 0"), "r.yaml"), "r.yaml",
              "camera_matrix.data[2]: must be finite");
  expectError(parseRosCameraInfo(replaceOnce(kRos, "0.07, 0.0012", ".inf, 0.0012"), "r.yaml"),
              "r.yaml", "distortion_coefficients.data[1]: must be finite");
  // OpenCV writes NaN as ".Nan", which is not YAML: still an error naming the field.
  expectError(
      parseOpenCvCalibration(replaceOnce(kOpenCv, "1.7831947042852964e-03", ".Nan"), "c.yml"),
      "c.yml", "distortion_coefficients.data[2]");
}

TEST(Calibration, UnknownDistortionModel) {
  expectError(parseRosCameraInfo(replaceOnce(kRos, "plumb_bob", "equidistant"), "r.yaml"), "r.yaml",
              "distortion_model: unknown or unsupported distortion model 'equidistant'");
  expectError(parseRosCameraInfo(replaceOnce(kRos, "plumb_bob", "rational_polynomial"), "r.yaml"),
              "r.yaml", "'rational_polynomial'");
  // OpenCV: 8 coefficients with a nonzero rational term.
  const std::string eight =
      replaceOnce(replaceOnce(kOpenCv, "rows: 5\n   cols: 1", "rows: 8\n   cols: 1"),
                  "2.3839153080878486e-01 ]", "2.3839153080878486e-01, 0.5, 0, 0 ]");
  expectError(parseOpenCvCalibration(eight, "c.yml"), "c.yml",
              "distortion_coefficients.data[5]: unsupported distortion model");
  const std::string three = replaceOnce(
      replaceOnce(kOpenCv, "rows: 5\n   cols: 1", "rows: 3\n   cols: 1"),
      "1.7831947042852964e-03, -2.8122100441115472e-04,\n       2.3839153080878486e-01 ]",
      "1.7831947042852964e-03 ]");
  expectError(parseOpenCvCalibration(three, "c.yml"), "c.yml", "needs 4 or 5 coefficients");
}

TEST(Calibration, NonPositiveFocalLengthSkewAndBadLastRow) {
  expectError(parseRosCameraInfo(replaceOnce(kRos, "[502.3, 0,", "[0, 0,"), "r.yaml"), "r.yaml",
              "camera_matrix.data[0]: focal length fx must be > 0 (got 0)");
  expectError(parseRosCameraInfo(replaceOnce(kRos, "0, 499.1,", "0, -499.1,"), "r.yaml"), "r.yaml",
              "camera_matrix.data[4]: focal length fy must be > 0 (got -499.1)");
  expectError(
      parseOpenCvCalibration(replaceOnce(kOpenCv, "[ 5.3591573396163199e+02,", "[ -1.,"), "c.yml"),
      "c.yml", "fx must be > 0");
  expectError(parseRosCameraInfo(replaceOnce(kRos, "[502.3, 0,", "[502.3, 0.5,"), "r.yaml"),
              "r.yaml", "camera_matrix.data[1]: skew must be 0");
  expectError(parseRosCameraInfo(replaceOnce(kRos, "236.4, 0, 0, 1]", "236.4, 0, 0, 2]"), "r.yaml"),
              "r.yaml", "[fx 0 cx; 0 fy cy; 0 0 1]");
}

TEST(Calibration, NonPositiveImageSize) {
  expectError(parseRosCameraInfo(replaceOnce(kRos, "image_width: 640", "image_width: 0"), "r.yaml"),
              "r.yaml", "image_width: must be > 0 (got 0)");
  expectError(parseOpenCvCalibration(
                  replaceOnce(kOpenCv, "image_height: 480", "image_height: -480"), "c.yml"),
              "c.yml", "image_height: must be > 0");
}

}  // namespace
}  // namespace signloc::platform
